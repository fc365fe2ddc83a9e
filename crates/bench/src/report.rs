//! Merging benchmark runs and rendering them for `BENCHMARKS.md`: `swarm bench report` reads
//! the JSON files several runs of `scripts/bench.sh` left (`<dir>/run*/{ipc,payload,swarm,
//! sim}.json`, and `peers.json` from `scripts/bench_peers.py`), takes the median of every
//! number over the runs (the machine is shared and noisy; a median of runs is what the tables
//! quote), and writes markdown tables and the PNG plots ([`super::plot`]).
//!
//! Invariant: every figure written comes from a JSON file a benchmark produced; nothing is
//! typed in. A run that lacks a file is skipped for that table; the tables say how many runs
//! each median is over.

use super::ipc::{IpcReport, IpcResult, add_ratios};
use super::payload::{PayloadReport, PayloadResult};
use super::sim::{SimReport, SimResult, median};
use super::swarm::{Breakdown, SwarmReport, SwarmResult, TickLatency};
use super::{BenchError, MachineInfo, Percentiles};
use serde::de::DeserializeOwned;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Every run's reports, read from a results directory.
#[derive(Debug, Default)]
pub struct Runs {
    pub ipc: Vec<IpcReport>,
    pub payload: Vec<PayloadReport>,
    pub swarm: Vec<SwarmReport>,
    pub sim: Vec<SimReport>,
    /// `scripts/bench_peers.py`'s JSON (any shape), one per run that has it.
    pub peers: Vec<serde_json::Value>,
    /// The wait-strategy search: `dir/waits/*.json`, each a `swarm bench ipc` report of
    /// iceoryx2 with one `--iceoryx2-wait` against the baselines.
    pub waits: Vec<IpcReport>,
}

/// Reads `dir/run*/<kind>.json` (runs in name order).
pub fn read_runs(dir: &Path) -> Result<Runs, BenchError> {
    let mut run_dirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| BenchError::BadInput(format!("{}: {e}", dir.display())))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("run"))
        })
        .collect();
    run_dirs.sort();
    let mut runs = Runs::default();
    let waits = dir.join("waits");
    if waits.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&waits)
            .map_err(|e| BenchError::BadInput(format!("{}: {e}", waits.display())))?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        for f in files {
            if let Some(r) = read_json(&f)? {
                runs.waits.push(r);
            }
        }
    }
    for d in &run_dirs {
        if let Some(r) = read_json(&d.join("ipc.json"))? {
            runs.ipc.push(r);
        }
        if let Some(r) = read_json(&d.join("payload.json"))? {
            runs.payload.push(r);
        }
        if let Some(r) = read_json(&d.join("swarm.json"))? {
            runs.swarm.push(r);
        }
        if let Some(r) = read_json(&d.join("sim.json"))? {
            runs.sim.push(r);
        }
        if let Some(r) = read_json(&d.join("peers.json"))? {
            runs.peers.push(r);
        }
    }
    Ok(runs)
}

fn read_json<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, BenchError> {
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| BenchError::BadInput(format!("{}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| BenchError::BadInput(format!("{}: {e}", path.display())))
}

fn median_percentiles(ps: &[Percentiles]) -> Percentiles {
    let m = |f: fn(&Percentiles) -> f64| median(&ps.iter().map(f).collect::<Vec<_>>());
    Percentiles {
        p50_us: m(|p| p.p50_us),
        p90_us: m(|p| p.p90_us),
        p99_us: m(|p| p.p99_us),
        p999_us: m(|p| p.p999_us),
        max_us: m(|p| p.max_us),
    }
}

/// Per (transport, N), the median of every number over the runs (ratios recomputed from the
/// medians). Order: as in the first run.
pub fn merge_ipc(reports: &[IpcReport]) -> Vec<IpcResult> {
    let mut keys: Vec<(super::Transport, u32)> = Vec::new();
    for r in reports.iter().flat_map(|r| &r.results) {
        if !keys.contains(&(r.transport, r.hunters)) {
            keys.push((r.transport, r.hunters));
        }
    }
    let mut out: Vec<IpcResult> = keys
        .into_iter()
        .map(|(t, n)| {
            let same: Vec<&IpcResult> = reports
                .iter()
                .flat_map(|r| &r.results)
                .filter(|r| r.transport == t && r.hunters == n)
                .collect();
            let mut m = same[0].clone();
            m.round_trip =
                median_percentiles(&same.iter().map(|r| r.round_trip).collect::<Vec<_>>());
            m.one_way = median_percentiles(&same.iter().map(|r| r.one_way).collect::<Vec<_>>());
            m.rounds_per_s = median(&same.iter().map(|r| r.rounds_per_s).collect::<Vec<_>>());
            m.timeouts = same.iter().map(|r| r.timeouts).sum();
            m
        })
        .collect();
    out.sort_by_key(|r| {
        (
            r.hunters,
            super::Transport::ALL.iter().position(|t| *t == r.transport),
        )
    });
    add_ratios(&mut out);
    out
}

/// Per (transport, size), the median over the runs.
pub fn merge_payload(reports: &[PayloadReport]) -> Vec<PayloadResult> {
    let mut keys: Vec<(super::Transport, usize)> = Vec::new();
    for r in reports.iter().flat_map(|r| &r.results) {
        if !keys.contains(&(r.transport, r.payload_bytes)) {
            keys.push((r.transport, r.payload_bytes));
        }
    }
    let mut out: Vec<PayloadResult> = keys
        .into_iter()
        .map(|(t, s)| {
            let same: Vec<&PayloadResult> = reports
                .iter()
                .flat_map(|r| &r.results)
                .filter(|r| r.transport == t && r.payload_bytes == s)
                .collect();
            let mut m = same[0].clone();
            m.one_way = median_percentiles(&same.iter().map(|r| r.one_way).collect::<Vec<_>>());
            m
        })
        .collect();
    let base: Vec<(usize, f64)> = out
        .iter()
        .filter(|r| r.transport == super::Transport::Iceoryx2)
        .map(|r| (r.payload_bytes, r.one_way.p50_us))
        .collect();
    for r in &mut out {
        r.p50_ratio_to_iceoryx2 = base
            .iter()
            .find(|(s, _)| *s == r.payload_bytes)
            .map(|(_, b)| r.one_way.p50_us / b);
    }
    out
}

/// Per N, the median over the runs.
pub fn merge_swarm(reports: &[SwarmReport]) -> Vec<SwarmResult> {
    let mut ns: Vec<usize> = reports
        .iter()
        .flat_map(|r| r.results.iter().map(|x| x.hunters))
        .collect();
    ns.sort_unstable();
    ns.dedup();
    ns.into_iter()
        .map(|n| {
            let same: Vec<&SwarmResult> = reports
                .iter()
                .flat_map(|r| &r.results)
                .filter(|r| r.hunters == n)
                .collect();
            let m = |f: &dyn Fn(&SwarmResult) -> f64| {
                median(&same.iter().map(|r| f(r)).collect::<Vec<_>>())
            };
            let b = |f: &dyn Fn(&Breakdown) -> f64, sim: bool| {
                m(&|r: &SwarmResult| {
                    f(if sim {
                        &r.sim_breakdown
                    } else {
                        &r.swarm_breakdown
                    })
                })
            };
            let breakdown = |sim: bool| Breakdown {
                tick_us: b(&|x| x.tick_us, sim),
                world_step_us: b(&|x| x.world_step_us, sim),
                snapshot_us: b(&|x| x.snapshot_us, sim),
                slowest_robot_us: b(&|x| x.slowest_robot_us, sim),
                robots_total_us: b(&|x| x.robots_total_us, sim),
                ipc_wait_us: b(&|x| x.ipc_wait_us, sim),
            };
            let swarm_ticks_per_s = m(&|r| r.swarm_ticks_per_s);
            let sim_ticks_per_s = m(&|r| r.sim_ticks_per_s);
            SwarmResult {
                hunters: n,
                ticks: same[0].ticks,
                swarm_ticks_per_s,
                swarm_runs: same.iter().flat_map(|r| r.swarm_runs.clone()).collect(),
                swarm_tick_round_trip: TickLatency {
                    p50_us: m(&|r| r.swarm_tick_round_trip.p50_us),
                    p99_us: m(&|r| r.swarm_tick_round_trip.p99_us),
                    max_us: m(&|r| r.swarm_tick_round_trip.max_us),
                },
                sim_ticks_per_s,
                slowdown: sim_ticks_per_s / swarm_ticks_per_s.max(1e-9),
                swarm_breakdown: breakdown(false),
                sim_breakdown: breakdown(true),
                same_trajectory: same.iter().all(|r| r.same_trajectory),
                deadline_misses: same.iter().map(|r| r.deadline_misses).sum(),
                restarts: same.iter().map(|r| r.restarts).sum(),
                wait: same[0].wait.clone(),
            }
        })
        .collect()
}

/// Per (strategy, envs, threads), the median over the runs.
pub fn merge_sim(reports: &[SimReport]) -> Vec<SimResult> {
    let mut keys: Vec<(String, bool, usize, usize)> = Vec::new();
    for r in reports.iter().flat_map(|r| &r.results) {
        let k = (r.strategy.clone(), r.maddpg_obs, r.envs, r.threads);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(s, o, e, t)| {
            let same: Vec<&SimResult> = reports
                .iter()
                .flat_map(|r| &r.results)
                .filter(|r| r.strategy == s && r.maddpg_obs == o && r.envs == e && r.threads == t)
                .collect();
            let mut m = same[0].clone();
            m.env_steps_per_s = median(&same.iter().map(|r| r.env_steps_per_s).collect::<Vec<_>>());
            m.runs = same.iter().flat_map(|r| r.runs.clone()).collect();
            m.us_per_step_per_thread = t as f64 * 1e6 / m.env_steps_per_s.max(1e-9);
            m
        })
        .collect()
}

/// A peer measurement read from `peers.json`: `{"peers": [{"name", "envs", "threads",
/// "env_steps_per_s", ...}]}` (rows with `"skipped"` are listed as such).
#[derive(Debug, Clone, PartialEq)]
pub struct PeerRow {
    pub name: String,
    pub envs: u64,
    pub threads: u64,
    /// Median over the runs; `None` when every run skipped it.
    pub env_steps_per_s: Option<f64>,
    pub note: String,
    pub runs: usize,
}

/// Per (peer, envs, threads), the median over the runs.
pub fn merge_peers(values: &[serde_json::Value]) -> Vec<PeerRow> {
    let mut rows: Vec<PeerRow> = Vec::new();
    let mut samples: Vec<Vec<f64>> = Vec::new();
    for v in values {
        for p in v
            .get("peers")
            .and_then(serde_json::Value::as_array)
            .into_iter()
            .flatten()
        {
            let name = p
                .get("name")
                .and_then(|x| x.as_str())
                .unwrap_or("?")
                .to_string();
            let envs = p.get("envs").and_then(|x| x.as_u64()).unwrap_or(0);
            let threads = p.get("threads").and_then(|x| x.as_u64()).unwrap_or(0);
            let note = p
                .get("skipped")
                .or_else(|| p.get("note"))
                .and_then(|x| x.as_str())
                .unwrap_or("")
                .to_string();
            let rate = p.get("env_steps_per_s").and_then(|x| x.as_f64());
            let i = match rows
                .iter()
                .position(|r| r.name == name && r.envs == envs && r.threads == threads)
            {
                Some(i) => i,
                None => {
                    rows.push(PeerRow {
                        name,
                        envs,
                        threads,
                        env_steps_per_s: None,
                        note,
                        runs: 0,
                    });
                    samples.push(Vec::new());
                    rows.len() - 1
                }
            };
            if let Some(x) = rate.filter(|x| x.is_finite() && *x > 0.0) {
                samples[i].push(x);
            }
        }
    }
    for (r, s) in rows.iter_mut().zip(&samples) {
        r.runs = s.len();
        r.env_steps_per_s = (!s.is_empty()).then(|| median(s));
    }
    rows
}

fn machine_line(m: &MachineInfo) -> String {
    format!("{} · {} CPUs · Linux {}", m.cpu_model, m.cpus, m.kernel)
}

fn loads(ms: &[&MachineInfo]) -> String {
    ms.iter()
        .map(|m| format!("{:.1}", m.load_average[0]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The markdown tables of every benchmark found in `runs`.
pub fn markdown(runs: &Runs) -> String {
    let mut md = String::new();
    if let Some(m) = runs
        .ipc
        .first()
        .map(|r| &r.machine)
        .or(runs.sim.first().map(|r| &r.machine))
    {
        let _ = writeln!(md, "Machine: {}.\n", machine_line(m));
    }
    if !runs.ipc.is_empty() {
        let rows = merge_ipc(&runs.ipc);
        let ms: Vec<&MachineInfo> = runs.ipc.iter().map(|r| &r.machine).collect();
        let _ = writeln!(
            md,
            "### Fan-out round (`swarm bench ipc`), median of {} runs (1-min load at start: {})\n",
            runs.ipc.len(),
            loads(&ms)
        );
        md.push_str("| transport | N | rounds | round trip p50 / p90 / p99 / p99.9 / max µs | one way p50 / p99 / p99.9 µs | rounds/s | p50 ÷ iceoryx2 | p99 ÷ iceoryx2 |\n|---|---:|---:|---|---|---:|---:|---:|\n");
        for r in &rows {
            let rt = &r.round_trip;
            let ow = &r.one_way;
            let (a, b) = r.ratio_to_iceoryx2.map_or(("–".into(), "–".into()), |x| {
                (
                    format!("{:.2}", x.round_trip_p50),
                    format!("{:.2}", x.round_trip_p99),
                )
            });
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.1} / {:.1} / {:.1} / {:.1} / {:.0} | {:.1} / {:.1} / {:.1} | {:.0} | {a} | {b} |",
                r.transport.name(),
                r.hunters,
                r.rounds,
                rt.p50_us,
                rt.p90_us,
                rt.p99_us,
                rt.p999_us,
                rt.max_us,
                ow.p50_us,
                ow.p99_us,
                ow.p999_us,
                r.rounds_per_s
            );
        }
        md.push('\n');
    }
    if !runs.waits.is_empty() {
        md.push_str(&wait_table(&runs.waits));
    }
    if !runs.payload.is_empty() {
        let rows = merge_payload(&runs.payload);
        let _ = writeln!(
            md,
            "### One-way latency against payload size (`swarm bench payload`), median of {} runs\n",
            runs.payload.len()
        );
        md.push_str("| payload | transport | messages | p50 µs | p90 µs | p99 µs | p99.9 µs | max µs | p50 ÷ iceoryx2 |\n|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
        let mut sorted = rows.clone();
        sorted.sort_by_key(|r| {
            (
                r.payload_bytes,
                super::Transport::ALL.iter().position(|t| *t == r.transport),
            )
        });
        for r in &sorted {
            let p = &r.one_way;
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} | {} |",
                human_bytes(r.payload_bytes),
                r.transport.name(),
                r.messages,
                p.p50_us,
                p.p90_us,
                p.p99_us,
                p.p999_us,
                p.max_us,
                r.p50_ratio_to_iceoryx2
                    .map_or("–".to_string(), |x| format!("{x:.2}"))
            );
        }
        md.push('\n');
    }
    if !runs.swarm.is_empty() {
        let rows = merge_swarm(&runs.swarm);
        let _ = writeln!(
            md,
            "### Lock-step swarm against the in-process loop (`swarm bench swarm`), median of {} runs\n",
            runs.swarm.len()
        );
        md.push_str("| N | ticks | swarm ticks/s | in-process ticks/s | slowdown | swarm tick µs = world step (of it snapshot) + slowest robot + IPC wait | tick round trip p50 / p99 µs | same hunt |\n|---:|---:|---:|---:|---:|---|---|---|\n");
        for r in &rows {
            let b = &r.swarm_breakdown;
            let _ = writeln!(
                md,
                "| {} | {} | {:.0} | {:.0} | {:.1}× | {:.1} = {:.1} ({:.1}) + {:.1} + {:.1} | {:.1} / {:.1} | {} |",
                r.hunters,
                r.ticks,
                r.swarm_ticks_per_s,
                r.sim_ticks_per_s,
                r.slowdown,
                b.tick_us,
                b.world_step_us,
                b.snapshot_us,
                b.slowest_robot_us,
                b.ipc_wait_us,
                r.swarm_tick_round_trip.p50_us,
                r.swarm_tick_round_trip.p99_us,
                if r.same_trajectory { "yes" } else { "no" }
            );
        }
        md.push('\n');
    }
    if !runs.sim.is_empty() {
        let rows = merge_sim(&runs.sim);
        let s = &runs.sim[0];
        let _ = writeln!(
            md,
            "### In-process environment steps (`swarm bench sim`: {} hunters, 1 target, {} obstacles, episodes of {} steps), median of {} runs\n",
            s.hunters,
            s.obstacles,
            s.episode_steps,
            runs.sim.len()
        );
        md.push_str("| env | actions | observations | envs | threads | env steps/s | µs per step per core |\n|---|---|---|---:|---:|---:|---:|\n");
        for r in &rows {
            let _ = writeln!(
                md,
                "| hfc-swarm | {} | {} | {} | {} | {:.0} | {:.2} |",
                r.strategy,
                if r.maddpg_obs {
                    "tick + MADDPG obs v1 per robot"
                } else {
                    "tick (poses, fitness)"
                },
                r.envs,
                r.threads,
                r.env_steps_per_s,
                r.us_per_step_per_thread
            );
        }
        for p in merge_peers(&runs.peers) {
            match p.env_steps_per_s {
                Some(x) => {
                    let _ = writeln!(
                        md,
                        "| {} | random | per agent | {} | {} | {:.0} | {:.1} |",
                        p.name,
                        p.envs,
                        p.threads,
                        x,
                        p.threads.max(1) as f64 * 1e6 / x
                    );
                }
                None => {
                    let _ = writeln!(
                        md,
                        "| {} | random | per agent | {} | {} | skipped: {} | |",
                        p.name, p.envs, p.threads, p.note
                    );
                }
            }
        }
        md.push('\n');
    }
    md
}

/// Reads the runs under `dir` and writes `out/tables.md`, `out/latency_vs_hunters.png` and
/// `out/latency_vs_payload.png` (each only if its benchmark has results); returns the paths
/// written.
pub fn write_report(dir: &Path, out: &Path) -> Result<Vec<PathBuf>, BenchError> {
    let runs = read_runs(dir)?;
    if runs.ipc.is_empty()
        && runs.payload.is_empty()
        && runs.swarm.is_empty()
        && runs.sim.is_empty()
    {
        return Err(BenchError::BadInput(format!(
            "no results under {} (expected run*/ipc.json, payload.json, swarm.json, sim.json)",
            dir.display()
        )));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| BenchError::Report(format!("{}: {e}", out.display())))?;
    let mut written = Vec::new();
    let tables = out.join("tables.md");
    hfc_core::persist::atomic_write(&tables, markdown(&runs).as_bytes())
        .map_err(|e| BenchError::Report(e.to_string()))?;
    written.push(tables);
    if !runs.ipc.is_empty() {
        let path = out.join("latency_vs_hunters.png");
        super::plot::latency_vs_hunters(&path, &merge_ipc(&runs.ipc))?;
        written.push(path);
    }
    if !runs.payload.is_empty() {
        let path = out.join("latency_vs_payload.png");
        super::plot::latency_vs_payload(&path, &merge_payload(&runs.payload))?;
        written.push(path);
    }
    Ok(written)
}

/// The wait-strategy search: per iceoryx2 wait strategy and N, the medians over the files of
/// iceoryx2's and UDS's round trip measured in the same invocation.
pub fn wait_table(reports: &[IpcReport]) -> String {
    let mut keys: Vec<(String, u32)> = Vec::new();
    for r in reports.iter().flat_map(|r| &r.results) {
        if r.transport == super::Transport::Iceoryx2 && !keys.contains(&(r.wait.clone(), r.hunters))
        {
            keys.push((r.wait.clone(), r.hunters));
        }
    }
    let mut md = String::from(
        "### Wait strategy search (`swarm bench ipc --iceoryx2-wait W`), medians over the files in `waits/`\n\n\
         | iceoryx2 wait | N | invocations | iceoryx2 p50 / p99 µs | UDS p50 / p99 µs (same invocations) | UDS p50 ÷ iceoryx2 p50 | UDS p99 ÷ iceoryx2 p99 |\n|---|---:|---:|---|---|---:|---:|\n",
    );
    for (wait, n) in keys {
        let (mut ice, mut uds) = (Vec::new(), Vec::new());
        for rep in reports {
            let i = rep.results.iter().find(|r| {
                r.transport == super::Transport::Iceoryx2 && r.wait == wait && r.hunters == n
            });
            let u = rep
                .results
                .iter()
                .find(|r| r.transport == super::Transport::Uds && r.hunters == n);
            if let (Some(i), Some(u)) = (i, u) {
                ice.push(i.round_trip);
                uds.push(u.round_trip);
            }
        }
        if ice.is_empty() {
            continue;
        }
        let (i, u) = (median_percentiles(&ice), median_percentiles(&uds));
        let _ = writeln!(
            md,
            "| {wait} | {n} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.2} | {:.2} |",
            ice.len(),
            i.p50_us,
            i.p99_us,
            u.p50_us,
            u.p99_us,
            u.p50_us / i.p50_us,
            u.p99_us / i.p99_us
        );
    }
    md.push('\n');
    md
}

/// `64 B`, `4 KiB`, `4 MiB`.
pub fn human_bytes(n: usize) -> String {
    if n >= 1 << 20 && n.is_multiple_of(1 << 20) {
        format!("{} MiB", n >> 20)
    } else if n >= 1 << 10 && n.is_multiple_of(1 << 10) {
        format!("{} KiB", n >> 10)
    } else {
        format!("{n} B")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_read_like_people_write_them() {
        assert_eq!(human_bytes(64), "64 B");
        assert_eq!(human_bytes(4096), "4 KiB");
        assert_eq!(human_bytes(4 << 20), "4 MiB");
        assert_eq!(human_bytes(1500), "1500 B");
    }

    #[test]
    fn peers_merge_to_medians_and_keep_skips() {
        let runs = [
            serde_json::json!({"peers": [
                {"name": "mpe2", "envs": 1, "threads": 1, "env_steps_per_s": 100.0},
                {"name": "vmas", "envs": 1, "threads": 2, "skipped": "torch missing"}]}),
            serde_json::json!({"peers": [
                {"name": "mpe2", "envs": 1, "threads": 1, "env_steps_per_s": 300.0}]}),
            serde_json::json!({"peers": [
                {"name": "mpe2", "envs": 1, "threads": 1, "env_steps_per_s": 200.0}]}),
        ];
        let rows = merge_peers(&runs);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].env_steps_per_s, Some(200.0));
        assert_eq!(rows[0].runs, 3);
        assert_eq!(rows[1].env_steps_per_s, None);
        assert_eq!(rows[1].note, "torch missing");
    }
}
