//! The restart policy of the supervisor, as a pure state machine (OTP's restart intensity):
//! a child that exits abnormally is restarted after an exponential backoff; a child restarted
//! more than `max_restarts` times within `restart_window_s` is left down and reported. A
//! child that crashes more slowly than the window is restarted forever. An exit with the
//! bad-input code is never restarted: the same input would fail the same way.

use crate::cli::EXIT_BAD_INPUT;
use hfc_core::config::SwarmConfig;
use std::collections::VecDeque;

/// How a child process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitKind {
    /// Exit code 0: its work is done.
    Done,
    /// The bad-input exit code.
    BadInput,
    /// Any other exit code, or killed by a signal.
    Crashed,
}

impl ExitKind {
    /// Classify a wait status's exit code (None when killed by a signal).
    pub fn from_code(code: Option<i32>) -> ExitKind {
        match code {
            Some(0) => ExitKind::Done,
            Some(c) if c == EXIT_BAD_INPUT => ExitKind::BadInput,
            _ => ExitKind::Crashed,
        }
    }
}

/// What the supervisor does about an exit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestartDecision {
    /// Start it again after this many milliseconds.
    RestartAfter(u64),
    /// Leave it down (restart intensity exceeded, or bad input).
    GiveUp,
    /// Leave it down: it finished.
    Finished,
}

/// One child's restart history.
#[derive(Debug, Clone, Default)]
pub struct RestartTracker {
    restarts_in_window: VecDeque<f64>,
    total: u32,
    given_up: bool,
}

impl RestartTracker {
    /// Restarts so far.
    pub fn total(&self) -> u32 {
        self.total
    }

    /// Whether the supervisor gave up on this child.
    pub fn given_up(&self) -> bool {
        self.given_up
    }

    /// The child exited at `now_s` (seconds on any monotonic clock) in the way `kind`.
    pub fn on_exit(&mut self, now_s: f64, kind: ExitKind, cfg: &SwarmConfig) -> RestartDecision {
        match kind {
            ExitKind::Done => return RestartDecision::Finished,
            ExitKind::BadInput => {
                self.given_up = true;
                return RestartDecision::GiveUp;
            }
            ExitKind::Crashed => {}
        }
        while let Some(&t) = self.restarts_in_window.front() {
            if now_s - t > cfg.restart_window_s {
                self.restarts_in_window.pop_front();
            } else {
                break;
            }
        }
        if self.restarts_in_window.len() as u32 >= cfg.max_restarts {
            self.given_up = true;
            return RestartDecision::GiveUp;
        }
        let backoff = cfg.backoff_ms(self.restarts_in_window.len() as u32);
        self.restarts_in_window.push_back(now_s);
        self.total += 1;
        RestartDecision::RestartAfter(backoff)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> SwarmConfig {
        SwarmConfig {
            max_restarts: 3,
            restart_window_s: 10.0,
            backoff_initial_ms: 100,
            backoff_max_ms: 250,
            ..SwarmConfig::default()
        }
    }

    #[test]
    fn backoff_grows_then_gives_up_inside_the_window() {
        let c = cfg();
        let mut t = RestartTracker::default();
        assert_eq!(
            t.on_exit(0.0, ExitKind::Crashed, &c),
            RestartDecision::RestartAfter(100)
        );
        assert_eq!(
            t.on_exit(0.2, ExitKind::Crashed, &c),
            RestartDecision::RestartAfter(200)
        );
        assert_eq!(
            t.on_exit(0.5, ExitKind::Crashed, &c),
            RestartDecision::RestartAfter(250)
        );
        assert_eq!(
            t.on_exit(0.9, ExitKind::Crashed, &c),
            RestartDecision::GiveUp
        );
        assert!(t.given_up());
        assert_eq!(t.total(), 3);
    }

    #[test]
    fn slow_crashes_are_restarted_forever() {
        let c = cfg();
        let mut t = RestartTracker::default();
        for k in 0..50 {
            let d = t.on_exit(k as f64 * 11.0, ExitKind::Crashed, &c);
            assert_eq!(d, RestartDecision::RestartAfter(100), "crash {k}");
        }
    }

    #[test]
    fn done_and_bad_input_are_not_restarted() {
        let c = cfg();
        let mut t = RestartTracker::default();
        assert_eq!(
            t.on_exit(0.0, ExitKind::Done, &c),
            RestartDecision::Finished
        );
        assert_eq!(
            t.on_exit(0.0, ExitKind::BadInput, &c),
            RestartDecision::GiveUp
        );
        assert_eq!(ExitKind::from_code(Some(2)), ExitKind::BadInput);
        assert_eq!(ExitKind::from_code(None), ExitKind::Crashed);
    }
}
