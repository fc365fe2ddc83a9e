//! `swarm launch`: start and supervise a whole hunt, exactly as `swarm-launch` (the flags and
//! the supervisor are the [`swarm_launch`] crate's; this tool also carries the Zenoh bridge
//! for `--role`).
//!
//! Exit codes: the launcher's own, passed through unchanged — 0 the hunt ended (captured or
//! not) or `swarm ctl stop`; 130 Ctrl-C; 2 bad input (configuration, flags, swarm id in use);
//! 1 any other failure (e.g. the world kept crashing).

use std::process::ExitCode;

pub use swarm_launch::launch::LaunchArgs as Args;

pub fn run(args: Args) -> ExitCode {
    swarm_launch::launch::run(args, Some(hfc_bridge::role::main))
}
