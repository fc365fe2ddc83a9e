//! `swarm-world`: the world process of a swarm — owns the obstacles and the target, runs the
//! lock-step tick. Normally started by `swarm-launch`.
//!
//! Exit codes: 0 the hunt ended or a stop was requested (the result file is written either
//! way), 2 bad input, 1 any other failure.

use clap::Parser;
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, HuntArgs, SwarmArgs};
use hfc_runtime::swarm::world_node::{WorldOptions, run_world};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "swarm-world",
    version,
    about = "The world process of an hfc-swarm"
)]
struct Args {
    #[command(flatten)]
    swarm: SwarmArgs,
    #[command(flatten)]
    hunt: HuntArgs,
    /// Snapshot file, written atomically at every iteration.
    #[arg(long, value_name = "FILE")]
    snapshot: Option<PathBuf>,
    /// Resume from the snapshot file if it exists.
    #[arg(long)]
    resume: bool,
    /// Result file written at the end.
    #[arg(long, value_name = "FILE")]
    result: Option<PathBuf>,
    /// Pace ticks to this many per second (default: as fast as the robots answer).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// How long to wait for robots that never spoke yet, ms, counted from the last robot
    /// that joined (a swarm still starting is waited for).
    #[arg(long, default_value_t = 30_000)]
    startup_timeout_ms: u64,
    /// This start's generation (the launcher counts starts).
    #[arg(long, default_value_t = 0)]
    generation: u32,
    /// Record the hunt to this MCAP file (with --resume, the recording is continued).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Robot slots that no launcher starts, e.g. `3` or `2,3` (a robot written in another
    /// language): any process of this host may take them.
    #[arg(long, value_name = "IDS", value_delimiter = ',')]
    external_robots: Vec<usize>,
}

/// The world role's entry point (`swarm-world` and the launcher's world child).
pub fn main() -> ExitCode {
    super::set_process_name("swarm-world");
    let args = Args::parse();
    let _log = args.swarm.init_logs("world", args.generation);
    let cfg = match args.hunt.load_config() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("swarm-world: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    if let Some(r) = args.rate
        && !(r.is_finite() && r > 0.0)
    {
        eprintln!("swarm-world: --rate must be a positive number of ticks per second");
        return ExitCode::from(EXIT_BAD_INPUT as u8);
    }
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-world: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let opts = WorldOptions {
        scope,
        cfg,
        seed: args.hunt.seed,
        snapshot: args.snapshot,
        resume: args.resume,
        result: args.result,
        rate_hz: args.rate,
        wait: args.swarm.wait,
        startup_timeout_ms: args.startup_timeout_ms,
        generation: args.generation,
        record: args.record,
        external: args.external_robots,
    };
    match run_world(&opts) {
        Ok(result) => {
            if args.json {
                match serde_json::to_string(&result) {
                    Ok(s) => println!("{s}"),
                    Err(e) => eprintln!("swarm-world: {e}"),
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("swarm-world: {e}");
            let bad = matches!(
                e,
                hfc_runtime::swarm::SwarmError::World(_)
                    | hfc_runtime::swarm::SwarmError::Sim(_)
                    | hfc_runtime::swarm::SwarmError::Persist(_)
            );
            ExitCode::from(if bad { EXIT_BAD_INPUT } else { EXIT_FAILURE } as u8)
        }
    }
}
