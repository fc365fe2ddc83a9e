//! `swarm-robot --id K`: one robot of a swarm as its own process — does its own HFC and
//! planning from the world ticks it receives. Normally started by `swarm-launch`.
//!
//! Exit codes: 0 the hunt ended or a stop was requested, 2 bad input (including a second
//! process for a robot id that is already running), 1 any other failure.
//!
//! A thin entry point for starting the process by hand: the launcher runs the same role from
//! its own executable (`swarm_launch`).

fn main() -> std::process::ExitCode {
    swarm_launch::robot::main()
}
