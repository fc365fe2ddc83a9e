//! `swarm bench bridge-floor`: Zenoh's own `put()` → callback between the two network-namespace
//! hosts of `swarm bench bridge`, with the bridge's Zenoh configuration and publisher
//! settings ([`hfc_bridge::probe`]), idle and beside a hunt. It separates the floor of the
//! bridge's Zenoh hop (Zenoh, TCP over the veth pair, the thread wake-ups) from what the
//! bridge adds around it.
//!
//! The ping runs on host a (listening, as the world's bridge does), the pong on host b; both
//! are this executable (`swarm bench zenoh-peer`, hidden), started with each [`Variant`]'s
//! environment, so `HFC_BRIDGE_ZENOH` and `ZENOH_RUNTIME` act on them as on the bridges.
//! "Beside a hunt" runs 4-hunter single-host hunts back to back in the root namespace for the
//! whole ping-pong: the world, four robots and the launcher compete for the cores as in a
//! split hunt. Each round runs every variant idle and then beside hunts, back to back.

use super::BenchError;
use super::bridge::Variant;
use super::sim::median;
use hfc_bridge::netns::Hosts;
use hfc_bridge::probe::ProbeReport;
use serde::Serialize;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What to run.
#[derive(Debug, Clone)]
pub struct FloorOptions {
    /// Rounds; each runs every variant idle and beside hunts.
    pub rounds: usize,
    /// Timed messages per ping-pong.
    pub pings: usize,
    /// Bytes per message (136: a 4-hunter world tick).
    pub size: usize,
    /// Pause between an answer and the next message.
    pub gap: Duration,
    /// Also beside hunts (not only idle).
    pub beside_hunts: bool,
    pub launcher: super::swarm::Launcher,
    pub variants: Vec<Variant>,
}

impl Default for FloorOptions {
    fn default() -> Self {
        FloorOptions {
            rounds: 3,
            pings: 2000,
            size: 136,
            gap: Duration::from_micros(200),
            beside_hunts: true,
            launcher: super::swarm::Launcher::this_swarm_tool(),
            variants: vec![Variant::default()],
        }
    }
}

/// One ping-pong.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FloorRun {
    pub round: usize,
    pub variant: String,
    /// Whether hunts ran beside it, and how many finished meanwhile.
    pub beside_hunts: bool,
    pub hunts: u64,
    pub probe: ProbeReport,
}

/// Medians over the rounds of each run's p50 (and p99), µs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FloorSummary {
    pub variant: String,
    pub env: Vec<(String, String)>,
    pub beside_hunts: bool,
    pub out_p50_us: f64,
    pub back_p50_us: f64,
    pub put_call_p50_us: f64,
    pub round_trip_p50_us: f64,
    pub out_p99_us: f64,
    pub back_p99_us: f64,
}

/// `swarm bench bridge-floor --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FloorReport {
    pub size: usize,
    pub pings: usize,
    pub gap_us: u64,
    pub runs: Vec<FloorRun>,
    pub summaries: Vec<FloorSummary>,
}

/// Another port than `swarm bench bridge`'s, so that both may run at once.
const PORT: u16 = 7448;
const LIMIT: Duration = Duration::from_secs(120);

/// Run the benchmark; `progress` sees each ping-pong as it ends.
pub fn run(
    opts: &FloorOptions,
    progress: &mut dyn FnMut(&FloorRun),
) -> Result<FloorReport, BenchError> {
    if opts.rounds == 0 || opts.pings == 0 {
        return Err(BenchError::BadInput(
            "--rounds and --pings must be at least 1".into(),
        ));
    }
    if opts.size < hfc_bridge::probe::MIN_SIZE {
        return Err(BenchError::BadInput(format!(
            "--size must be at least {}",
            hfc_bridge::probe::MIN_SIZE
        )));
    }
    if opts.variants.is_empty() {
        return Err(BenchError::BadInput("no variant to run".into()));
    }
    let launcher = &opts.launcher;
    let hosts = Hosts::make("bf")
        .map_err(|e| BenchError::BadInput(format!("cannot make network namespaces: {e}")))?;
    let program = launcher.program.to_string_lossy().into_owned();
    let keep: Vec<PathBuf> = launcher
        .program
        .parent()
        .map(std::path::Path::to_path_buf)
        .into_iter()
        .collect();
    let endpoint = format!("tcp/{}:{PORT}", Hosts::ADDR_A);
    let mut runs = Vec::new();
    for round in 0..opts.rounds {
        for variant in &opts.variants {
            for beside in [false, true] {
                if beside && !opts.beside_hunts {
                    continue;
                }
                let peer = |ns: &str, role: &str, flags: Vec<String>| {
                    let args: Vec<String> = ["bench", "zenoh-peer", role]
                        .iter()
                        .map(|s| s.to_string())
                        .chain(flags)
                        .chain([
                            "--size".to_string(),
                            opts.size.to_string(),
                            "--pings".to_string(),
                            opts.pings.to_string(),
                            "--gap-us".to_string(),
                            opts.gap.as_micros().to_string(),
                        ])
                        .collect();
                    Hosts::command(ns, &keep, &program, &args)
                        .envs(variant.env.iter().map(|(k, v)| (k, v)))
                        .stdin(Stdio::null())
                        .stdout(Stdio::piped())
                        .stderr(Stdio::piped())
                        .spawn()
                        .map_err(BenchError::io("start a zenoh peer on a namespace host"))
                };
                let hunting = Arc::new(AtomicBool::new(beside));
                let hunts = beside.then(|| {
                    let (launcher, hunting) = (launcher.clone(), hunting.clone());
                    std::thread::spawn(move || hunt_until(&launcher, &hunting))
                });
                let pong = peer(&hosts.b, "pong", vec!["--connect".into(), endpoint.clone()]);
                let ping = peer(&hosts.a, "ping", vec!["--listen".into(), endpoint.clone()]);
                let result = match (pong, ping) {
                    (Ok(pong), Ok(ping)) => {
                        let report = super::swarm::wait_json(ping, LIMIT);
                        let _ = super::swarm::wait_json_and_stderr(pong, Duration::from_secs(10));
                        report
                    }
                    (Err(e), Ok(mut other)) | (Ok(mut other), Err(e)) => {
                        let _ = other.kill();
                        let _ = other.wait();
                        Err(e)
                    }
                    (Err(e), Err(_)) => Err(e),
                };
                hunting.store(false, Ordering::SeqCst);
                let hunts = match hunts.map(std::thread::JoinHandle::join) {
                    Some(Ok(n)) => n?,
                    Some(Err(_)) => return Err(BenchError::ThreadPanicked),
                    None => 0,
                };
                let probe: ProbeReport = serde_json::from_value(result?)
                    .map_err(|e| BenchError::Child(format!("the ping's report: {e}")))?;
                let run = FloorRun {
                    round,
                    variant: variant.name.clone(),
                    beside_hunts: beside,
                    hunts,
                    probe,
                };
                progress(&run);
                runs.push(run);
            }
        }
    }
    let summaries = opts
        .variants
        .iter()
        .flat_map(|v| [(v, false), (v, true)])
        .filter(|(_, beside)| !beside || opts.beside_hunts)
        .map(|(v, beside)| {
            let of: Vec<&ProbeReport> = runs
                .iter()
                .filter(|r| r.variant == v.name && r.beside_hunts == beside)
                .map(|r| &r.probe)
                .collect();
            let med = |f: &dyn Fn(&ProbeReport) -> f64| {
                median(&of.iter().map(|p| f(p)).collect::<Vec<_>>())
            };
            FloorSummary {
                variant: v.name.clone(),
                env: v.env.clone(),
                beside_hunts: beside,
                out_p50_us: med(&|p| p.out.p50_us),
                back_p50_us: med(&|p| p.back.p50_us),
                put_call_p50_us: med(&|p| p.put_call.p50_us),
                round_trip_p50_us: med(&|p| p.round_trip.p50_us),
                out_p99_us: med(&|p| p.out.p99_us),
                back_p99_us: med(&|p| p.back.p99_us),
            }
        })
        .collect();
    Ok(FloorReport {
        size: opts.size,
        pings: opts.pings,
        gap_us: opts.gap.as_micros() as u64,
        runs,
        summaries,
    })
}

/// Single-host 4-hunter hunts, one after another, while `hunting`: how many finished.
fn hunt_until(launcher: &super::swarm::Launcher, hunting: &AtomicBool) -> Result<u64, BenchError> {
    let mut finished = 0u64;
    let mut seed = 0u64;
    while hunting.load(Ordering::SeqCst) {
        let child = launcher
            .command()
            .args(["--hunters", "4", "--json", "--quiet", "--seed"])
            .arg(seed.to_string())
            .arg("--swarm-id")
            .arg(super::unique_swarm_id("bfloor"))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(BenchError::io("start swarm-launch beside the probe"))?;
        super::swarm::wait_json(child, LIMIT)?;
        finished += 1;
        seed = (seed + 1) % 1000;
    }
    Ok(finished)
}

/// The medians for people.
pub fn summary(r: &FloorReport) -> String {
    let mut out = format!(
        "Zenoh put() → callback between the namespace hosts, {} B messages, {} per run, {} µs \
         apart; medians over the rounds of each run's p50 (µs):\n  {:<24} {:<14} {:>8} {:>8} {:>8} {:>11} {:>8} {:>8}\n",
        r.size,
        r.pings,
        r.gap_us,
        "variant",
        "beside",
        "out",
        "back",
        "put()",
        "round trip",
        "out p99",
        "back p99"
    );
    for s in &r.summaries {
        out += &format!(
            "  {:<24} {:<14} {:>8.1} {:>8.1} {:>8.1} {:>11.1} {:>8.1} {:>8.1}\n",
            s.variant,
            if s.beside_hunts { "hunts" } else { "idle" },
            s.out_p50_us,
            s.back_p50_us,
            s.put_call_p50_us,
            s.round_trip_p50_us,
            s.out_p99_us,
            s.back_p99_us
        );
    }
    out
}

/// One ping-pong as a line of progress.
pub fn row(r: &FloorRun) -> String {
    format!(
        "round {} {:<20} {:<6} out p50 {:>7.1} µs  back p50 {:>7.1} µs  put() {:>6.1} µs  round trip {:>7.1} µs  lost {}  hunts {}\n",
        r.round,
        r.variant,
        if r.beside_hunts { "hunts" } else { "idle" },
        r.probe.out.p50_us,
        r.probe.back.p50_us,
        r.probe.put_call.p50_us,
        r.probe.round_trip.p50_us,
        r.probe.lost,
        r.hunts
    )
}
