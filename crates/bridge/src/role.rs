//! `swarm-bridge`: joins this host's part of a swarm to the other hosts' over Zenoh — forwards
//! the world ticks, robot states, map and oracle target between the local iceoryx2 bus and the
//! keys `hfc/<swarm-id>/v<N>/…`, both ways. Normally started by `swarm-launch --role …`.
//!
//! Exit codes: 0 stopped (SIGINT/SIGTERM); 2 bad input (swarm id, endpoint); 1 any other
//! failure (the Zenoh session or a local port could not be made).

use crate::inbound::LocalParts;
use crate::{BridgeError, BridgeOptions, run_bridge};
use clap::Parser;
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, SwarmArgs};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "swarm-bridge",
    version,
    about = "Forward a swarm's services between this host's iceoryx2 bus and Zenoh"
)]
struct Args {
    #[command(flatten)]
    swarm: SwarmArgs,
    /// Zenoh endpoint to listen on, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint of another bridge or a router, e.g. tcp/10.0.0.1:7447 (repeatable);
    /// retried until it answers.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// What this host runs: `world` (the world, and the robots of --robot-ids) or `robots`
    /// (only the robots of --robot-ids). The bridge takes from the network only what this
    /// host lacks: robot states of the other hosts' robots, or the world's services.
    #[arg(long, value_enum)]
    host: Host,
    /// The robots that run on this host, e.g. `0,1` (their states are never taken from the
    /// network).
    #[arg(long, value_name = "IDS", value_delimiter = ',')]
    robot_ids: Vec<u32>,
    /// Print what was forwarded as JSON on stdout at the end.
    #[arg(long)]
    json: bool,
}

/// What a host runs (`--host`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Host {
    /// The world (and possibly some robots).
    World,
    /// Only robots.
    Robots,
}

/// The bridge role's entry point (`swarm-bridge` and the launcher's bridge child).
pub fn main() -> ExitCode {
    hfc_runtime::launch::role::set_process_name("swarm-bridge");
    let args = Args::parse();
    let _log = args.swarm.init_logs("bridge", 0);
    if args.listen.is_empty() && args.connect.is_empty() {
        eprintln!("swarm-bridge: give at least one --listen or --connect endpoint");
        return ExitCode::from(EXIT_BAD_INPUT as u8);
    }
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-bridge: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let flag = stop.clone();
        if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
            eprintln!("swarm-bridge: cannot install the signal handler: {e}");
            return ExitCode::from(EXIT_FAILURE as u8);
        }
    }
    let opts = BridgeOptions {
        scope,
        listen: args.listen,
        connect: args.connect,
        wait: args.swarm.wait,
        local: LocalParts {
            world: args.host == Host::World,
            robots: args.robot_ids,
        },
    };
    match run_bridge(&opts, stop) {
        Ok(stats) => {
            if args.json {
                match serde_json::to_string(&stats) {
                    Ok(s) => println!("{s}"),
                    Err(e) => eprintln!("swarm-bridge: {e}"),
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("swarm-bridge: {e}");
            let code = match e {
                BridgeError::Config { .. } | BridgeError::ServiceName(_) => EXIT_BAD_INPUT,
                _ => EXIT_FAILURE,
            };
            ExitCode::from(code as u8)
        }
    }
}
