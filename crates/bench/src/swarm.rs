//! `swarm bench swarm`: the real lock-step swarm (`swarm-launch`: a world process and one
//! process per robot over iceoryx2) against the in-process loop (`swarm sim`) on the same
//! hunt — the cost of being multi-process.
//!
//! The hunt ([`bench_config`]) is the default one with capture switched off (capture radius
//! 1 mm: no three 0.25 m robots fit within it), so every run lasts exactly
//! `iterations × ticks_per_iteration` ticks; throughput is then not cut short by an early
//! capture. Both loops run the same seed and must produce the same trajectory hash
//! (`same_trajectory`), so they did exactly the same work.
//!
//! The per-tick breakdown (means, µs): `tick` is the swarm's wall time per tick
//! (1 / ticks per second, start-up tick excluded by the world); `world_step` is the world
//! process's own work per tick as it measures it (`WorldResult::world_busy_us`: step,
//! observation, publishes and the per-iteration snapshot, taken and handed to the world's
//! writer thread, whose share is `snapshot`); `slowest_robot` (the slowest robot's strategy and planner of each tick) is
//! timed in-process on the identical hunt — the robots' work is the same code on the same
//! inputs, but timing it inside the robot processes would need a field the message layout
//! does not have; `ipc_wait` is the rest, `tick − world_step − slowest_robot`: publishing,
//! waking the robots, collecting their states, and waiting for a core (N robot processes
//! share two). For the in-process loop `world_step` is timed around `World::step` and
//! `World::observe` (no snapshot, no messages).

use super::{BenchError, MachineInfo};
use hfc_core::config::Config;
use hfc_core::robot::Robot;
use hfc_core::sim::Hunt;
use hfc_core::world::World;
use hfc_runtime::ipc::WaitStrategy;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Settings of `swarm bench swarm`.
#[derive(Debug, Clone)]
pub struct SwarmBenchOptions {
    /// Swarm sizes, each `1..=MAX_ROBOTS` (1024).
    pub hunters: Vec<usize>,
    /// HFC iterations per hunt (10 ticks each). Default 100.
    pub iterations: u32,
    /// The hunt's seed.
    pub seed: u64,
    /// Multi-process runs per size (median reported). Default 3.
    pub swarm_repeats: usize,
    /// In-process runs per size (median reported). Default 5.
    pub sim_repeats: usize,
    /// The processes' wait strategy.
    pub wait: WaitStrategy,
    /// The world's area per hunter, m² (None: the default 20 × 20 m for every size).
    pub area_per_hunter: Option<f32>,
    /// The launcher: a program and the arguments before the launcher's flags.
    pub launcher: Launcher,
}

/// How a benchmark starts a launcher: by default this executable (the `swarm` tool) as
/// `swarm launch`, so the benchmark needs no other binary.
#[derive(Debug, Clone)]
pub struct Launcher {
    /// The program (a real path: namespace hosts start it through `ip netns exec`).
    pub program: PathBuf,
    /// The arguments before the launcher's own flags (`launch` for the `swarm` tool).
    pub args: Vec<String>,
}

impl Launcher {
    /// This executable run as `swarm launch`.
    pub fn this_swarm_tool() -> Launcher {
        Launcher {
            program: std::env::current_exe()
                .unwrap_or_else(|_| hfc_runtime::launch::role::self_exe()),
            args: vec!["launch".into()],
        }
    }

    /// A command starting the launcher (its flags still to add).
    pub fn command(&self) -> Command {
        let mut cmd = Command::new(&self.program);
        cmd.args(&self.args);
        cmd
    }
}

impl SwarmBenchOptions {
    /// Defaults, with this executable as the launcher.
    pub fn new(hunters: Vec<usize>) -> SwarmBenchOptions {
        SwarmBenchOptions {
            hunters,
            iterations: 100,
            seed: 0,
            swarm_repeats: 3,
            sim_repeats: 5,
            wait: WaitStrategy::default(),
            area_per_hunter: Some(100.0),
            launcher: Launcher::this_swarm_tool(),
        }
    }
}

/// Per-tick means in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Breakdown {
    pub tick_us: f64,
    pub world_step_us: f64,
    /// The snapshot's share of `world_step_us` (0 in-process).
    #[serde(default)]
    pub snapshot_us: f64,
    pub slowest_robot_us: f64,
    /// All robots' compute added up (what one process does per tick in-process).
    pub robots_total_us: f64,
    /// `tick − world_step − slowest_robot` (for the in-process loop:
    /// `tick − world_step − robots_total`, the loop's own overhead).
    pub ipc_wait_us: f64,
}

/// Round-trip percentiles of the swarm's ticks as the world measured them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TickLatency {
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// One swarm size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwarmResult {
    pub hunters: usize,
    /// Ticks per hunt.
    pub ticks: u64,
    /// Median over the multi-process runs.
    pub swarm_ticks_per_s: f64,
    /// Every multi-process run's ticks per second.
    pub swarm_runs: Vec<f64>,
    /// Tick round trip (publish → all states in) of the median run.
    pub swarm_tick_round_trip: TickLatency,
    /// Median over the in-process runs.
    pub sim_ticks_per_s: f64,
    /// `sim_ticks_per_s / swarm_ticks_per_s`: how many times slower the processes are.
    pub slowdown: f64,
    /// The swarm's per-tick breakdown (see the module docs).
    pub swarm_breakdown: Breakdown,
    /// The in-process loop's per-tick breakdown.
    pub sim_breakdown: Breakdown,
    /// Both loops produced the same trajectory hash (the same hunt, tick for tick).
    pub same_trajectory: bool,
    /// Deadline misses and restarts in the multi-process runs (0 in a healthy run).
    pub deadline_misses: u64,
    pub restarts: u64,
    pub wait: String,
}

/// The result of `swarm bench swarm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwarmReport {
    pub machine: MachineInfo,
    pub iterations: u32,
    pub seed: u64,
    pub results: Vec<SwarmResult>,
}

/// The benchmark hunt: the default one with `hunters`, `iterations` and capture off, in a
/// world of `area_per_hunter` m² per hunter (`world.area_per_hunter`; the default world is
/// 100 at 4 hunters) or, with `None`, the default 20 × 20 m whatever the team's size.
pub fn bench_config(
    hunters: usize,
    iterations: u32,
    area_per_hunter: Option<f32>,
) -> Result<Config, BenchError> {
    let mut cfg = Config {
        hunters,
        ..Config::default()
    };
    cfg.world.area_per_hunter = area_per_hunter;
    cfg.scale_world();
    cfg.world.max_iterations = iterations;
    cfg.capture.radius = 0.001;
    cfg.capture.min_hunters = cfg.capture.min_hunters.min(hunters).max(1);
    cfg.validate()?;
    Ok(cfg)
}

/// Runs every swarm size.
pub fn run(
    opts: &SwarmBenchOptions,
    on_result: &mut dyn FnMut(&SwarmResult),
) -> Result<SwarmReport, BenchError> {
    if opts.hunters.is_empty() || opts.swarm_repeats == 0 || opts.sim_repeats == 0 {
        return Err(BenchError::BadInput(
            "--hunters must not be empty; repeats must be at least 1".into(),
        ));
    }
    check_team_sizes(&opts.hunters)?;
    if !opts.launcher.program.is_file() {
        return Err(BenchError::BadInput(format!(
            "no launcher at {}",
            opts.launcher.program.display()
        )));
    }
    let machine = MachineInfo::current();
    let mut results = Vec::new();
    for &n in &opts.hunters {
        let r = measure(opts, n)?;
        on_result(&r);
        results.push(r);
    }
    Ok(SwarmReport {
        machine,
        iterations: opts.iterations,
        seed: opts.seed,
        results,
    })
}

fn measure(opts: &SwarmBenchOptions, n: usize) -> Result<SwarmResult, BenchError> {
    let cfg = bench_config(n, opts.iterations, opts.area_per_hunter)?;
    // In-process: plain runs for the rate, one timed run for the breakdown.
    let mut sim_runs = Vec::with_capacity(opts.sim_repeats);
    let mut sim_hash = String::new();
    let mut ticks = 0;
    for _ in 0..opts.sim_repeats {
        let hunt = Hunt::new(&cfg, opts.seed)?;
        let start = Instant::now();
        let summary = hunt.run();
        let secs = start.elapsed().as_secs_f64();
        ticks = summary.ticks;
        sim_runs.push(summary.ticks as f64 / secs.max(1e-9));
        sim_hash = summary.trajectory_hash;
    }
    let sim_ticks_per_s = super::sim::median(&sim_runs);
    let timed = timed_hunt(&cfg, opts.seed)?;
    if timed.hash != sim_hash {
        return Err(BenchError::Swarm(
            "the timed in-process hunt differs from the plain one".into(),
        ));
    }

    let run_dir = std::env::temp_dir().join(format!("hfc-bench-swarm-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&run_dir)
        .map_err(BenchError::io(format!("create {}", run_dir.display())))?;
    let outcome = (|| {
        let config_path = run_dir.join("bench.toml");
        let text = toml::to_string(&cfg)
            .map_err(|e| BenchError::Swarm(format!("cannot encode the config: {e}")))?;
        hfc_core::persist::atomic_write(&config_path, text.as_bytes())
            .map_err(|e| BenchError::Swarm(e.to_string()))?;
        let mut launches = Vec::with_capacity(opts.swarm_repeats);
        for _ in 0..opts.swarm_repeats {
            launches.push(launch(opts, &config_path, &run_dir, ticks, n)?);
        }
        Ok::<_, BenchError>(launches)
    })();
    let _ = std::fs::remove_dir_all(&run_dir);
    let mut launches = outcome?;
    launches.sort_by(|a, b| a.ticks_per_s.total_cmp(&b.ticks_per_s));
    let swarm_runs: Vec<f64> = launches.iter().map(|l| l.ticks_per_s).collect();
    let median_run = &launches[launches.len() / 2];
    let swarm_ticks_per_s = super::sim::median(&swarm_runs);

    let per_tick = |v: f64| v / timed.ticks.max(1) as f64;
    let world_step_us = per_tick(timed.world_step_us);
    let slowest_robot_us = per_tick(timed.slowest_robot_us);
    let robots_total_us = per_tick(timed.robots_total_us);
    let swarm_tick_us = 1e6 / swarm_ticks_per_s.max(1e-9);
    let swarm_world_us = median_run.world_busy_us.unwrap_or(world_step_us);
    let sim_tick_us = 1e6 / sim_ticks_per_s.max(1e-9);
    Ok(SwarmResult {
        hunters: n,
        ticks,
        swarm_ticks_per_s,
        swarm_runs,
        swarm_tick_round_trip: median_run.latency,
        sim_ticks_per_s,
        slowdown: sim_ticks_per_s / swarm_ticks_per_s.max(1e-9),
        swarm_breakdown: Breakdown {
            tick_us: swarm_tick_us,
            world_step_us: swarm_world_us,
            snapshot_us: median_run.snapshot_us,
            slowest_robot_us,
            robots_total_us,
            ipc_wait_us: swarm_tick_us - swarm_world_us - slowest_robot_us,
        },
        sim_breakdown: Breakdown {
            tick_us: sim_tick_us,
            world_step_us,
            snapshot_us: 0.0,
            slowest_robot_us,
            robots_total_us,
            ipc_wait_us: sim_tick_us - world_step_us - robots_total_us,
        },
        same_trajectory: launches.iter().all(|l| l.hash == sim_hash),
        deadline_misses: launches.iter().map(|l| l.deadline_misses).sum(),
        restarts: launches.iter().map(|l| l.restarts).sum(),
        wait: match opts.wait {
            WaitStrategy::Auto => format!("auto: {}", opts.wait.resolve(n + 1)),
            other => other.to_string(),
        },
    })
}

/// Time sums of one in-process hunt, microseconds.
pub(crate) struct Timed {
    pub(crate) ticks: u64,
    pub(crate) world_step_us: f64,
    pub(crate) slowest_robot_us: f64,
    pub(crate) robots_total_us: f64,
    pub(crate) hash: String,
}

/// The in-process loop of [`Hunt::step`], with clocks around the world's part and each
/// robot's `act`.
pub(crate) fn timed_hunt(cfg: &Config, seed: u64) -> Result<Timed, BenchError> {
    let mut world =
        World::new(cfg, seed).map_err(|e| BenchError::Sim(hfc_core::sim::SimError::World(e)))?;
    let mut robots: Vec<Robot> = (0..cfg.hunters)
        .map(|i| Robot::new(cfg, seed, i, 0))
        .collect();
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    let (mut world_us, mut slowest_us, mut total_us, mut ticks) = (0.0, 0.0, 0.0, 0u64);
    let mut commands = Vec::with_capacity(cfg.hunters);
    while !world.is_done() {
        let t0 = Instant::now();
        let tick = world.observe();
        let oracle = world.oracle_target();
        let observed = t0.elapsed();
        commands.clear();
        let mut slowest = Duration::ZERO;
        for r in robots.iter_mut() {
            let a = Instant::now();
            let o = r.wants_oracle().then_some(oracle);
            let c = r.act(&tick, world.map(), o);
            let d = a.elapsed();
            slowest = slowest.max(d);
            total_us += us(d);
            commands.push(Some(c.velocity));
        }
        let s = Instant::now();
        world.step(&commands);
        world_us += us(observed + s.elapsed());
        slowest_us += us(slowest);
        ticks += 1;
    }
    Ok(Timed {
        ticks,
        world_step_us: world_us,
        slowest_robot_us: slowest_us,
        robots_total_us: total_us,
        hash: world.summary().trajectory_hash,
    })
}

/// What one `swarm-launch --json` run reported.
struct Launch {
    ticks_per_s: f64,
    /// From the world's result file (`None` if it has no such field).
    world_busy_us: Option<f64>,
    snapshot_us: f64,
    latency: TickLatency,
    hash: String,
    deadline_misses: u64,
    restarts: u64,
}

fn launch(
    opts: &SwarmBenchOptions,
    config: &std::path::Path,
    run_dir: &std::path::Path,
    ticks: u64,
    hunters: usize,
) -> Result<Launch, BenchError> {
    let swarm_id = super::unique_swarm_id("swarm");
    let child = opts
        .launcher
        .command()
        .arg("--swarm-id")
        .arg(&swarm_id)
        .arg("--wait")
        .arg(opts.wait.to_string())
        .arg("--config")
        .arg(config)
        .arg("--seed")
        .arg(opts.seed.to_string())
        .arg("--run-dir")
        .arg(run_dir)
        .args(["--json", "--quiet"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(BenchError::io(format!(
            "start {}",
            opts.launcher.program.display()
        )))?;
    // Generous: a 64-robot tick on a loaded 2-core machine can take milliseconds, and a host
    // starts a few robot processes per second (docs/ARCHITECTURE.md, "Limits of a host").
    let limit = Duration::from_secs(120)
        + Duration::from_millis(20 * ticks)
        + Duration::from_millis(500 * hunters as u64);
    let v = wait_json(child, limit)?;
    let text = v.to_string();
    let num = |k: &str| v.get(k).and_then(serde_json::Value::as_f64);
    let lat = |k: &str| {
        v.get("tick_latency_us")
            .and_then(|l| l.get(k))
            .and_then(serde_json::Value::as_f64)
            .unwrap_or(0.0)
    };
    let ticks_per_s =
        num("ticks_per_s").ok_or_else(|| BenchError::Swarm(format!("no ticks_per_s in {text}")))?;
    if v.get("finished").and_then(serde_json::Value::as_bool) != Some(true) {
        return Err(BenchError::Swarm(format!(
            "the hunt did not finish: {text}"
        )));
    }
    let world: Option<hfc_runtime::swarm::WorldResult> = hfc_core::persist::read_json(
        &run_dir.join("world.result"),
        hfc_runtime::swarm::world_node::RESULT_KIND,
    )
    .ok();
    Ok(Launch {
        ticks_per_s,
        world_busy_us: world.as_ref().map(|w| w.world_busy_us).filter(|x| *x > 0.0),
        snapshot_us: world.as_ref().map_or(0.0, |w| w.snapshot_us),
        latency: TickLatency {
            p50_us: lat("p50"),
            p99_us: lat("p99"),
            max_us: lat("max"),
        },
        hash: v
            .get("trajectory_hash")
            .and_then(serde_json::Value::as_str)
            .unwrap_or_default()
            .to_string(),
        deadline_misses: num("deadline_misses").unwrap_or(0.0) as u64,
        restarts: v
            .get("restarts")
            .and_then(serde_json::Value::as_array)
            .map_or(0, |a| a.iter().filter_map(serde_json::Value::as_u64).sum()),
    })
}

/// Wait (at most `limit`, then SIGINT and SIGKILL) for a `swarm-launch --json` child with
/// piped stdout and stderr, and return the JSON it printed; a failed exit is an error with
/// its stderr. Both pipes are read while the child runs: a launcher whose stderr fills the
/// pipe (a 1,024-robot swarm's warnings) would otherwise block on its write and never end.
pub(super) fn wait_json(
    child: std::process::Child,
    limit: Duration,
) -> Result<serde_json::Value, BenchError> {
    wait_json_and_stderr(child, limit).map(|(v, _)| v)
}

/// As [`wait_json`], also returning what the child wrote on stderr.
pub(super) fn wait_json_and_stderr(
    mut child: std::process::Child,
    limit: Duration,
) -> Result<(serde_json::Value, String), BenchError> {
    let drain = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut bytes);
            }
            bytes
        })
    };
    let stdout = drain(child.stdout.take().map(|p| Box::new(p) as _));
    let stderr = drain(child.stderr.take().map(|p| Box::new(p) as _));
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() < limit => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                // SIGINT lets the launcher stop its children in order.
                // SAFETY: kill(2) on our own child's pid.
                unsafe {
                    libc::kill(child.id() as i32, libc::SIGINT);
                }
                let grace = Instant::now() + Duration::from_secs(30);
                while Instant::now() < grace && matches!(child.try_wait(), Ok(None)) {
                    std::thread::sleep(Duration::from_millis(50));
                }
                let _ = child.kill();
                let _ = child.wait();
                return Err(BenchError::Swarm(format!(
                    "swarm-launch did not finish within {limit:?}"
                )));
            }
        }
    };
    let stdout = stdout.join().unwrap_or_default();
    let stderr = stderr.join().unwrap_or_default();
    let text = String::from_utf8_lossy(&stdout);
    if !status.success() {
        return Err(BenchError::Swarm(format!(
            "swarm-launch exited with {status}: {}",
            String::from_utf8_lossy(&stderr).trim()
        )));
    }
    let v = serde_json::from_str(text.trim())
        .map_err(|e| BenchError::Swarm(format!("swarm-launch printed no JSON ({e}): {text}")))?;
    Ok((v, String::from_utf8_lossy(&stderr).into_owned()))
}

/// The results as an aligned text table.
pub fn table(results: &[SwarmResult]) -> String {
    let mut out = format!(
        "{:>3} {:>6}  {:>10} {:>11} {:>8}  {:>9} {:>9} {:>9} {:>9} {:>9}  {:>9} {:>9}  {}\n",
        "N",
        "ticks",
        "swarm t/s",
        "in-proc t/s",
        "slowdown",
        "tick µs",
        "world µs",
        "snap µs",
        "robot µs",
        "ipc µs",
        "rt p50 µs",
        "rt p99 µs",
        "same hunt"
    );
    for r in results {
        let b = &r.swarm_breakdown;
        out.push_str(&format!(
            "{:>3} {:>6}  {:>10.0} {:>11.0} {:>7.1}×  {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}  {:>9.1} {:>9.1}  {}\n",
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
            if r.same_trajectory { "yes" } else { "NO" }
        ));
    }
    out
}

/// `--hunters`: every team size in 1..=[`shm_layout::MAX_ROBOTS`] (the swarm and floor
/// benchmarks both start one process per hunter).
pub(crate) fn check_team_sizes(hunters: &[usize]) -> Result<(), BenchError> {
    match hunters
        .iter()
        .find(|n| **n == 0 || **n > shm_layout::MAX_ROBOTS)
    {
        Some(n) => Err(BenchError::BadInput(format!(
            "--hunters {n}: each size must be in 1..={}",
            shm_layout::MAX_ROBOTS
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_hunt_runs_every_tick_and_timing_does_not_change_it() {
        let cfg = bench_config(4, 3, Some(100.0)).expect("config");
        let summary = Hunt::new(&cfg, 5).expect("hunt").run();
        assert!(!summary.captured);
        assert_eq!(summary.ticks, 30);
        let timed = timed_hunt(&cfg, 5).expect("timed");
        assert_eq!(timed.ticks, 30);
        assert_eq!(timed.hash, summary.trajectory_hash);
        assert!(timed.robots_total_us >= timed.slowest_robot_us);
    }
}
