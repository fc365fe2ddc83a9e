//! `swarm-robot --id K`: one robot of a swarm as its own process — does its own HFC and
//! planning from the world ticks it receives. Normally started by `swarm-launch`.
//!
//! Exit codes: 0 the hunt ended or a stop was requested, 2 bad input (including a second
//! process for a robot id that is already running, and a world that plays another hunt:
//! another `--seed`, `--hunters` or `--config`, named in the message), 1 any other failure.

use clap::Parser;
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, HuntArgs, SwarmArgs};
use hfc_runtime::swarm::SwarmError;
use hfc_runtime::swarm::robot_node::{RobotOptions, run_robot};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "swarm-robot",
    version,
    about = "One robot process of an hfc-swarm"
)]
struct Args {
    #[command(flatten)]
    swarm: SwarmArgs,
    #[command(flatten)]
    hunt: HuntArgs,
    /// The robot's slot, 0..hunters.
    #[arg(long)]
    id: usize,
    /// This start's generation (the launcher counts starts; messages of older generations
    /// are ignored by the world).
    #[arg(long, default_value_t = 0)]
    generation: u32,
    /// How long to wait for the world's map, ms.
    #[arg(long, default_value_t = 60_000)]
    map_timeout_ms: u64,
    /// A `swarm-trainer` is part of the swarm: publish transitions and take its weights
    /// (between iterations). Without it the robot is exactly the lock-step robot.
    #[arg(long)]
    train: bool,
}

/// The robot role's entry point (`swarm-robot` and the launcher's robot children).
pub fn main() -> ExitCode {
    let args = Args::parse();
    super::set_process_name(&format!("swarm-robot {}", args.id));
    let _log = args
        .swarm
        .init_logs(&format!("robot-{}", args.id), args.generation);
    let cfg = match args.hunt.load_config() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("swarm-robot: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-robot: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let opts = RobotOptions {
        scope,
        cfg,
        seed: args.hunt.seed,
        id: args.id,
        generation: args.generation,
        wait: args.swarm.wait,
        map_timeout_ms: args.map_timeout_ms,
        train: args.train,
    };
    match run_robot(&opts) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarm-robot {}: {e}", args.id);
            let bad = matches!(
                e,
                SwarmError::BadRobotId { .. }
                    | SwarmError::AlreadyRunning { .. }
                    | SwarmError::HuntMismatch { .. }
            );
            ExitCode::from(if bad { EXIT_BAD_INPUT } else { EXIT_FAILURE } as u8)
        }
    }
}
