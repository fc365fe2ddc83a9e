//! `swarm bench bridge`: the tick round trip of a 4-hunter swarm split over two hosts against
//! the same hunt on one host. The hosts are network namespaces joined by a veth pair, each
//! process with private `/dev/shm` and `/tmp` ([`hfc_bridge::netns`]), so everything
//! between them crosses `swarm-bridge` over Zenoh TCP; the world and robots 0–1 run on host
//! a, robots 2–3 on host b.
//!
//! The round trip is the world's own measure (`tick_latency_us` of `swarm-launch --json`:
//! publish tick t → every live robot's state for t in). Each seed runs single-host, then
//! split, back to back, so the machine's load falls on both alike; the ratio reported is the
//! median of the per-seed ratios. Needs root (network namespaces); elsewhere it says so and
//! exits 2.

use super::BenchError;
use super::sim::median;
use hfc_bridge::netns::Hosts;
use serde::Serialize;
use std::path::PathBuf;
use std::process::Stdio;
use std::time::Duration;

/// What to run.
#[derive(Debug, Clone)]
pub struct BridgeBenchOptions {
    /// Seeds `seed..seed + runs`, each single-host and split.
    pub runs: usize,
    pub seed: u64,
    /// The launcher (it must have the bridge).
    pub launcher: super::swarm::Launcher,
}

impl Default for BridgeBenchOptions {
    fn default() -> Self {
        BridgeBenchOptions {
            runs: 5,
            seed: 0,
            launcher: super::swarm::Launcher::this_swarm_tool(),
        }
    }
}

/// The world's round trip of one run, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoundTrip {
    pub p50_us: f64,
    pub p99_us: f64,
    pub ticks: u64,
    pub ticks_per_s: f64,
}

/// One seed, both ways.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeRun {
    pub seed: u64,
    pub single_host: RoundTrip,
    pub split: RoundTrip,
    /// Split p50 over single-host p50.
    pub p50_ratio: f64,
    /// Whether both runs ended with the same `trajectory_hash` (they must).
    pub same_hash: bool,
}

/// `swarm bench bridge --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeReport {
    pub hunters: usize,
    pub runs: Vec<BridgeRun>,
    pub single_host_p50_us_median: f64,
    pub split_p50_us_median: f64,
    pub single_host_p99_us_median: f64,
    pub split_p99_us_median: f64,
    /// Median of the per-seed split/single p50 ratios.
    pub p50_ratio_median: f64,
}

const PORT: u16 = 7447;
const LIMIT: Duration = Duration::from_secs(180);

fn round_trip(v: &serde_json::Value) -> Result<(RoundTrip, String), BenchError> {
    if v["finished"] != true {
        return Err(BenchError::Swarm(format!("the hunt did not finish: {v}")));
    }
    let f = |x: &serde_json::Value| x.as_f64().unwrap_or(0.0);
    Ok((
        RoundTrip {
            p50_us: f(&v["tick_latency_us"]["p50"]),
            p99_us: f(&v["tick_latency_us"]["p99"]),
            ticks: v["ticks"].as_u64().unwrap_or(0),
            ticks_per_s: f(&v["ticks_per_s"]),
        },
        v["trajectory_hash"]
            .as_str()
            .unwrap_or_default()
            .to_string(),
    ))
}

/// Run the benchmark; `progress` sees each seed's result as it comes.
pub fn run(
    opts: &BridgeBenchOptions,
    progress: &mut dyn FnMut(&BridgeRun),
) -> Result<BridgeReport, BenchError> {
    if opts.runs == 0 {
        return Err(BenchError::BadInput("--runs must be at least 1".into()));
    }
    let launcher = &opts.launcher;
    if !launcher.program.is_file() {
        return Err(BenchError::BadInput(format!(
            "no launcher at {}",
            launcher.program.display()
        )));
    }
    let hosts = Hosts::make("bb")
        .map_err(|e| BenchError::BadInput(format!("cannot make network namespaces: {e}")))?;
    let program = launcher.program.to_string_lossy().into_owned();
    // What the namespace hosts must still see under their private /tmp: the executable (under
    // /tmp when the checkout is; the shipped policy is inside it).
    let keep: Vec<PathBuf> = launcher
        .program
        .parent()
        .map(std::path::Path::to_path_buf)
        .into_iter()
        .collect();
    let mut runs = Vec::new();
    for k in 0..opts.runs as u64 {
        let seed = (opts.seed + k).to_string();
        let single = launcher
            .command()
            .args(["--hunters", "4", "--seed", &seed, "--json", "--quiet"])
            .arg("--swarm-id")
            .arg(super::unique_swarm_id("bridge1"))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(BenchError::io(format!("start {program}")))?;
        let (single, single_hash) = round_trip(&super::swarm::wait_json(single, LIMIT)?)?;
        let id = super::unique_swarm_id("bridge2");
        let endpoint = format!("tcp/{}:{PORT}", Hosts::ADDR_A);
        let args = |role: &str, ids: &str, zenoh: &str| -> Vec<String> {
            let flags = [
                "--role",
                role,
                "--hunters",
                "4",
                "--seed",
                &seed,
                "--robot-ids",
                ids,
                "--swarm-id",
                &id,
                zenoh,
                &endpoint,
                "--json",
                "--quiet",
            ];
            launcher
                .args
                .iter()
                .cloned()
                .chain(flags.iter().map(|s| s.to_string()))
                .collect()
        };
        let spawn = |ns: &str, args: Vec<String>| {
            Hosts::command(ns, &keep, &program, &args)
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(BenchError::io("start swarm-launch on a namespace host"))
        };
        let robots = spawn(&hosts.b, args("robots", "2-3", "--zenoh-connect"))?;
        let world = spawn(&hosts.a, args("world", "0-1", "--zenoh-listen"))?;
        let world = super::swarm::wait_json(world, LIMIT);
        let robots = super::swarm::wait_json(robots, LIMIT);
        let (split, split_hash) = round_trip(&world?)?;
        robots?;
        let run = BridgeRun {
            seed: opts.seed + k,
            single_host: single,
            split,
            p50_ratio: if single.p50_us > 0.0 {
                split.p50_us / single.p50_us
            } else {
                0.0
            },
            same_hash: single_hash == split_hash,
        };
        progress(&run);
        runs.push(run);
    }
    let pick = |f: &dyn Fn(&BridgeRun) -> f64| median(&runs.iter().map(f).collect::<Vec<_>>());
    Ok(BridgeReport {
        hunters: 4,
        single_host_p50_us_median: pick(&|r| r.single_host.p50_us),
        split_p50_us_median: pick(&|r| r.split.p50_us),
        single_host_p99_us_median: pick(&|r| r.single_host.p99_us),
        split_p99_us_median: pick(&|r| r.split.p99_us),
        p50_ratio_median: pick(&|r| r.p50_ratio),
        runs,
    })
}

/// One seed as a line of the table.
pub fn row(r: &BridgeRun) -> String {
    format!(
        "seed {:>3}  single host p50 {:>8.1} µs  p99 {:>8.1} µs  |  split p50 {:>8.1} µs  p99 {:>8.1} µs  |  ×{:.2}{}\n",
        r.seed,
        r.single_host.p50_us,
        r.single_host.p99_us,
        r.split.p50_us,
        r.split.p99_us,
        r.p50_ratio,
        if r.same_hash {
            ""
        } else {
            "  (trajectory_hash differs!)"
        }
    )
}

/// The medians for people.
pub fn summary(r: &BridgeReport) -> String {
    format!(
        "{} hunters, {} seeds: tick round trip p50 {:.1} µs on one host, {:.1} µs split over two \
         hosts (median ratio ×{:.2}); p99 {:.1} vs {:.1} µs\n",
        r.hunters,
        r.runs.len(),
        r.single_host_p50_us_median,
        r.split_p50_us_median,
        r.p50_ratio_median,
        r.single_host_p99_us_median,
        r.split_p99_us_median
    )
}
