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
//!
//! Where the split round trip goes: both bridges time each sample hop by hop
//! ([`hfc_bridge::hops`], written to a file named by [`hfc_bridge::role::STATS_ENV`]), and
//! [`HopRow`]s lay them out along the tick's way out and the answers' way back. The namespace
//! hosts share the machine's clock, so the Zenoh hop across them is measured too.
//!
//! Alternatives side by side: each [`Variant`] is a set of environment variables for both
//! hosts of a split run (e.g. [`hfc_bridge::role::ZENOH_ENV`]); each seed runs single-host,
//! then every variant's split hunt, back to back.

use super::BenchError;
use super::sim::median;
use hfc_bridge::BridgeStats;
use hfc_bridge::netns::Hosts;
use serde::Serialize;
use std::path::{Path, PathBuf};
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
    /// The split runs of each seed (at least one); the first is the one `split`,
    /// `p50_ratio` and `hops` of [`BridgeRun`] report.
    pub variants: Vec<Variant>,
}

impl Default for BridgeBenchOptions {
    fn default() -> Self {
        BridgeBenchOptions {
            runs: 5,
            seed: 0,
            launcher: super::swarm::Launcher::this_swarm_tool(),
            variants: vec![Variant::default()],
        }
    }
}

/// A split run's environment, for both hosts' launchers (and so their bridges).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variant {
    pub name: String,
    pub env: Vec<(String, String)>,
}

impl Default for Variant {
    /// The build's own defaults.
    fn default() -> Self {
        Variant {
            name: "default".into(),
            env: Vec::new(),
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = String;

    /// `NAME` or `NAME:VAR=VALUE VAR=VALUE…` (space-separated; a value has no spaces).
    fn from_str(text: &str) -> Result<Self, String> {
        let (name, env) = text.split_once(':').unwrap_or((text, ""));
        if name.is_empty() {
            return Err(format!("variant {text:?}: no name"));
        }
        let env = env
            .split_whitespace()
            .map(|kv| {
                kv.split_once('=')
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .ok_or_else(|| format!("variant {text:?}: {kv:?} is not VAR=VALUE"))
            })
            .collect::<Result<_, _>>()?;
        Ok(Variant {
            name: name.to_string(),
            env,
        })
    }
}

/// One stretch of the split tick round trip, median µs of its samples in one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HopRow {
    /// `tick out`, `robot`, `answer back`, `total`.
    pub leg: &'static str,
    pub hop: &'static str,
    /// Which host's bridge measured it (`a`: the world's, `b`: the robots').
    pub host: &'static str,
    pub p50_us: f64,
    pub p99_us: f64,
}

/// The hops of the breakdown: (leg, what, host, `<service>/<hop>` key of that host's stats).
const HOPS: [(&str, &str, &str, &str); 14] = [
    (
        "tick out",
        "world → bridge (iceoryx2, wake-up)",
        "a",
        "world/tick/bus_to_bridge",
    ),
    ("tick out", "bridge: copy, encode", "a", "world/tick/encode"),
    (
        "tick out",
        "  of Zenoh: inside put()",
        "a",
        "world/tick/put_call",
    ),
    (
        "tick out",
        "Zenoh: put() → other bridge's callback",
        "b",
        "world/tick/zenoh",
    ),
    (
        "tick out",
        "callback → injecting thread",
        "b",
        "world/tick/handoff",
    ),
    (
        "tick out",
        "decode, check, inject (iceoryx2)",
        "b",
        "world/tick/inject",
    ),
    (
        "robot",
        "tick injected → robot's state published",
        "b",
        "robot/state/robot_turnaround",
    ),
    (
        "answer back",
        "robot → bridge (iceoryx2, wake-up)",
        "b",
        "robot/state/bus_to_bridge",
    ),
    (
        "answer back",
        "bridge: copy, encode",
        "b",
        "robot/state/encode",
    ),
    (
        "answer back",
        "  of Zenoh: inside put()",
        "b",
        "robot/state/put_call",
    ),
    (
        "answer back",
        "Zenoh: put() → other bridge's callback",
        "a",
        "robot/state/zenoh",
    ),
    (
        "answer back",
        "callback → injecting thread",
        "a",
        "robot/state/handoff",
    ),
    (
        "answer back",
        "decode, check, inject (iceoryx2)",
        "a",
        "robot/state/inject",
    ),
    (
        "total",
        "tick published → last remote state injected",
        "a",
        "world/tick/bridged_round_trip",
    ),
];

/// The breakdown of one split run from both bridges' statistics and the world's round trip:
/// `HOPS`, then the rest of the world's round trip (the last state injected → the world
/// has every state; a difference of medians).
pub fn hop_rows(a: &BridgeStats, b: &BridgeStats, round_trip: &RoundTrip) -> Vec<HopRow> {
    let mut rows: Vec<HopRow> = HOPS
        .iter()
        .filter_map(|&(leg, hop, host, key)| {
            let stats = if host == "a" { a } else { b };
            stats.hops.get(key).map(|h| HopRow {
                leg,
                hop,
                host,
                p50_us: h.p50_us,
                p99_us: h.p99_us,
            })
        })
        .collect();
    if let Some(bridged) = a.hops.get("world/tick/bridged_round_trip") {
        rows.push(HopRow {
            leg: "total",
            hop: "world's round trip − the bridged one (last state injected → world has all)",
            host: "a",
            p50_us: round_trip.p50_us - bridged.p50_us,
            p99_us: f64::NAN,
        });
    }
    rows.push(HopRow {
        leg: "total",
        hop: "world's round trip (publish → every state in)",
        host: "a",
        p50_us: round_trip.p50_us,
        p99_us: round_trip.p99_us,
    });
    rows
}

/// The world's round trip of one run, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoundTrip {
    pub p50_us: f64,
    pub p99_us: f64,
    pub ticks: u64,
    pub ticks_per_s: f64,
    /// Robot states the world gave up on (`deadline_misses` of `swarm-launch --json`): a
    /// split hunt that misses one cannot end with the single-host hash.
    pub deadline_misses: u64,
}

/// One seed, both ways.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeRun {
    pub seed: u64,
    pub single_host: RoundTrip,
    /// The first variant's split run.
    pub split: RoundTrip,
    /// Split p50 over single-host p50.
    pub p50_ratio: f64,
    /// Whether both runs ended with the same `trajectory_hash` (they must).
    pub same_hash: bool,
    /// The first variant's per-hop breakdown.
    pub hops: Vec<HopRow>,
    /// Every variant's split run, the first included.
    pub variants: Vec<SplitRun>,
}

/// One variant's split run of a seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SplitRun {
    pub variant: String,
    pub split: RoundTrip,
    pub p50_ratio: f64,
    pub same_hash: bool,
    pub hops: Vec<HopRow>,
    /// Ticks the world's host's bridge put from its injecting thread, after the last remote
    /// answer to the tick before (`hfc_bridge::follow`), and its spins that ended without one.
    pub followed: u64,
    pub not_followed: u64,
    /// When the hash differs: the last lines both hosts' launchers wrote on stderr (which
    /// robot missed which tick, what a bridge refused), to find out why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stderr_when_differs: Vec<String>,
}

/// One variant over all seeds: medians of the per-seed figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantSummary {
    pub variant: String,
    pub env: Vec<(String, String)>,
    pub split_p50_us_median: f64,
    pub split_p99_us_median: f64,
    pub p50_ratio_median: f64,
    /// Per hop, the median over the seeds of its per-run p50 (and p99).
    pub hops: Vec<HopRow>,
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
    /// Per variant (the first is the one above).
    pub variants: Vec<VariantSummary>,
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
            deadline_misses: v["deadline_misses"].as_u64().unwrap_or(0),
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
    if opts.variants.is_empty() {
        return Err(BenchError::BadInput("no variant to run".into()));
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
    let stats_dir = std::env::temp_dir().join(super::unique_swarm_id("bridge-stats"));
    std::fs::create_dir_all(&stats_dir)
        .map_err(BenchError::io(format!("create {}", stats_dir.display())))?;
    let _remove = RemoveOnDrop(stats_dir.clone());
    let keep: Vec<PathBuf> = launcher
        .program
        .parent()
        .map(std::path::Path::to_path_buf)
        .into_iter()
        .chain([stats_dir.clone()])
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
        let mut splits = Vec::new();
        for variant in &opts.variants {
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
            let stats_file = |host: &str| stats_dir.join(format!("{id}-{host}.json"));
            let spawn = |ns: &str, args: Vec<String>, host: &str| {
                Hosts::command(ns, &keep, &program, &args)
                    .envs(variant.env.iter().map(|(k, v)| (k, v)))
                    .env(hfc_bridge::role::STATS_ENV, stats_file(host))
                    .stdin(Stdio::null())
                    .stdout(Stdio::piped())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(BenchError::io("start swarm-launch on a namespace host"))
            };
            let robots = spawn(&hosts.b, args("robots", "2-3", "--zenoh-connect"), "b")?;
            let world = spawn(&hosts.a, args("world", "0-1", "--zenoh-listen"), "a")?;
            let world = super::swarm::wait_json_and_stderr(world, LIMIT);
            let robots = super::swarm::wait_json_and_stderr(robots, LIMIT);
            let (world, world_err) = world?;
            let (_, robots_err) = robots?;
            let (split, split_hash) = round_trip(&world)?;
            let same_hash = single_hash == split_hash;
            let stderr_when_differs = if same_hash {
                Vec::new()
            } else {
                tail_lines("a", &world_err)
                    .chain(tail_lines("b", &robots_err))
                    .collect()
            };
            let stats_a = read_stats(&stats_file("a"))?;
            let hops = hop_rows(&stats_a, &read_stats(&stats_file("b"))?, &split);
            splits.push(SplitRun {
                variant: variant.name.clone(),
                split,
                p50_ratio: if single.p50_us > 0.0 {
                    split.p50_us / single.p50_us
                } else {
                    0.0
                },
                same_hash,
                hops,
                followed: stats_a.followed,
                not_followed: stats_a.not_followed,
                stderr_when_differs,
            });
        }
        let first = splits[0].clone();
        let run = BridgeRun {
            seed: opts.seed + k,
            single_host: single,
            split: first.split,
            p50_ratio: first.p50_ratio,
            same_hash: splits.iter().all(|s| s.same_hash),
            hops: first.hops,
            variants: splits,
        };
        progress(&run);
        runs.push(run);
    }
    let pick = |f: &dyn Fn(&BridgeRun) -> f64| median(&runs.iter().map(f).collect::<Vec<_>>());
    let variants = opts
        .variants
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let of: Vec<&SplitRun> = runs.iter().map(|r| &r.variants[i]).collect();
            let med =
                |f: &dyn Fn(&SplitRun) -> f64| median(&of.iter().map(|s| f(s)).collect::<Vec<_>>());
            VariantSummary {
                variant: v.name.clone(),
                env: v.env.clone(),
                split_p50_us_median: med(&|s| s.split.p50_us),
                split_p99_us_median: med(&|s| s.split.p99_us),
                p50_ratio_median: med(&|s| s.p50_ratio),
                hops: median_rows(&of),
            }
        })
        .collect();
    Ok(BridgeReport {
        variants,
        hunters: 4,
        single_host_p50_us_median: pick(&|r| r.single_host.p50_us),
        split_p50_us_median: pick(&|r| r.split.p50_us),
        single_host_p99_us_median: pick(&|r| r.single_host.p99_us),
        split_p99_us_median: pick(&|r| r.split.p99_us),
        p50_ratio_median: pick(&|r| r.p50_ratio),
        runs,
    })
}

/// The last lines of a host's stderr, each prefixed with the host.
fn tail_lines<'a>(host: &'a str, text: &'a str) -> impl Iterator<Item = String> + 'a {
    const KEEP: usize = 40;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let skip = lines.len().saturating_sub(KEEP);
    lines
        .into_iter()
        .skip(skip)
        .map(move |l| format!("host {host}: {l}"))
}

/// Removes a directory (the bridges' statistics files) when dropped.
struct RemoveOnDrop(PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn read_stats(path: &Path) -> Result<BridgeStats, BenchError> {
    let text = std::fs::read_to_string(path).map_err(BenchError::io(format!(
        "read the bridge's statistics {}",
        path.display()
    )))?;
    serde_json::from_str(&text).map_err(|e| BenchError::Swarm(format!("{}: {e}", path.display())))
}

/// Per hop (as the first run lists them), the median over the runs of its p50 and p99.
fn median_rows(runs: &[&SplitRun]) -> Vec<HopRow> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    first
        .hops
        .iter()
        .map(|row| {
            let same = |r: &&SplitRun| {
                r.hops
                    .iter()
                    .find(|h| h.hop == row.hop && h.leg == row.leg)
                    .cloned()
            };
            let all: Vec<HopRow> = runs.iter().filter_map(same).collect();
            HopRow {
                p50_us: median(&all.iter().map(|h| h.p50_us).collect::<Vec<_>>()),
                p99_us: median(&all.iter().map(|h| h.p99_us).collect::<Vec<_>>()),
                ..row.clone()
            }
        })
        .collect()
}

/// One seed as a line of the table.
pub fn row(r: &BridgeRun) -> String {
    let mut out = format!(
        "seed {:>3}  single host p50 {:>8.1} µs  p99 {:>8.1} µs",
        r.seed, r.single_host.p50_us, r.single_host.p99_us,
    );
    for v in &r.variants {
        out += &format!(
            "  |  {} p50 {:>8.1} µs  p99 {:>8.1} µs  ×{:.2}{}",
            v.variant,
            v.split.p50_us,
            v.split.p99_us,
            v.p50_ratio,
            if v.same_hash {
                ""
            } else {
                "  (trajectory_hash differs!)"
            }
        );
        if v.split.deadline_misses > 0 {
            out += &format!("  {} deadline misses", v.split.deadline_misses);
        }
    }
    out + "\n"
}

/// The medians for people, with each variant's per-hop breakdown.
pub fn summary(r: &BridgeReport) -> String {
    let mut out = String::new();
    for v in &r.variants {
        out += &format!(
            "\nvariant {} ({}): split p50 {:.1} µs, ×{:.2} of one host; per hop, median of the runs' p50 / p99 (µs):\n",
            v.variant,
            if v.env.is_empty() {
                "the build's defaults".to_string()
            } else {
                v.env
                    .iter()
                    .map(|(k, x)| format!("{k}={x}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            },
            v.split_p50_us_median,
            v.p50_ratio_median
        );
        for h in &v.hops {
            let p99 = if h.p99_us.is_nan() {
                "–".to_string()
            } else {
                format!("{:.1}", h.p99_us)
            };
            out += &format!(
                "  {:<12} {:<74} {}  {:>8.1}  {:>8}\n",
                h.leg, h.hop, h.host, h.p50_us, p99
            );
        }
    }
    out + &format!(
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
