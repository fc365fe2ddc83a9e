//! `swarm-trainer`: the online MADDPG trainer of a running swarm — joins the robots'
//! transitions, trains, checkpoints into `--dir`, and publishes versioned actor weights.
//! Normally started by `swarm-launch --train`; resumes from the newest complete checkpoint in
//! `--dir` when there is one.
//!
//! Exit codes: 0 stopped by SIGINT/SIGTERM (after a final checkpoint), 2 bad input
//! (configuration, flags, a checkpoint of another swarm shape, checkpoints none of which
//! loads), 1 any other failure.
//!
//! A thin entry point for starting the process by hand: the launcher runs the same role from
//! its own executable (`swarm_launch`).

fn main() -> std::process::ExitCode {
    swarm_launch::trainer::main()
}
