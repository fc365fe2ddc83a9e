//! `swarm`: the in-process tool — one hunt (`sim`), many seeded hunts (`eval`), the
//! configuration (`config`), and the benchmarks (`bench ipc|payload|swarm|bridge|sim|report`, see
//! `BENCHMARKS.md`).
//!
//! Recordings and views: `sim --record FILE`, `eval --record-dir DIR`, `eval --compare`,
//! `replay FILE [--verify]`, `plot FILE --out DIR`, `plot --eval RESULTS.json`, and
//! `top --swarm-id ID` (the live view of a running swarm).
//!
//! Exit codes: 0 success (whether or not the target was caught), 2 bad input (configuration,
//! arguments, files), 1 any other failure.

// The flags' doc comments are their `--help` text, where `<N>` is a placeholder, not HTML.
#![allow(rustdoc::invalid_html_tags)]

use anyhow::Result;
use clap::{Parser, Subcommand};
use hfc_bench::{self as bench, BenchError};
use hfc_swarm::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, HuntArgs};
use hfc_swarm::config::{Config, DEFAULT_CONFIG_TOML, PlannerKind};
use hfc_swarm::maddpg::{TrainError, TrainRun, planner_eval, train};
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
        /// Record the hunt to this MCAP file (`swarm replay`, `swarm plot`, Foxglove).
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
    },
    /// Run N seeded hunts (seeds S..S+N) in parallel and report capture statistics;
    /// `swarm eval planner` scores the planners on reaching Dp instead.
    Eval {
        /// `planner`: score maddpg, apf and straight (or only --planner) on N episodes of one
        /// iteration each from real hunts: success reaching Dp, contacts per episode, path
        /// length over the shortest collision-free path.
        #[arg(value_enum)]
        mode: Option<EvalMode>,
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
        /// With --compare: print the table as GitHub markdown.
        #[arg(long, requires = "compare", conflicts_with = "json")]
        markdown: bool,
        /// Also record every hunt, as DIR/seed-<N>.mcap.
        #[arg(long, value_name = "DIR", conflicts_with = "compare")]
        record_dir: Option<PathBuf>,
        /// Print one JSON object instead of the readable report.
        #[arg(long)]
        json: bool,
    },
    /// Measure latency and throughput against the alternatives (see BENCHMARKS.md).
    Bench {
        #[command(subcommand)]
        bench: BenchCommand,
    },
    /// Train the MADDPG planner over many environments at once (checkpoints in OUT;
    /// --resume continues exactly) and write the policy file.
    Train {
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
    },
    /// Print a recording's summary (`--json`: the keys of `swarm sim --json`), and with
    /// --verify re-run its seeded hunt and compare trajectory_hash (exit 1 on a mismatch).
    Replay(ReplayCmd),
    /// Draw the paper's figures (8–17) of a recording as PNG and SVG, or with --eval the
    /// capture-iteration histograms of a `swarm eval --compare --json` file.
    Plot(PlotCmd),
    /// The live view of a running swarm (attach by its id): map, robots by role, processes.
    Top(hfc_swarm::view::TopArgs),
    /// Measure what recording costs the in-process hunt (ticks/s with and without it,
    /// bytes per 1000 ticks).
    BenchRecord(BenchRecordCmd),
    /// Start and supervise a whole hunt, as `swarm-launch` (this tool also has the Zenoh
    /// bridge for `--role`).
    Launch(Box<swarm_launch::launch::LaunchArgs>),
    /// Control a running swarm through its launcher, as `swarm-ctl`.
    Ctl(swarm_launch::ctl::CtlArgs),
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

#[derive(Subcommand)]
enum BenchCommand {
    /// World → N robot processes → world rounds over iceoryx2, iceoryx2 busy-poll, Unix
    /// sockets and TCP loopback: round-trip and one-way latency percentiles, rounds/s.
    Ipc {
        /// Swarm sizes N, comma-separated, each 1..=64.
        #[arg(long, default_value = "1,4,16,64")]
        hunters: String,
        /// Transports, comma-separated: iceoryx2, iceoryx2-poll, uds, tcp.
        #[arg(long, default_value = "iceoryx2,iceoryx2-poll,uds,tcp")]
        transports: String,
        /// Measured rounds per transport and N.
        #[arg(long, default_value_t = bench::ipc::DEFAULT_ROUNDS)]
        rounds: usize,
        /// Measured rounds for N above 16 (at most --rounds).
        #[arg(long, default_value_t = bench::ipc::DEFAULT_ROUNDS_LARGE)]
        rounds_large: usize,
        /// Unmeasured rounds first [default: a tenth of the rounds, 10..=2000].
        #[arg(long)]
        warmup: Option<usize>,
        /// iceoryx2 swarm id of the benchmark's services [default: a fresh one].
        #[arg(long)]
        swarm_id: Option<String>,
        /// Wait strategy of the iceoryx2 transport: spin, block, or spin-then-block:<µs>
        /// [default: the swarm's].
        #[arg(long)]
        iceoryx2_wait: Option<hfc_swarm::ipc::WaitStrategy>,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// One-way latency against payload size, 64 B … 4 MiB: iceoryx2 zero-copy slices vs sockets.
    Payload {
        /// Payload sizes in bytes, comma-separated [default: 64, 256, … 4 MiB in steps of 4].
        #[arg(long)]
        sizes: Option<String>,
        /// Measured messages per size and transport.
        #[arg(long, default_value_t = bench::payload::DEFAULT_MESSAGES)]
        messages: usize,
        /// Transports, comma-separated: iceoryx2, iceoryx2-poll, uds, tcp.
        #[arg(long, default_value = "iceoryx2,uds")]
        transports: String,
        /// iceoryx2 swarm id of the benchmark's services [default: a fresh one].
        #[arg(long)]
        swarm_id: Option<String>,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// The real lock-step swarm (swarm-launch) against the in-process loop on the same hunt:
    /// ticks/s and a per-tick breakdown.
    Swarm {
        /// Swarm sizes N, comma-separated, each 1..=64.
        #[arg(long, default_value = "4,16,64")]
        hunters: String,
        /// HFC iterations per hunt (10 ticks each; capture is switched off).
        #[arg(long, default_value_t = 100)]
        iterations: u32,
        /// The hunt's seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Multi-process runs per N (median reported).
        #[arg(long, default_value_t = 3)]
        swarm_repeats: usize,
        /// In-process runs per N (median reported).
        #[arg(long, default_value_t = 5)]
        sim_repeats: usize,
        /// How the processes wait: spin, block, or spin-then-block:<µs>.
        #[arg(long, default_value_t = hfc_swarm::ipc::WaitStrategy::default())]
        wait: hfc_swarm::ipc::WaitStrategy,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Tick round trip of a 4-hunter swarm split over two hosts (network namespaces, each
    /// process with private /dev/shm and /tmp, everything between them over swarm-bridge)
    /// against the same hunt on one host. Needs root.
    Bridge {
        /// Seeds, each run single-host and split (medians reported).
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// The first seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// In-process environment steps per second (4 hunters, 1 target, 4 obstacles), one
    /// environment on one core and vectorized over every core.
    Sim {
        /// Env steps per measurement.
        #[arg(long, default_value_t = 200_000)]
        steps: u64,
        /// Environment counts of the vectorized runs, comma-separated.
        #[arg(long, default_value = "2,16,256")]
        envs: String,
        /// Threads of the vectorized runs [default: the number of cores].
        #[arg(long)]
        threads: Option<usize>,
        /// Steps per episode before a reset.
        #[arg(long, default_value_t = 100)]
        episode_steps: u32,
        /// Runs per measurement (median reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Action sources, comma-separated strategies (hfc, random, ...).
        #[arg(long, default_value = "hfc,random")]
        strategies: String,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Merge the JSON of several runs (DIR/run*/*.json) into median tables and plots.
    Report {
        /// Directory holding run1/, run2/, ... with ipc.json, payload.json, swarm.json,
        /// sim.json, peers.json.
        #[arg(long, value_name = "DIR")]
        dir: PathBuf,
        /// Where tables.md and the PNG plots go [default: DIR].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// (internal) The far side of a benchmark, started by the benchmark itself.
    #[command(hide = true)]
    Child {
        /// The child's JSON spec.
        spec: String,
    },
}

/// What `swarm eval` evaluates besides whole hunts.
#[derive(Clone, Copy, clap::ValueEnum)]
enum EvalMode {
    /// The planners alone: reaching Dp within one iteration.
    Planner,
}

fn main() -> ExitCode {
    // Started by a launcher as one of the swarm's processes (`swarm launch`, `swarm bench`).
    if let Some(code) = swarm_launch::run_named_role() {
        return code;
    }
    let command = match Cli::parse().command {
        Command::Launch(args) => return swarm_launch::launch::run(*args),
        Command::Ctl(args) => return swarm_launch::ctl::run(&args),
        other => other,
    };
    if matches!(command, Command::Train { .. }) {
        // Training runs candle's matrix products: one thread each is fastest (BENCHMARKS.md,
        // "candle's thread pool"), and the environments already use every core. Set before
        // any thread.
        if std::env::var_os("RAYON_NUM_THREADS").is_none() {
            // SAFETY: still single-threaded; nothing reads the environment concurrently.
            unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
        }
        hfc_swarm::maddpg::tune_allocator_for_training();
    }
    match run(command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarm: {e:#}");
            let bad_input = e
                .downcast_ref::<SimError>()
                .is_some_and(|s| matches!(s, SimError::Config(_) | SimError::World(_)))
                || e.downcast_ref::<hfc_swarm::config::ConfigError>().is_some()
                || e.downcast_ref::<hfc_swarm::record::RecordError>()
                    .is_some_and(hfc_swarm::record::RecordError::is_bad_input)
                || e.downcast_ref::<hfc_plot::PlotError>()
                    .is_some_and(hfc_plot::PlotError::is_bad_input)
                || e.downcast_ref::<hfc_swarm::view::ViewError>()
                    .is_some_and(hfc_swarm::view::ViewError::is_bad_input)
                || e.downcast_ref::<TrainError>()
                    .is_some_and(TrainError::is_bad_input)
                || e.downcast_ref::<BenchError>()
                    .is_some_and(BenchError::is_bad_input);
            ExitCode::from(if bad_input {
                EXIT_BAD_INPUT
            } else {
                EXIT_FAILURE
            } as u8)
        }
    }
}

fn run(command: Command) -> Result<()> {
    match command {
        // `main` runs these: their exit codes are the launcher's and swarm-ctl's own.
        Command::Launch(args) => {
            let code = swarm_launch::launch::run(*args);
            anyhow::ensure!(code == ExitCode::SUCCESS, "the launch failed");
        }
        Command::Ctl(args) => {
            let code = swarm_launch::ctl::run(&args);
            anyhow::ensure!(code == ExitCode::SUCCESS, "swarm-ctl failed");
        }
        Command::Sim { hunt, json, record } => {
            let cfg = hunt.load_config()?;
            let summary = match &record {
                Some(path) => record_sim(&cfg, hunt.seed, path)?,
                None => run_hunt(&cfg, hunt.seed)?,
            };
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                print_summary(&summary);
            }
        }
        Command::Eval {
            mode: Some(EvalMode::Planner),
            hunt,
            episodes,
            threads,
            json,
            ..
        } => {
            let cfg = hunt.load_config()?;
            let threads = threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let kinds = match hunt.planner {
                Some(p) => vec![p],
                None => vec![PlannerKind::Maddpg, PlannerKind::Apf, PlannerKind::Straight],
            };
            let report =
                planner_eval::evaluate_planners(&cfg, hunt.seed, episodes, threads, &kinds)?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print_planner_report(&report);
            }
        }
        Command::Train {
            seed,
            config,
            envs,
            updates,
            out,
            policy_out,
            resume,
            threads,
            progress_every,
            json,
        } => {
            let cfg = match (&config, envs) {
                (None, None) if resume => None,
                _ => {
                    let mut cfg = match &config {
                        Some(path) => Config::from_file(path)?,
                        None => Config::default(),
                    };
                    if let Some(e) = envs {
                        cfg.train.envs = e;
                    }
                    // The planner key plays no part in training: check the rest.
                    let mut check = cfg.clone();
                    check.planner = PlannerKind::Straight;
                    check.validate()?;
                    Some(cfg)
                }
            };
            let threads = threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let out = out
                .unwrap_or_else(|| PathBuf::from(format!("runs/train-seed{}", seed.unwrap_or(0))));
            let run = TrainRun {
                cfg,
                seed,
                updates,
                out,
                policy_out,
                resume,
                threads,
                source: std::env::args().collect::<Vec<_>>().join(" "),
                progress_every_s: progress_every,
            };
            let report = train::run(&run, &mut |p| {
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
                )
            })?;
            for s in &report.skipped {
                eprintln!("skipped an unloadable checkpoint: {s}");
            }
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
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
                println!(
                    "policy {} (agent {}; success / contacts per episode by agent: {})",
                    report.policy.display(),
                    report.agent,
                    scores.join(", ")
                );
            }
        }
        Command::Eval {
            mode: None,
            hunt,
            episodes,
            threads,
            json,
            compare,
            markdown,
            record_dir,
        } => {
            if compare || record_dir.is_some() {
                return eval_compare_or_record(
                    &hunt, episodes, threads, json, markdown, record_dir,
                );
            }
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
        Command::Bench { bench } => run_bench(bench)?,
        Command::Replay(cmd) => return replay(cmd),
        Command::Plot(cmd) => return plot(cmd),
        Command::Top(args) => hfc_swarm::view::run_top(&args)?,
        Command::BenchRecord(cmd) => return bench_record(cmd),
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

/// Prints `report` as one JSON object, or `table` for people.
fn emit<T: serde::Serialize>(json: bool, report: &T, table: impl FnOnce() -> String) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(report)?);
    } else {
        print!("{}", table());
    }
    Ok(())
}

fn run_bench(cmd: BenchCommand) -> Result<()> {
    let exe = std::env::current_exe()?;
    let spawner = bench::self_spawner(exe, vec!["bench".into(), "child".into()]);
    match cmd {
        BenchCommand::Ipc {
            hunters,
            transports,
            rounds,
            rounds_large,
            warmup,
            swarm_id,
            iceoryx2_wait,
            json,
        } => {
            let mut opts =
                bench::ipc::IpcBenchOptions::new(bench::parse_list("--hunters", &hunters)?);
            opts.transports = bench::parse_list("--transports", &transports)?;
            opts.rounds = rounds;
            opts.rounds_large = rounds_large;
            opts.warmup = warmup;
            if let Some(w) = iceoryx2_wait {
                opts.iceoryx2_wait = w;
            }
            if let Some(id) = swarm_id {
                hfc_swarm::ipc::swarm_prefix(&id)
                    .map_err(|e| BenchError::BadInput(e.to_string()))?;
                opts.swarm_id = id;
            }
            if !json {
                println!("{}", bench::MachineInfo::current());
                println!(
                    "{} rounds per transport and N (N > {}: {}), warm-up first; robots answer at once",
                    opts.rounds,
                    bench::ipc::LARGE_SWARM,
                    opts.rounds_for(u32::MAX)
                );
            }
            if !json {
                eprint!("{}", bench::ipc::table_header());
            }
            // Progress on stderr, as each measurement ends; the final table has the ratios.
            let report = bench::ipc::run(&opts, &spawner, &mut |r| {
                if !json {
                    eprint!("{}", bench::ipc::table_row(r));
                }
            })?;
            emit(json, &report, || bench::ipc::table(&report.results))?;
        }
        BenchCommand::Payload {
            sizes,
            messages,
            transports,
            swarm_id,
            json,
        } => {
            let mut opts = bench::payload::PayloadBenchOptions::default();
            if let Some(s) = sizes {
                opts.sizes = bench::parse_list("--sizes", &s)?;
            }
            opts.messages = messages;
            opts.transports = bench::parse_list("--transports", &transports)?;
            if let Some(id) = swarm_id {
                hfc_swarm::ipc::swarm_prefix(&id)
                    .map_err(|e| BenchError::BadInput(e.to_string()))?;
                opts.swarm_id = id;
            }
            if !json {
                println!("{}", bench::MachineInfo::current());
            }
            let report = bench::payload::run(&opts, &spawner, &mut |_| {})?;
            emit(json, &report, || bench::payload::table(&report.results))?;
        }
        BenchCommand::Swarm {
            hunters,
            iterations,
            seed,
            swarm_repeats,
            sim_repeats,
            wait,
            json,
        } => {
            let mut opts =
                bench::swarm::SwarmBenchOptions::new(bench::parse_list("--hunters", &hunters)?);
            opts.iterations = iterations;
            opts.seed = seed;
            opts.swarm_repeats = swarm_repeats;
            opts.sim_repeats = sim_repeats;
            opts.wait = wait;
            if !json {
                println!("{}", bench::MachineInfo::current());
            }
            let report = bench::swarm::run(&opts, &mut |_| {})?;
            emit(json, &report, || bench::swarm::table(&report.results))?;
        }
        BenchCommand::Bridge { runs, seed, json } => {
            let opts = bench::bridge::BridgeBenchOptions {
                runs,
                seed,
                ..Default::default()
            };
            if !json {
                println!("{}", bench::MachineInfo::current());
            }
            let report = bench::bridge::run(&opts, &mut |r| {
                if !json {
                    eprint!("{}", bench::bridge::row(r));
                }
            })?;
            emit(json, &report, || bench::bridge::summary(&report))?;
        }
        BenchCommand::Sim {
            steps,
            envs,
            threads,
            episode_steps,
            repeats,
            strategies,
            json,
        } => {
            let mut opts = bench::sim::SimBenchOptions {
                steps,
                envs: bench::parse_list("--envs", &envs)?,
                episode_steps,
                repeats,
                ..Default::default()
            };
            if let Some(t) = threads {
                opts.threads = t;
            }
            opts.strategies = strategies
                .split(',')
                .map(|s| {
                    <hfc_swarm::config::StrategyKind as clap::ValueEnum>::from_str(s.trim(), false)
                        .map_err(|_| {
                            BenchError::BadInput(format!("--strategies: unknown strategy {s:?}"))
                        })
                })
                .collect::<Result<_, _>>()?;
            if !json {
                println!("{}", bench::MachineInfo::current());
            }
            let report = bench::sim::run(&opts, &mut |_| {})?;
            emit(json, &report, || bench::sim::table(&report.results))?;
        }
        BenchCommand::Report { dir, out } => {
            let out = out.unwrap_or_else(|| dir.clone());
            let written = bench::report::write_report(&dir, &out)?;
            for path in written {
                println!("{}", path.display());
            }
        }
        BenchCommand::Child { spec } => bench::run_child(&spec)?,
    }
    Ok(())
}

fn print_planner_report(r: &planner_eval::PlannerEvalReport) {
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

// ---- Recordings, figures, the comparison table ----

/// `swarm replay FILE`.
#[derive(clap::Args)]
struct ReplayCmd {
    /// The recording (`swarm sim --record`, `swarm-launch --record`; a `.partial` file too).
    file: PathBuf,
    /// Print one JSON object: the keys of `swarm sim --json`, plus `recording` (complete,
    /// ticks, warnings) and, with --verify, `verify`.
    #[arg(long)]
    json: bool,
    /// Re-run the recorded seed and config in this process and compare trajectory_hash;
    /// exit 1 on a mismatch.
    #[arg(long)]
    verify: bool,
}

/// `swarm plot`.
#[derive(clap::Args)]
struct PlotCmd {
    /// The recording to draw the paper's figures of.
    #[arg(required_unless_present = "eval", conflicts_with = "eval")]
    file: Option<PathBuf>,
    /// A `swarm eval --compare --json` file: draw its capture-iteration histograms instead
    /// (and write its table as DIR/compare.md).
    #[arg(long, value_name = "RESULTS.json")]
    eval: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "plots")]
    out: PathBuf,
}

fn record_sim(cfg: &Config, seed: u64, path: &std::path::Path) -> Result<HuntSummary> {
    let (summary, stats) = hfc_swarm::record::record_hunt(
        cfg,
        seed,
        path,
        hfc_swarm::record::RecordOptions::default(),
    )?;
    eprintln!(
        "recorded {} ticks ({} messages, {:.1} KiB) to {}",
        stats.ticks,
        stats.messages,
        stats.bytes as f64 / 1024.0,
        path.display()
    );
    Ok(summary)
}

fn eval_compare_or_record(
    hunt: &HuntArgs,
    episodes: u64,
    threads: Option<usize>,
    json: bool,
    markdown: bool,
    record_dir: Option<PathBuf>,
) -> Result<()> {
    use hfc_swarm::sim::compare;
    let cfg = hunt.load_config()?;
    let threads =
        threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let style =
        ProgressStyle::with_template("{msg:28} {bar:30} {pos}/{len}  {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    if let Some(dir) = record_dir {
        let bar = ProgressBar::new(episodes).with_style(style);
        bar.set_message("recorded hunts");
        let (report, _) =
            hfc_swarm::record::record_eval(&cfg, hunt.seed, episodes, threads, &dir, &|_| {
                bar.inc(1)
            })?;
        bar.finish_and_clear();
        eprintln!("recorded {episodes} hunts into {}", dir.display());
        if json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            print_report(&report);
        }
        return Ok(());
    }
    let methods = (hfc_swarm::config::StrategyKind::ALL.len()
        * hfc_swarm::config::PlannerKind::ALL.len()) as u64;
    let bar = ProgressBar::new(methods * episodes).with_style(style);
    let report = compare::compare(
        &cfg,
        hunt.seed,
        episodes,
        threads,
        &|m| bar.set_message(m.to_string()),
        &|_| bar.inc(1),
    )?;
    bar.finish_and_clear();
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else if markdown {
        let cmd = format!(
            "swarm eval --compare --episodes {episodes} --seed {}",
            hunt.seed
        );
        print!("{}", compare::markdown_table(&report, &cmd));
    } else {
        print!("{}", compare::text_table(&report));
    }
    Ok(())
}

fn replay(cmd: ReplayCmd) -> Result<()> {
    let rec = hfc_swarm::record::read(&cmd.file)?;
    for w in &rec.warnings {
        eprintln!("swarm replay: warning: {w}");
    }
    let Some(latest) = rec.summary() else {
        anyhow::bail!(hfc_swarm::record::RecordError::BadMetadata {
            path: cmd.file.clone(),
            reason: "the recording holds no summary (cut short before its first iteration)".into()
        });
    };
    if !latest.is_final {
        eprintln!(
            "swarm replay: the hunt's end is not in the recording; summary as of tick {}",
            latest.tick
        );
    }
    let verification = if cmd.verify {
        Some(hfc_swarm::record::replay::verify(&rec)?)
    } else {
        None
    };
    if cmd.json {
        // The summary exactly as `swarm sim --json` prints it (same keys, same float text),
        // followed by the recording's own keys.
        let mut extras = serde_json::json!({
            "recording": {
                "complete": rec.complete,
                "final": latest.is_final,
                "ticks_recorded": rec.frames.len(),
                "events": rec.events.len(),
                "warnings": rec.warnings,
            }
        });
        if let (Some(ver), Some(o)) = (&verification, extras.as_object_mut()) {
            o.insert("verify".into(), serde_json::to_value(ver)?);
        }
        let a = serde_json::to_string(&latest.summary)?;
        let b = serde_json::to_string(&extras)?;
        println!("{},{}", &a[..a.len() - 1], &b[1..]);
    } else {
        print_summary(&latest.summary);
        println!(
            "recording: {} ticks, {} events{}",
            rec.frames.len(),
            rec.events.len(),
            if rec.complete { "" } else { " (incomplete)" }
        );
        if let Some(ver) = &verification {
            println!(
                "verify at tick {}{}: recorded {} · re-run {} · {}",
                ver.tick,
                if ver.at_end { " (end of hunt)" } else { "" },
                ver.recorded_hash,
                ver.replayed_hash,
                if ver.matches { "match" } else { "MISMATCH" }
            );
        }
    }
    if let Some(ver) = verification
        && !ver.matches
    {
        if let Some(note) = &ver.note {
            eprintln!("swarm replay: note: {note}");
        }
        anyhow::bail!(
            "the re-run does not reproduce the recording: trajectory_hash {} recorded, {} now",
            ver.recorded_hash,
            ver.replayed_hash
        );
    }
    Ok(())
}

fn plot(cmd: PlotCmd) -> Result<()> {
    let files = if let Some(path) = &cmd.eval {
        let text = std::fs::read_to_string(path).map_err(|e| hfc_plot::PlotError::Io {
            path: path.clone(),
            source: e,
        })?;
        let report: hfc_swarm::sim::compare::CompareReport =
            serde_json::from_str(&text).map_err(|e| hfc_plot::PlotError::Input {
                path: path.clone(),
                message: format!("not a `swarm eval --compare --json` file: {e}"),
            })?;
        let mut files = hfc_plot::histogram::plot_comparison(&report, &cmd.out)?;
        // The table beside the figure, as markdown, with the command that made the numbers.
        let command = format!(
            "swarm eval --compare --episodes {} --seed {}{}",
            report.episodes,
            report.seed,
            if report.scenario == "random" {
                String::new()
            } else {
                format!(" --scenario {}", report.scenario)
            }
        );
        let md = cmd.out.join("compare.md");
        hfc_swarm::persist::atomic_write(
            &md,
            hfc_swarm::sim::compare::markdown_table(&report, &command).as_bytes(),
        )?;
        files.push(md);
        files
    } else if let Some(file) = &cmd.file {
        let rec = hfc_swarm::record::read(file)?;
        for w in &rec.warnings {
            eprintln!("swarm plot: warning: {w}");
        }
        hfc_plot::figures::plot_recording(&rec, &cmd.out)?
    } else {
        Vec::new()
    };
    for f in &files {
        println!("{}", f.display());
    }
    Ok(())
}

/// `swarm bench-record`.
#[derive(clap::Args)]
struct BenchRecordCmd {
    /// Hunts per measurement (seeds 0..N; capture is switched off so each runs
    /// max_iterations × ticks_per_iteration ticks).
    #[arg(long, default_value_t = 20)]
    hunts: u64,
    /// Measurements of each variant (interleaved hunt by hunt; medians are reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

fn bench_record(cmd: BenchRecordCmd) -> Result<()> {
    let mut cfg = Config::default();
    cfg.capture.min_hunters = cfg.hunters;
    cfg.capture.radius = 0.01;
    let dir = std::env::temp_dir().join(format!("hfc-bench-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let report = bench::record::measure(&cfg, cmd.hunts, cmd.repeats, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    let report = report?;
    if cmd.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", bench::record::table(&report));
    }
    Ok(())
}
