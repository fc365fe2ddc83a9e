//! `swarm`: the in-process tool — one hunt (`sim`), many seeded hunts (`eval`), and the
//! configuration (`config`).
//!
//! Exit codes: 0 success (whether or not the target was caught), 2 bad input (configuration,
//! arguments, files), 1 any other failure.

use anyhow::Result;
use clap::{Parser, Subcommand};
use hfc_swarm::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, HuntArgs};
use hfc_swarm::config::{Config, DEFAULT_CONFIG_TOML};
use hfc_swarm::sim::{SimError, eval, run_hunt};
use hfc_swarm::world::HuntSummary;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "swarm",
    version,
    about = "Hybrid Formation Control hunters: simulate, evaluate, configure"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one hunt in this process and print its summary.
    Sim {
        #[command(flatten)]
        hunt: HuntArgs,
        /// Print exactly one JSON object instead of the readable summary.
        #[arg(long)]
        json: bool,
    },
    /// Run N seeded hunts (seeds S..S+N) in parallel and report capture statistics.
    Eval {
        #[command(flatten)]
        hunt: HuntArgs,
        /// Number of hunts.
        #[arg(long, default_value_t = 100)]
        episodes: u64,
        /// Worker threads [default: the number of cores].
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON object instead of the readable report.
        #[arg(long)]
        json: bool,
    },
    /// Show or check the configuration.
    Config {
        /// Print the full default configuration, one comment per key.
        #[arg(long)]
        print_default: bool,
        /// Check a config file and report the first problem.
        #[arg(long, value_name = "FILE")]
        check: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarm: {e:#}");
            let bad_input = e
                .downcast_ref::<SimError>()
                .is_some_and(|s| matches!(s, SimError::Config(_) | SimError::World(_)))
                || e.downcast_ref::<hfc_swarm::config::ConfigError>().is_some();
            ExitCode::from(if bad_input {
                EXIT_BAD_INPUT
            } else {
                EXIT_FAILURE
            } as u8)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Sim { hunt, json } => {
            let cfg = hunt.load_config()?;
            let summary = run_hunt(&cfg, hunt.seed)?;
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                print_summary(&summary);
            }
        }
        Command::Eval {
            hunt,
            episodes,
            threads,
            json,
        } => {
            let cfg = hunt.load_config()?;
            let threads = threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let bar = ProgressBar::new(episodes);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} hunts  {elapsed} (eta {eta})")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            let (report, _) = eval::evaluate(&cfg, hunt.seed, episodes, threads, &|_| bar.inc(1))?;
            bar.finish_and_clear();
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print_report(&report);
            }
        }
        Command::Config {
            print_default,
            check,
        } => {
            if let Some(path) = check {
                let cfg = Config::from_file(&path)?;
                cfg.validate()?;
                println!("{}: ok", path.display());
            } else if print_default {
                print!("{DEFAULT_CONFIG_TOML}");
            } else {
                anyhow::bail!(hfc_swarm::config::ConfigError::Parse {
                    origin: None,
                    message: "`swarm config` needs --print-default or --check FILE".into()
                });
            }
        }
    }
    Ok(())
}

fn print_summary(s: &HuntSummary) {
    println!(
        "hunt seed {} · {} hunters · scenario {} · strategy {} · planner {}",
        s.seed, s.hunters, s.scenario, s.strategy, s.planner
    );
    match (s.capture_iteration, s.capture_position) {
        (Some(i), Some(p)) => println!("captured at iteration {i} at ({:.4}, {:.4})", p[0], p[1]),
        _ => println!("not captured within {} iterations", s.iterations),
    }
    println!(
        "collisions: {} obstacle, {} robot · ticks {}",
        s.collisions.obstacle, s.collisions.robot, s.ticks
    );
    let paths: Vec<String> = s.path_length.iter().map(|l| format!("{l:.2}")).collect();
    println!("path length per robot: [{}] m", paths.join(", "));
    println!("trajectory hash: {}", s.trajectory_hash);
}

fn print_report(r: &eval::EvalReport) {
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
}
