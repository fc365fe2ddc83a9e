//! `swarm-trainer`: the online MADDPG trainer of a running swarm — joins the robots'
//! transitions, trains, checkpoints into `--dir`, and publishes versioned actor weights.
//! Normally started by `swarm-launch --train`; resumes from the newest complete checkpoint in
//! `--dir` when there is one.
//!
//! Exit codes: 0 stopped by SIGINT/SIGTERM (after a final checkpoint), 2 bad input
//! (configuration, flags, a checkpoint of another swarm shape, checkpoints none of which
//! loads), 1 any other failure.

use clap::Parser;
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, HuntArgs, SwarmArgs};
use hfc_runtime::trainer::TrainerError;
use hfc_trainer::{TrainerOptions, run_trainer};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "swarm-trainer",
    version,
    about = "Online MADDPG trainer of an hfc-swarm"
)]
struct Args {
    #[command(flatten)]
    swarm: SwarmArgs,
    #[command(flatten)]
    hunt: HuntArgs,
    /// This start's generation (the launcher counts starts).
    #[arg(long, default_value_t = 0)]
    generation: u32,
    /// Directory of checkpoints, the weights version file and the status file.
    #[arg(long, value_name = "DIR")]
    dir: PathBuf,
    /// Updates between two weights publications.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    publish_every: u64,
    /// Updates between two checkpoints (one is also written on SIGINT/SIGTERM).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..))]
    checkpoint_every: u64,
    /// Updates between two snapshots of every agent's actor as a policy file in `DIR/actors/`
    /// (`swarm eval planner --policy FILE` scores them); 0 = none.
    #[arg(long, default_value_t = 1000)]
    actors_every: u64,
}

/// The trainer role's entry point (`swarm-trainer` and the launcher's trainer child).
pub fn main() -> ExitCode {
    super::set_process_name("swarm-trainer");
    // The robots share the cores: the learner runs on this thread only (candle's pool would
    // compete with them and is slower at these sizes: BENCHMARKS.md, "candle's thread pool").
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: set before any other thread of this process exists.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
    let args = Args::parse();
    let _log = args.swarm.init_logs("trainer", args.generation);
    let cfg = match args.hunt.load_config() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("swarm-trainer: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-trainer: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    hfc_learn::tune_allocator_for_training();
    let opts = TrainerOptions {
        scope,
        cfg,
        seed: args.hunt.seed,
        generation: args.generation,
        dir: args.dir,
        publish_every: args.publish_every,
        checkpoint_every: args.checkpoint_every,
        actors_every: args.actors_every,
        wait: args.swarm.wait,
    };
    match run_trainer(&opts) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarm-trainer: {e}");
            let bad = matches!(
                e,
                TrainerError::NoUsableCheckpoint { .. }
                    | TrainerError::CheckpointMismatch { .. }
                    | TrainerError::NotMaddpg(_)
                    | TrainerError::Policy { .. }
            );
            ExitCode::from(if bad { EXIT_BAD_INPUT } else { EXIT_FAILURE } as u8)
        }
    }
}
