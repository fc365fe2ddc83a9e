//! Receiving with a deadline: how a receiver waits between polls of its subscriber.
//!
//! A subscriber has no file descriptor, so every topic is paired with an event service: the
//! sender notifies after sending, the receiver polls its subscriber and, when it finds
//! nothing, waits according to a [`WaitStrategy`]. Whatever the strategy, a receiver always
//! polls the subscriber before deciding to wait, so no sample is missed: a sample sent after
//! the poll leaves a pending notification that ends the next block at once.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::prelude::ipc;

use super::IpcError;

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
}

impl Default for WaitStrategy {
    /// Spin-then-block with a 50 µs spin: pure spinning is as fast on an idle host, but its
    /// tail collapses to the scheduler quantum as soon as another process wants a core;
    /// blocking pays a kernel wake-up every round; a short spin keeps the idle-host latency
    /// with the best tail under contention (one world and four robot processes on two cores:
    /// `cargo test --release -p hfc-bench --lib fanout::tests::fanout_wait_strategies --
    /// --ignored --nocapture`; the table is in BENCHMARKS.md, "Choosing the default wait
    /// strategy").
    fn default() -> Self {
        WaitStrategy::SpinThenBlock {
            spin: Duration::from_micros(DEFAULT_SPIN_MICROS),
        }
    }
}

/// Spin window of the default strategy, microseconds.
pub const DEFAULT_SPIN_MICROS: u64 = 50;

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

/// Polls with `poll` (which returns `true` when the caller is done) and waits between polls
/// according to `strategy`, until done or `deadline`.
pub fn wait_loop(
    listener: &Listener<ipc::Service>,
    service: &str,
    deadline: Instant,
    strategy: WaitStrategy,
    mut poll: impl FnMut() -> Result<bool, IpcError>,
) -> Result<WaitOutcome, IpcError> {
    let start = Instant::now();
    loop {
        if poll()? {
            return Ok(WaitOutcome::Done);
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(WaitOutcome::DeadlineReached);
        }
        let block = match strategy {
            WaitStrategy::Spin => false,
            WaitStrategy::Block => true,
            WaitStrategy::SpinThenBlock { spin } => now.duration_since(start) >= spin,
        };
        if block {
            match listener.timed_wait(|_| {}, deadline - now) {
                Ok(_) => {}
                Err(ListenerWaitError::InterruptSignal) => {
                    return Err(IpcError::Interrupted {
                        service: service.to_string(),
                    });
                }
                Err(source) => {
                    return Err(IpcError::Wait {
                        service: service.to_string(),
                        source,
                    });
                }
            }
        } else {
            std::thread::yield_now();
        }
    }
}

impl std::fmt::Display for WaitStrategy {
    /// `spin`, `block` or `spin-then-block:<µs>` (the form its `FromStr` impl reads).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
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

    /// Parses `spin`, `block` or `spin-then-block:<µs>`.
    fn from_str(text: &str) -> Result<Self, IpcError> {
        let refuse = || IpcError::InvalidWaitStrategy {
            text: text.to_string(),
        };
        match text {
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
        ] {
            assert!(bad.parse::<WaitStrategy>().is_err(), "{bad:?}");
        }
    }
}
