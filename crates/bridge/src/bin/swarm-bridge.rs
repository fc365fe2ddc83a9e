//! `swarm-bridge`: joins this host's part of a swarm to the other hosts' over Zenoh — forwards
//! the world ticks, robot states, map and oracle target between the local iceoryx2 bus and the
//! keys `hfc/<swarm-id>/v<N>/…`, both ways. Normally started by `swarm-launch --role …`.
//!
//! Exit codes: 0 stopped (SIGINT/SIGTERM); 2 bad input (swarm id, endpoint); 1 any other
//! failure (the Zenoh session or a local port could not be made).
//!
//! A thin entry point for starting the process by hand: the launcher runs the same role from
//! its own executable (`swarm_launch`).

fn main() -> std::process::ExitCode {
    hfc_bridge::role::main()
}
