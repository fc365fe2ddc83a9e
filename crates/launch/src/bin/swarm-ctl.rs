//! `swarm-ctl --swarm-id ID status | kill K | restart K | stop | cleanup`: control a running
//! swarm from another terminal, through its launcher (`swarm_launch::ctl`; also `swarm ctl`).

fn main() -> std::process::ExitCode {
    swarm_launch::ctl::main()
}
