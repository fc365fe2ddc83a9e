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
//! Spinning pays only while the lock-step loop's processes have the cores to themselves. A
//! spinning process (even one that yields) takes a core from the processes it waits for, and
//! each of its yields may hand the core to any other runnable process of the host (a build)
//! for a whole time slice; a blocked one costs one kernel wake-up per tick, which the tick
//! clock made cheap. [`WaitStrategy::Auto`], the default, therefore resolves per process
//! ([`WaitStrategy::resolve`]) to a short spin while the loop has at most
//! [`AUTO_SPIN_PROCESSES_PER_CORE`] process per core, and beyond to
//! [`WaitStrategy::SpinWhileIdle`]: the same spin while the world sees no other work on the
//! host (the clock's `host_idle` word, [`super::HostLoad`]), [`WaitStrategy::Block`] otherwise
//! and whenever the wait is not on the clock (BENCHMARKS.md, "A tick's cost: the floor of one
//! process per robot" and "A tick's cost: the messages").
//!
//! While it waits on a clock word, a receiver polls its subscriber only when the word moved
//! since its last poll: a spin costs one load of the word per round, not a pass of iceoryx2
//! over the topic's connections. A sample that comes without a raise of the word (a stranger
//! writing the topic, not the clock) is found at the next call's first poll, so a wait's
//! deadline bounds the delay, as it bounds the effect of a lying clock.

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
    /// As [`WaitStrategy::SpinThenBlock`] while the tick clock says the host is idle of other
    /// work ([`ClockWord::host_idle`]), as [`WaitStrategy::Block`] otherwise and in every wait
    /// that is not on a clock word.
    SpinWhileIdle {
        /// How long to spin before blocking, while spinning is allowed.
        spin: Duration,
    },
    /// Chosen by each process for the swarm it is part of ([`WaitStrategy::resolve`]):
    /// spin-then-block with [`DEFAULT_SPIN_MICROS`] up to [`AUTO_SPIN_PROCESSES_PER_CORE`]
    /// process per core, [`WaitStrategy::SpinWhileIdle`] with the same spin beyond.
    /// Unresolved (a process that does not know the swarm's size) it blocks.
    Auto,
}

impl Default for WaitStrategy {
    /// [`WaitStrategy::Auto`]: a 50 µs spin while every process has a core; beyond, the
    /// same spin only while the host has no other work, blocking otherwise. On the shared
    /// host blocking won (a yield of a spinning process can hand its core to a build for a
    /// whole slice); on free cores the spin did (BENCHMARKS.md, "A tick's cost: the floor of
    /// one process per robot" and "A tick's cost: the messages").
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
    /// (`std::thread::available_parallelism`), else [`WaitStrategy::SpinWhileIdle`] with the
    /// same spin; any other strategy stays as it is.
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
            WaitStrategy::Auto => WaitStrategy::SpinWhileIdle {
                spin: Duration::from_micros(DEFAULT_SPIN_MICROS),
            },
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
    // The clock word's value at the last poll: no poll again until it moves.
    let mut polled_at: Option<u32> = None;
    loop {
        let mark = match wake {
            Wake::Clock(word) => word.mark(),
            Wake::Listener(_) => 0,
        };
        let moved = match wake {
            Wake::Clock(_) => polled_at != Some(mark),
            Wake::Listener(_) => true,
        };
        if moved {
            if matches!(wake, Wake::Clock(_)) {
                polled_at = Some(mark);
            }
            if poll()? {
                return Ok(WaitOutcome::Done);
            }
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(WaitOutcome::DeadlineReached);
        }
        let spin_for = |spin: Duration| now.duration_since(start) >= spin;
        let block = match strategy {
            WaitStrategy::Spin => false,
            WaitStrategy::Block | WaitStrategy::Auto => true,
            WaitStrategy::SpinThenBlock { spin } => spin_for(spin),
            WaitStrategy::SpinWhileIdle { spin } => match wake {
                Wake::Clock(word) if word.host_idle() => spin_for(spin),
                _ => true,
            },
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
    /// `auto`, `spin`, `block`, `spin-then-block:<µs>` or `spin-while-idle:<µs>` (the form
    /// its `FromStr` impl reads).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WaitStrategy::Auto => write!(f, "auto"),
            WaitStrategy::Spin => write!(f, "spin"),
            WaitStrategy::Block => write!(f, "block"),
            WaitStrategy::SpinThenBlock { spin } => {
                write!(f, "spin-then-block:{}", spin.as_micros())
            }
            WaitStrategy::SpinWhileIdle { spin } => {
                write!(f, "spin-while-idle:{}", spin.as_micros())
            }
        }
    }
}

impl std::str::FromStr for WaitStrategy {
    type Err = IpcError;

    /// Parses `auto`, `spin`, `block`, `spin-then-block:<µs>` or `spin-while-idle:<µs>`.
    fn from_str(text: &str) -> Result<Self, IpcError> {
        let refuse = || IpcError::InvalidWaitStrategy {
            text: text.to_string(),
        };
        match text {
            "auto" => Ok(WaitStrategy::Auto),
            "spin" => Ok(WaitStrategy::Spin),
            "block" => Ok(WaitStrategy::Block),
            _ => {
                let (prefix, rest) = text.split_once(':').ok_or_else(refuse)?;
                let spin = Duration::from_micros(rest.parse::<u64>().map_err(|_| refuse())?);
                match prefix {
                    "spin-then-block" => Ok(WaitStrategy::SpinThenBlock { spin }),
                    "spin-while-idle" => Ok(WaitStrategy::SpinWhileIdle { spin }),
                    _ => Err(refuse()),
                }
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
            WaitStrategy::SpinWhileIdle {
                spin: Duration::from_micros(50),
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
            "spin-while-idle",
            "spin-while-idle:",
            "Auto",
        ] {
            assert!(bad.parse::<WaitStrategy>().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn auto_spins_always_while_every_process_has_a_core_and_else_only_on_an_idle_host() {
        let spin = WaitStrategy::SpinThenBlock {
            spin: Duration::from_micros(DEFAULT_SPIN_MICROS),
        };
        let idle = WaitStrategy::SpinWhileIdle {
            spin: Duration::from_micros(DEFAULT_SPIN_MICROS),
        };
        // On 2 cores only a world with one robot spins always; N = 4, 16 and 64 spin only
        // while the host has no other work.
        assert_eq!(WaitStrategy::Auto.resolve_for(2, 2), spin);
        assert_eq!(WaitStrategy::Auto.resolve_for(3, 2), idle);
        assert_eq!(WaitStrategy::Auto.resolve_for(5, 2), idle);
        assert_eq!(WaitStrategy::Auto.resolve_for(17, 2), idle);
        assert_eq!(WaitStrategy::Auto.resolve_for(65, 2), idle);
        assert_eq!(WaitStrategy::Auto.resolve_for(8, 8), spin);
        assert_eq!(WaitStrategy::Auto.resolve_for(9, 8), idle);
        // An explicit strategy is kept whatever the host.
        assert_eq!(WaitStrategy::Spin.resolve_for(65, 2), WaitStrategy::Spin);
        assert_eq!(spin.resolve_for(65, 2), spin);
        assert_eq!(WaitStrategy::default(), WaitStrategy::Auto);
    }

    #[test]
    fn a_clock_waiter_polls_again_only_when_its_word_moved() {
        use crate::ipc::TickClock;
        use crate::ipc::testing::TestSwarm;
        let swarm = TestSwarm::new("wait-poll-on-move");
        let clock = TickClock::create(&swarm.scope).expect("clock");
        let polls = std::cell::Cell::new(0u32);
        let spin_until = Instant::now() + Duration::from_millis(30);
        let out = wait_loop_on(
            Wake::Clock(clock.tick()),
            "test",
            spin_until,
            WaitStrategy::Spin,
            || {
                polls.set(polls.get() + 1);
                Ok(false)
            },
        )
        .expect("wait");
        assert_eq!(out, WaitOutcome::DeadlineReached);
        assert_eq!(polls.get(), 1, "polled while the word stood still");
        // Another process raises the word: the waiter polls again and is done.
        let scope = swarm.scope.clone();
        let raiser = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            let world = TickClock::open(&scope).expect("open");
            world.ticked(world.answers().mark(), 0);
        });
        polls.set(0);
        let out = wait_loop_on(
            Wake::Clock(clock.tick()),
            "test",
            Instant::now() + Duration::from_secs(20),
            WaitStrategy::Spin,
            || {
                polls.set(polls.get() + 1);
                Ok(polls.get() == 2)
            },
        )
        .expect("wait");
        raiser.join().expect("raiser");
        assert_eq!(out, WaitOutcome::Done);
        assert_eq!(polls.get(), 2);
        TickClock::remove(&swarm.scope);
    }

    #[test]
    fn spin_while_idle_spins_only_on_a_clock_that_says_idle() {
        use crate::ipc::TickClock;
        use crate::ipc::testing::TestSwarm;
        let swarm = TestSwarm::new("wait-spin-idle");
        let clock = TickClock::create(&swarm.scope).expect("clock");
        let strategy = WaitStrategy::SpinWhileIdle {
            spin: Duration::from_secs(60),
        };
        let wait = || {
            let before = blocking_waits();
            wait_loop_on(
                Wake::Clock(clock.tick()),
                "test",
                Instant::now() + Duration::from_millis(20),
                strategy,
                || Ok(false),
            )
            .expect("wait");
            blocking_waits() - before
        };
        assert!(wait() > 0, "a fresh clock (loaded host) blocks");
        clock.set_host_idle(true);
        assert_eq!(wait(), 0, "an idle host spins for the whole window");
        clock.set_host_idle(false);
        assert!(wait() > 0);
        TickClock::remove(&swarm.scope);
    }
}
