//! `swarm eval`: N seeded hunts (seeds S..S+N) in parallel and their capture statistics;
//! `--compare` runs the same seeds for every strategy with every planner and prints the table;
//! `--record-dir DIR` also records every hunt; `swarm eval planner` scores the planners alone
//! on reaching Dp within one iteration.
//!
//! Progress bars go to stderr; the report (text, markdown, or one JSON object) to stdout.
//!
//! Exit codes: 0 done; 2 for a bad config or world, or a planner that cannot be loaded; 1 when
//! a recording cannot be written.

use crate::failure::CliError;
use crate::output::print_json;
use crate::threads::threads_or_cores;
use hfc_core::config::{PlannerKind, StrategyKind};
use hfc_core::sim::{compare, eval::EvalReport, eval::evaluate};
use hfc_learn::planner_eval::{self, PlannerEvalReport};
use hfc_runtime::cli::HuntArgs;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// `planner`: score maddpg, apf and straight (or only --planner) on N episodes of one
    /// iteration each from real hunts: success reaching Dp, contacts per episode, path
    /// length over the shortest collision-free path.
    #[arg(value_enum)]
    mode: Option<Mode>,
    #[command(flatten)]
    hunt: HuntArgs,
    /// Number of hunts.
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// Worker threads [default: the number of cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Run the same seeds for every strategy with every planner and print the table
    /// (capture rate with 95 % CI, capture iteration median/p90, collisions, path length,
    /// wall time); with --json the whole comparison with every hunt's capture iteration.
    #[arg(long)]
    compare: bool,
    /// With --compare: every strategy with the configured planner on each family of a suite
    /// (`hard`: walk, evade-0.8/1.0/1.2, noise-0.5, dropout-0.3, 8-vs-2), one table per family.
    #[arg(long, value_enum, requires = "compare")]
    suite: Option<compare::Suite>,
    /// With --compare: print the table as GitHub markdown.
    #[arg(long, requires = "compare", conflicts_with = "json")]
    markdown: bool,
    /// Also record every hunt, as DIR/seed-<N>.mcap.
    #[arg(long, value_name = "DIR", conflicts_with = "compare")]
    record_dir: Option<PathBuf>,
    /// Print one JSON object instead of the readable report.
    #[arg(long)]
    json: bool,
    /// The maddpg planner's policy file (sets `maddpg.policy`; e.g. a `swarm train`
    /// candidate or a trainer checkpoint's policy).
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
}

impl Args {
    /// The hunt's configuration with `--policy` applied, checked.
    fn config(&self) -> Result<hfc_core::config::Config, CliError> {
        let mut cfg = self.hunt.load_config()?;
        if let Some(p) = &self.policy {
            cfg.maddpg.policy = Some(p.clone());
            cfg.validate()?;
        }
        Ok(cfg)
    }
}

/// What `swarm eval` evaluates besides whole hunts.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Mode {
    /// The planners alone: reaching Dp within one iteration.
    Planner,
}

pub fn run(args: Args) -> Result<(), CliError> {
    match (args.mode, &args.record_dir) {
        (Some(Mode::Planner), _) => planners(&args),
        (None, Some(dir)) => record(&args, dir),
        (None, None) if args.compare && args.suite.is_some() => suite(&args),
        (None, None) if args.compare => compare(&args),
        (None, None) => hunts(&args),
    }
}

/// The plain evaluation: capture statistics of N hunts.
fn hunts(args: &Args) -> Result<(), CliError> {
    let cfg = args.config()?;
    let threads = threads_or_cores(args.threads);
    let bar = ProgressBar::new(args.episodes);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} hunts  {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (report, _) = evaluate(&cfg, args.hunt.seed, args.episodes, threads, &|_| {
        bar.inc(1)
    })?;
    bar.finish_and_clear();
    print_report(args.json, &report)
}

/// `--record-dir DIR`: the same evaluation, every hunt recorded.
fn record(args: &Args, dir: &Path) -> Result<(), CliError> {
    let cfg = args.config()?;
    let threads = threads_or_cores(args.threads);
    let bar = ProgressBar::new(args.episodes).with_style(bar_style());
    bar.set_message("recorded hunts");
    let (report, _) =
        hfc_record::record_eval(&cfg, args.hunt.seed, args.episodes, threads, dir, &|_| {
            bar.inc(1)
        })?;
    bar.finish_and_clear();
    eprintln!("recorded {} hunts into {}", args.episodes, dir.display());
    print_report(args.json, &report)
}

/// `--compare`: every strategy with every planner on the same seeds.
fn compare(args: &Args) -> Result<(), CliError> {
    let cfg = args.config()?;
    let threads = threads_or_cores(args.threads);
    let methods = (StrategyKind::ALL.len() * PlannerKind::ALL.len()) as u64;
    let bar = ProgressBar::new(methods * args.episodes).with_style(bar_style());
    let report = compare::compare(
        &cfg,
        args.hunt.seed,
        args.episodes,
        threads,
        &|m| bar.set_message(m.to_string()),
        &|_| bar.inc(1),
    )?;
    bar.finish_and_clear();
    if args.json {
        print_json(&report)?;
    } else if args.markdown {
        print!("{}", compare::markdown_table(&report, &invoked()));
    } else {
        print!("{}", compare::text_table(&report));
    }
    Ok(())
}

/// `--compare --suite S`: every strategy on every family of the suite.
fn suite(args: &Args) -> Result<(), CliError> {
    let cfg = args.config()?;
    let Some(suite) = args.suite else {
        return compare(args);
    };
    let threads = threads_or_cores(args.threads);
    let hunts = (suite.families(&cfg).len() * StrategyKind::ALL.len()) as u64 * args.episodes;
    let bar = ProgressBar::new(hunts).with_style(bar_style());
    let report = compare::compare_suite(
        &cfg,
        suite,
        args.hunt.seed,
        args.episodes,
        threads,
        &|m| bar.set_message(m.to_string()),
        &|_| bar.inc(1),
    )?;
    bar.finish_and_clear();
    if args.json {
        return print_json(&report);
    }
    for f in &report.families {
        if args.markdown {
            println!("#### {}\n", f.family);
            println!("{}", compare::markdown_table(&f.compare, &invoked()));
        } else {
            println!("== {} ({:.1} s)", f.family, f.compare.wall_time_s);
            println!("{}", compare::text_table(&f.compare));
        }
    }
    println!("suite wall time {:.1} s", report.wall_time_s);
    Ok(())
}

/// `swarm eval planner`: maddpg, apf and straight (or only `--planner`) on reaching Dp.
fn planners(args: &Args) -> Result<(), CliError> {
    let cfg = args.config()?;
    let threads = threads_or_cores(args.threads);
    let kinds = match args.hunt.planner {
        Some(p) => vec![p],
        None => vec![PlannerKind::Maddpg, PlannerKind::Apf, PlannerKind::Straight],
    };
    let report =
        planner_eval::evaluate_planners(&cfg, args.hunt.seed, args.episodes, threads, &kinds)?;
    if args.json {
        print_json(&report)
    } else {
        print_planner_report(&report);
        Ok(())
    }
}

/// The progress bar of `--compare` and `--record-dir`.
fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{msg:28} {bar:30} {pos}/{len}  {elapsed} (eta {eta})")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
}

fn print_report(json: bool, r: &EvalReport) -> Result<(), CliError> {
    if json {
        return print_json(r);
    }
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.1}"));
    println!(
        "{} hunts (seeds {}..{}) · {} hunters · scenario {} · strategy {} · planner {}",
        r.episodes,
        r.seed,
        r.seed + r.episodes,
        r.hunters,
        r.scenario,
        r.strategy,
        r.planner
    );
    println!(
        "capture rate {:.1} % (95 % CI {:.1}–{:.1} %)",
        100.0 * r.capture_rate,
        100.0 * r.capture_rate_ci95[0],
        100.0 * r.capture_rate_ci95[1]
    );
    println!(
        "capture iteration median {} · p90 {}",
        fmt(r.capture_iteration_median),
        fmt(r.capture_iteration_p90)
    );
    println!(
        "collisions per hunt {:.2} ({:.2} obstacle, {:.2} robot) · mean path length {:.2} m",
        r.collisions_per_hunt,
        r.obstacle_collisions_per_hunt,
        r.robot_collisions_per_hunt,
        r.path_length_mean
    );
    println!("wall time {:.2} s", r.wall_time_s);
    Ok(())
}

fn print_planner_report(r: &PlannerEvalReport) {
    println!(
        "{} episodes per planner (one iteration each, situations from {} hunts, seed {})",
        r.episodes, r.hunts, r.seed
    );
    println!(
        "{:<10} {:>10} {:>18} {:>11}",
        "planner", "success", "contacts/episode", "path ratio"
    );
    for p in &r.planners {
        println!(
            "{:<10} {:>9.1} % {:>18.3} {:>11}",
            p.planner,
            100.0 * p.success_rate,
            p.contacts_per_episode,
            p.path_ratio.map_or("-".into(), |x| format!("{x:.3}"))
        );
    }
    println!("wall time {:.2} s", r.wall_time_s);
}

/// The command line that made a table (as typed, without `--markdown`), for its caption.
fn invoked() -> String {
    std::iter::once("swarm".to_string())
        .chain(std::env::args().skip(1).filter(|a| a != "--markdown"))
        .collect::<Vec<_>>()
        .join(" ")
}
