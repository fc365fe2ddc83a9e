//! `swarm train`: train the MADDPG planner over many environments at once, checkpointing into
//! OUT (`--resume` continues the newest loadable checkpoint exactly), and write the policy
//! file. Progress lines go to stderr, the final report to stdout (`--json`: one object).
//!
//! Exit codes: 0 trained; 2 for a bad config, a checkpoint directory that is already in use
//! without `--resume`, or a checkpoint that does not match; 1 when the learner fails.

use crate::failure::CliError;
use crate::output::print_json;
use crate::threads::threads_or_cores;
use hfc_core::config::{Config, PlannerKind};
use hfc_learn::{Progress, TrainReport, TrainRun, train};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The run's seed [default: 0; with --resume: the checkpoint's].
    #[arg(long)]
    seed: Option<u64>,
    /// TOML config file; its [train] table sets the training [default: the defaults;
    /// with --resume: the checkpoint's].
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Environments played at once (overrides train.envs).
    #[arg(long)]
    envs: Option<usize>,
    /// Train until this many MADDPG updates are done in total.
    #[arg(long, default_value_t = 3000)]
    updates: u64,
    /// Checkpoint directory [default: runs/train-seed<SEED>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The policy file to write [default: OUT/planner.safetensors].
    #[arg(long, value_name = "FILE")]
    policy_out: Option<PathBuf>,
    /// Continue the newest loadable checkpoint in OUT.
    #[arg(long)]
    resume: bool,
    /// Threads playing the environments [default: the number of cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Seconds between progress lines (on stderr).
    #[arg(long, default_value_t = 5.0)]
    progress_every: f64,
    /// Print the final report as one JSON object.
    #[arg(long)]
    json: bool,
}

/// Trains; must be called before the process starts any thread (it sets the environment).
pub fn run(args: Args) -> Result<(), CliError> {
    // Training runs candle's matrix products: one thread each is fastest (BENCHMARKS.md,
    // "candle's thread pool"), and the environments already use every core.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: `main` calls this right after parsing the flags, still single-threaded;
        // nothing reads the environment concurrently.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
    }
    hfc_learn::tune_allocator_for_training();

    let run = TrainRun {
        cfg: config(&args)?,
        seed: args.seed,
        updates: args.updates,
        out: args
            .out
            .unwrap_or_else(|| PathBuf::from(format!("runs/train-seed{}", args.seed.unwrap_or(0)))),
        policy_out: args.policy_out,
        resume: args.resume,
        threads: threads_or_cores(args.threads),
        source: std::env::args().collect::<Vec<_>>().join(" "),
        progress_every_s: args.progress_every,
    };
    let report = train::run(&run, &mut print_progress)?;
    for s in &report.skipped {
        eprintln!("skipped an unloadable checkpoint: {s}");
    }
    if args.json {
        print_json(&report)
    } else {
        print_report(&report);
        Ok(())
    }
}

/// The training config: none when resuming without `--config`/`--envs` (the checkpoint's is
/// used), else the file (or the default) with `--envs` applied, validated.
fn config(args: &Args) -> Result<Option<Config>, CliError> {
    if args.resume && args.config.is_none() && args.envs.is_none() {
        return Ok(None);
    }
    let mut cfg = match &args.config {
        Some(path) => Config::from_file(path)?,
        None => Config::default(),
    };
    if let Some(e) = args.envs {
        cfg.train.envs = e;
    }
    // The planner key plays no part in training: check the rest.
    let mut check = cfg.clone();
    check.planner = PlannerKind::Straight;
    check.validate()?;
    Ok(Some(cfg))
}

fn print_progress(p: &Progress) {
    eprintln!(
        "round {} · {} transitions · {} updates · return {:.3} · success {:.1} % · contacts {:.3}/trip · critic loss {} · {:.1} updates/s · {:.0} transitions/s · noise {:.3}",
        p.round,
        p.env_steps,
        p.updates,
        p.mean_return,
        100.0 * p.success_rate,
        p.contacts_per_trip,
        p.critic_loss.map_or("-".into(), |l| format!("{l:.4}")),
        p.updates_per_s,
        p.env_steps_per_s,
        p.noise
    );
}

fn print_report(report: &TrainReport) {
    println!(
        "trained seed {}: {} updates, {} transitions, {} rounds in {:.1} s ({:.1} s training)",
        report.seed,
        report.updates,
        report.env_steps,
        report.rounds,
        report.wall_time_s,
        report.train_time_s
    );
    println!("checkpoint {}", report.checkpoint.display());
    let scores: Vec<String> = report
        .agent_scores
        .iter()
        .map(|(s, c)| format!("{:.1} % / {c:.2}", 100.0 * s))
        .collect();
    let c = &report.selection.chosen;
    println!(
        "policy {} (agent {} after {} updates, {:.1} % / {:.2} of {} candidates; final agents' \
         success / contacts per episode: {}; straight {:.1} % / {:.2}, apf {:.1} % / {:.2})",
        report.policy.display(),
        c.agent,
        c.updates,
        100.0 * c.success_rate,
        c.contacts_per_episode,
        report.candidates.len(),
        scores.join(", "),
        100.0 * report.selection.straight.0,
        report.selection.straight.1,
        100.0 * report.selection.apf.0,
        report.selection.apf.1,
    );
}
