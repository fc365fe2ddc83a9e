//! Receiving with a deadline: how a receiver waits between polls of its subscriber.
//!
//! A subscriber has no file descriptor, so every topic is paired with an event service: the
//! sender notifies after sending, the receiver polls its subscriber and, when it finds
//! nothing, waits according to a [`WaitStrategy`]. Whatever the strategy, a receiver always
//! polls the subscriber before deciding to wait, so no sample is missed: a sample sent after
//! the poll leaves a pending notification that ends the next block at once. A blocked
//! receiver sleeps on the topic's listener or, where the swarm's tick clock stands in for it
//! ([`Wake::Clock`], the robots' wait for a tick and the world's wait for states), on a futex
//! word read before the poll.
//!
//! Spinning pays only while every process of the lock-step loop has a core of its own. With
//! more processes than cores, a spinning process (even one that yields) takes the core from
//! the processes it waits for, and each of its yields may hand the core to any other runnable
//! process of the host (a build) for a whole time slice; a blocked one costs one kernel
//! wake-up per tick, which the tick clock made cheap. [`WaitStrategy::Auto`], the default,
//! therefore resolves per process ([`WaitStrategy::resolve`]) to a short spin while the loop
//! has at most [`AUTO_SPIN_PROCESSES_PER_CORE`] process per core and to
//! [`WaitStrategy::Block`] beyond (BENCHMARKS.md, "A tick's cost: the floor of one process
//! per robot").

use std::time::{Duration, Instant};

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::prelude::ipc;

use super::IpcError;
use super::clock::ClockWord;

/// How a receiver waits for the next sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitStrategy {
    /// Poll the subscriber in a loop, yielding the CPU (`yield_now`) between polls; never
    /// sleeps. Lowest latency while cores are free; burns a core per waiting process.
    Spin,
    /// Block on the topic's event listener until notified or the deadline passes. No CPU use
    /// while waiting; pays a kernel wake-up per round.
    Block,
    /// Poll-and-yield for `spin` from the start of the wait, then block.
    SpinThenBlock {
        /// How long to spin before blocking.
        spin: Duration,
    },
    /// Chosen by each process for the swarm it is part of ([`WaitStrategy::resolve`]):
    /// spin-then-block with [`DEFAULT_SPIN_MICROS`] up to [`AUTO_SPIN_PROCESSES_PER_CORE`]
    /// process per core, [`WaitStrategy::Block`] beyond. Unresolved (a process that does
    /// not know the swarm's size) it blocks.
    Auto,
}

impl Default for WaitStrategy {
    /// [`WaitStrategy::Auto`]: a 50 µs spin while every process has a core, blocking
    /// otherwise. Before the tick clock a spin won at N = 4 and 16 on 2 cores; with the
    /// clock, blocking won at both on the shared host, where a yield of a spinning process
    /// can hand its core to a build for a whole slice (BENCHMARKS.md, "A tick's cost: the
    /// floor of one process per robot", `swarm bench swarm --wait block` against `auto`).
    fn default() -> Self {
        WaitStrategy::Auto
    }
}

/// Spin window of [`WaitStrategy::Auto`] when it spins, microseconds.
pub const DEFAULT_SPIN_MICROS: u64 = 50;

/// Processes per core up to which [`WaitStrategy::Auto`] spins: one, so that no spinning
/// process ever waits for a core held by another. With the tick clock, blocking beat the
/// spin at 5 and 17 processes on 2 cores (BENCHMARKS.md, "A tick's cost: the floor of one
/// process per robot"); before it, with a datagram per wake-up, the spin had won there.
pub const AUTO_SPIN_PROCESSES_PER_CORE: usize = 1;

impl WaitStrategy {
    /// The strategy a process of a loop of `processes` processes (a swarm: its robots and
    /// the world) uses on this host: [`WaitStrategy::Auto`] becomes a
    /// [`DEFAULT_SPIN_MICROS`] spin-then-block if `processes` is at most
    /// [`AUTO_SPIN_PROCESSES_PER_CORE`] times the host's cores
    /// (`std::thread::available_parallelism`), else [`WaitStrategy::Block`]; any other
    /// strategy stays as it is.
    pub fn resolve(self, processes: usize) -> WaitStrategy {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        self.resolve_for(processes, cores)
    }

    /// As [`WaitStrategy::resolve`] on a host of `cores` cores.
    pub fn resolve_for(self, processes: usize, cores: usize) -> WaitStrategy {
        match self {
            WaitStrategy::Auto if processes <= AUTO_SPIN_PROCESSES_PER_CORE * cores => {
                WaitStrategy::SpinThenBlock {
                    spin: Duration::from_micros(DEFAULT_SPIN_MICROS),
                }
            }
            WaitStrategy::Auto => WaitStrategy::Block,
            other => other,
        }
    }
}

thread_local! {
    /// Blocking waits this thread started ([`blocking_waits`]).
    static BLOCKING_WAITS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// How many times this thread blocked on a listener in [`wait_loop`] so far: each is a sleep
/// and a kernel wake-up (the benchmarks count a round's wake-ups with it).
pub fn blocking_waits() -> u64 {
    BLOCKING_WAITS.with(|c| c.get())
}

/// What a receive call ended with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitOutcome {
    /// The caller's condition was met.
    Done,
    /// The deadline passed first.
    DeadlineReached,
}

/// What a per-sample callback wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep receiving (and waiting, until the deadline).
    Continue,
    /// Stop now; samples not yet taken stay queued for the next call.
    Stop,
}

/// What a blocked receiver sleeps on between polls.
#[derive(Debug, Clone, Copy)]
pub enum Wake<'a> {
    /// The topic's iceoryx2 event listener (every sender notifies it).
    Listener(&'a Listener<ipc::Service>),
    /// A word of the swarm's tick clock ([`TickClock`](super::TickClock)): one futex, raised by the world
    /// once per tick or by each robot once per answer.
    Clock(ClockWord<'a>),
}

/// Polls with `poll` (which returns `true` when the caller is done) and waits between polls
/// according to `strategy`, until done or `deadline`.
pub fn wait_loop(
    listener: &Listener<ipc::Service>,
    service: &str,
    deadline: Instant,
    strategy: WaitStrategy,
    poll: impl FnMut() -> Result<bool, IpcError>,
) -> Result<WaitOutcome, IpcError> {
    wait_loop_on(Wake::Listener(listener), service, deadline, strategy, poll)
}

/// As [`wait_loop`], sleeping on `wake`. A clock word is read before each poll, so a sample
/// whose sender raised the word after the poll ends the sleep at once.
pub fn wait_loop_on(
    wake: Wake<'_>,
    service: &str,
    deadline: Instant,
    strategy: WaitStrategy,
    mut poll: impl FnMut() -> Result<bool, IpcError>,
) -> Result<WaitOutcome, IpcError> {
    let start = Instant::now();
    loop {
        let mark = match wake {
            Wake::Clock(word) => word.mark(),
            Wake::Listener(_) => 0,
        };
        if poll()? {
            return Ok(WaitOutcome::Done);
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(WaitOutcome::DeadlineReached);
        }
        let block = match strategy {
            WaitStrategy::Spin => false,
            WaitStrategy::Block | WaitStrategy::Auto => true,
            WaitStrategy::SpinThenBlock { spin } => now.duration_since(start) >= spin,
        };
        if !block {
            std::thread::yield_now();
            continue;
        }
        BLOCKING_WAITS.with(|c| c.set(c.get() + 1));
        let interrupted = || IpcError::Interrupted {
            service: service.to_string(),
        };
        match wake {
            Wake::Clock(word) => word
                .sleep(mark, deadline - now)
                .map_err(|_| interrupted())?,
            Wake::Listener(listener) => match listener.timed_wait(|_| {}, deadline - now) {
                Ok(_) => {}
                Err(ListenerWaitError::InterruptSignal) => return Err(interrupted()),
                Err(source) => {
                    return Err(IpcError::Wait {
                        service: service.to_string(),
                        source,
                    });
                }
            },
        }
    }
}

impl std::fmt::Display for WaitStrategy {
    /// `auto`, `spin`, `block` or `spin-then-block:<µs>` (the form its `FromStr` impl
    /// reads).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WaitStrategy::Auto => write!(f, "auto"),
            WaitStrategy::Spin => write!(f, "spin"),
            WaitStrategy::Block => write!(f, "block"),
            WaitStrategy::SpinThenBlock { spin } => {
                write!(f, "spin-then-block:{}", spin.as_micros())
            }
        }
    }
}

impl std::str::FromStr for WaitStrategy {
    type Err = IpcError;

    /// Parses `auto`, `spin`, `block` or `spin-then-block:<µs>`.
    fn from_str(text: &str) -> Result<Self, IpcError> {
        let refuse = || IpcError::InvalidWaitStrategy {
            text: text.to_string(),
        };
        match text {
            "auto" => Ok(WaitStrategy::Auto),
            "spin" => Ok(WaitStrategy::Spin),
            "block" => Ok(WaitStrategy::Block),
            _ => {
                let micros = text
                    .strip_prefix("spin-then-block:")
                    .ok_or_else(refuse)?
                    .parse::<u64>()
                    .map_err(|_| refuse())?;
                Ok(WaitStrategy::SpinThenBlock {
                    spin: Duration::from_micros(micros),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wait_strategy_text_round_trips() {
        for s in [
            WaitStrategy::Spin,
            WaitStrategy::Block,
            WaitStrategy::SpinThenBlock {
                spin: Duration::from_micros(250),
            },
            WaitStrategy::Auto,
            WaitStrategy::default(),
        ] {
            assert_eq!(s.to_string().parse::<WaitStrategy>().ok(), Some(s));
        }
        for bad in [
            "",
            "Spin",
            "spin-then-block",
            "spin-then-block:x",
            "block:1",
            "Auto",
        ] {
            assert!(bad.parse::<WaitStrategy>().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn auto_spins_only_while_every_process_has_a_core() {
        let spin = WaitStrategy::SpinThenBlock {
            spin: Duration::from_micros(DEFAULT_SPIN_MICROS),
        };
        // On 2 cores only a world with one robot spins; N = 4, 16 and 64 block.
        assert_eq!(WaitStrategy::Auto.resolve_for(2, 2), spin);
        assert_eq!(WaitStrategy::Auto.resolve_for(3, 2), WaitStrategy::Block);
        assert_eq!(WaitStrategy::Auto.resolve_for(5, 2), WaitStrategy::Block);
        assert_eq!(WaitStrategy::Auto.resolve_for(17, 2), WaitStrategy::Block);
        assert_eq!(WaitStrategy::Auto.resolve_for(65, 2), WaitStrategy::Block);
        assert_eq!(WaitStrategy::Auto.resolve_for(8, 8), spin);
        assert_eq!(WaitStrategy::Auto.resolve_for(9, 8), WaitStrategy::Block);
        // An explicit strategy is kept whatever the host.
        assert_eq!(WaitStrategy::Spin.resolve_for(65, 2), WaitStrategy::Spin);
        assert_eq!(spin.resolve_for(65, 2), spin);
        assert_eq!(WaitStrategy::default(), WaitStrategy::Auto);
    }
}
