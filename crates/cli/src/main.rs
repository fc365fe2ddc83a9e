//! `swarm`: the in-process tool — one hunt (`sim`), many seeded hunts (`eval`), the
//! configuration (`config`), and the benchmarks (`bench ipc|payload|swarm|bridge|sim|report`, see
//! `BENCHMARKS.md`).
//!
//! Recordings and views: `sim --record FILE`, `eval --record-dir DIR`, `eval --compare`,
//! `replay FILE [--verify]`, `plot FILE --out DIR`, `plot --eval RESULTS.json`, and
//! `top --swarm-id ID` (the live view of a running swarm).
//!
//! Each subcommand is a module with its flags (`Args`) and a `run`; this file only parses the
//! flags, dispatches, and ends the process with the code the error chose ([`failure`]).
//!
//! Exit codes: 0 success (whether or not the target was caught), 2 bad input (configuration,
//! arguments, files), 1 any other failure; `launch` and `ctl` end with the launcher's and
//! `swarm-ctl`'s own codes.

// The flags' doc comments are their `--help` text, where `<N>` is a placeholder, not HTML.
#![allow(rustdoc::invalid_html_tags)]

mod bench;
mod bench_record;
mod config;
mod ctl;
mod eval;
mod failure;
mod launch;
mod output;
mod plot;
mod replay;
mod sim;
mod threads;
mod top;
mod train;

use clap::{Parser, Subcommand};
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
    Sim(sim::Args),
    /// Run N seeded hunts (seeds S..S+N) in parallel and report capture statistics;
    /// `swarm eval planner` scores the planners on reaching Dp instead.
    Eval(eval::Args),
    /// Measure latency and throughput against the alternatives (see BENCHMARKS.md).
    Bench(bench::Args),
    /// Train the MADDPG planner over many environments at once (checkpoints in OUT;
    /// --resume continues exactly) and write the policy file.
    Train(train::Args),
    /// Print a recording's summary (`--json`: the keys of `swarm sim --json`), and with
    /// --verify re-run its seeded hunt and compare trajectory_hash (exit 1 on a mismatch).
    Replay(replay::Args),
    /// Draw the paper's figures (8–17) of a recording as PNG and SVG, or with --eval the
    /// capture-iteration histograms of a `swarm eval --compare --json` file.
    Plot(plot::Args),
    /// The live view of a running swarm (attach by its id): map, robots by role, processes.
    Top(top::Args),
    /// Measure what recording costs the in-process hunt (ticks/s with and without it,
    /// bytes per 1000 ticks).
    BenchRecord(bench_record::Args),
    /// Start and supervise a whole hunt, as `swarm-launch` (this tool also has the Zenoh
    /// bridge for `--role`).
    Launch(Box<launch::Args>),
    /// Control a running swarm through its launcher, as `swarm-ctl`.
    Ctl(ctl::Args),
    /// Show or check the configuration.
    Config(config::Args),
}

fn main() -> ExitCode {
    // Started by a launcher as one of the swarm's processes (`swarm launch`, `swarm bench`).
    if let Some(code) = swarm_launch::run_named_role(Some(hfc_bridge::role::main)) {
        return code;
    }
    // Output piped into `head` and the like ends the tool quietly, as it does any Unix
    // filter, rather than in a panic of `println!` on a closed pipe.
    // SAFETY: setting a signal's disposition to the default, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let result = match Cli::parse().command {
        // Their exit codes are the launcher's and swarm-ctl's own.
        Command::Launch(args) => return launch::run(*args),
        Command::Ctl(args) => return ctl::run(&args),
        Command::Sim(args) => sim::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Train(args) => train::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Top(args) => top::run(&args),
        Command::BenchRecord(args) => bench_record::run(args),
        Command::Config(args) => config::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarm: {e}");
            e.exit_code()
        }
    }
}
