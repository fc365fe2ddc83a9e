//! `swarm ctl`: control a running swarm through its launcher, exactly as `swarm-ctl` (the
//! flags and the commands are the [`swarm_launch`] crate's).
//!
//! Exit codes: `swarm-ctl`'s own, passed through unchanged — 0 done, 2 bad input (bad swarm
//! id, unknown robot), 1 no launcher answered.

use std::process::ExitCode;

pub use swarm_launch::ctl::CtlArgs as Args;

pub fn run(args: &Args) -> ExitCode {
    swarm_launch::ctl::run(args)
}
