//! `swarm-world`: the world process of a swarm — owns the obstacles and the target, runs the
//! lock-step tick. Normally started by `swarm-launch`.
//!
//! Exit codes: 0 the hunt ended or a stop was requested (the result file is written either
//! way), 2 bad input, 1 any other failure.
//!
//! A thin entry point for starting the process by hand: the launcher runs the same role from
//! its own executable (`swarm_launch`).

fn main() -> std::process::ExitCode {
    swarm_launch::world::main()
}
