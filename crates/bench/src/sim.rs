//! `swarm bench sim`: in-process environment steps per second, on one core and vectorized
//! over many environments on every core — the number to hold against MPE2 and VMAS
//! (`scripts/bench_peers.py` measures them the same way).
//!
//! The environment is the peers' `simple_tag` size: 4 hunters, 1 target, 4 obstacles
//! ([`env_config`]). One env step is one [`Hunt::step`]: the world's tick observation is built
//! ([`hfc_core::world::World::observe`]), every robot acts once on it (strategy and planner),
//! and the world applies the moves (swept contacts), senses every robot's fitness φ (the
//! paper's reward signal; MADDPG's own reward module does not exist yet), hashes the poses and
//! tests capture. Episodes have a fixed length (`episode_steps`, capture switched off so that
//! every episode runs to it, like MPE's `max_cycles`); the reset (a new seeded map and start
//! positions) is counted in the time, as the peers' `reset()` is.
//!
//! Two action sources: `hfc` (the paper's strategy with the straight planner: the real
//! robot brains) and `random` (random desired positions, the closest to the peers' random
//! actions). Each is measured as is and with the MADDPG observation of every robot built
//! after every step (`maddpg_obs`: [`hfc_learn::task::observe_into`], observation v1 —
//! Dp direction and distance, own velocity, a 16-ray range ring, the 3 nearest robots — what
//! a learning planner would consume, like the peers' per-agent observations). Every number is
//! the median over `repeats` runs.
//!
//! Several thread counts (`--threads 1,2`) are measured alternately: each repeat runs every
//! thread count once, so a change in the machine's load falls on all of them alike. Besides
//! the wall-clock rate each run reads the process's CPU time, so `cores_used` (CPU time over
//! wall time) says how much of the machine the threads got, and `cpu_us_per_step` what a step
//! costs whatever the other processes took.

use super::{BenchError, MachineInfo};
use hfc_core::config::{Config, StrategyKind};
use hfc_core::sim::Hunt;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Settings of `swarm bench sim`.
#[derive(Debug, Clone)]
pub struct SimBenchOptions {
    /// Hunters (peers: chasers). Default 4.
    pub hunters: usize,
    /// Obstacles. Default 4.
    pub obstacles: usize,
    /// Steps of an episode before it is reset. Default 100.
    pub episode_steps: u32,
    /// Env steps measured per run and environment count (spread over the environments).
    pub steps: u64,
    /// Environment counts for the vectorized runs (the single-env run is always done).
    pub envs: Vec<usize>,
    /// Thread counts of the vectorized runs (each measured, alternately); default every core.
    pub threads: Vec<usize>,
    /// Runs per measurement; the median is reported.
    pub repeats: usize,
    /// Action sources.
    pub strategies: Vec<StrategyKind>,
    /// Seed of the first episode (episode k of environment e uses a seed derived from both).
    pub seed: u64,
    /// Also measure every shape with the MADDPG observations built each step.
    pub maddpg_obs: bool,
}

impl Default for SimBenchOptions {
    fn default() -> Self {
        SimBenchOptions {
            hunters: 4,
            obstacles: 4,
            episode_steps: 100,
            steps: 200_000,
            envs: vec![2, 16, 256],
            threads: vec![std::thread::available_parallelism().map_or(1, |n| n.get())],
            repeats: 5,
            strategies: vec![StrategyKind::Hfc, StrategyKind::Random],
            seed: 0,
            maddpg_obs: true,
        }
    }
}

/// One measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimResult {
    /// `hfc` or `random`.
    pub strategy: String,
    /// Whether every robot's MADDPG observation was built after each step.
    #[serde(default)]
    pub maddpg_obs: bool,
    pub envs: usize,
    pub threads: usize,
    /// Env steps per run.
    pub steps: u64,
    /// Median env steps per second over the runs.
    pub env_steps_per_s: f64,
    /// Every run's env steps per second.
    pub runs: Vec<f64>,
    /// Median microseconds per env step (per thread: threads × 1e6 / rate).
    pub us_per_step_per_thread: f64,
    /// Median process CPU microseconds per env step (every thread's).
    #[serde(default)]
    pub cpu_us_per_step: f64,
    /// Median CPU time over wall time of the runs: the cores the threads got.
    #[serde(default)]
    pub cores_used: f64,
}

/// The result of `swarm bench sim`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReport {
    pub machine: MachineInfo,
    pub hunters: usize,
    pub obstacles: usize,
    pub episode_steps: u32,
    pub results: Vec<SimResult>,
}

/// The environment: `simple_tag`'s sizes, capture off, fixed episode length.
pub fn env_config(opts: &SimBenchOptions, strategy: StrategyKind) -> Result<Config, BenchError> {
    let mut cfg = Config {
        hunters: opts.hunters,
        strategy,
        ..Config::default()
    };
    cfg.world.obstacle_count = opts.obstacles;
    cfg.world.ticks_per_iteration = opts.episode_steps.clamp(1, 10);
    cfg.world.max_iterations = opts.episode_steps.div_ceil(cfg.world.ticks_per_iteration);
    // No three hunters can be within 1 mm of the target (bodies are 0.25 m discs that never
    // overlap): episodes always run to max_iterations.
    cfg.capture.radius = 0.001;
    cfg.capture.min_hunters = cfg.capture.min_hunters.min(opts.hunters).max(1);
    cfg.validate()?;
    Ok(cfg)
}

/// Runs every measurement.
pub fn run(
    opts: &SimBenchOptions,
    on_result: &mut dyn FnMut(&SimResult),
) -> Result<SimReport, BenchError> {
    if opts.steps == 0 || opts.repeats == 0 || opts.threads.is_empty() || opts.threads.contains(&0)
    {
        return Err(BenchError::BadInput(
            "--steps, --repeats and --threads must be at least 1".into(),
        ));
    }
    if opts.envs.contains(&0) {
        return Err(BenchError::BadInput(
            "--envs must be at least 1 each".into(),
        ));
    }
    let machine = MachineInfo::current();
    let mut results = Vec::new();
    for &strategy in &opts.strategies {
        let cfg = env_config(opts, strategy)?;
        // Each env count with its thread counts (no more threads than envs, no repeats).
        let mut shapes: Vec<(usize, Vec<usize>)> = vec![(1, vec![1])];
        for &e in &opts.envs {
            let mut ts: Vec<usize> = Vec::new();
            for &t in &opts.threads {
                if !ts.contains(&t.min(e)) {
                    ts.push(t.min(e));
                }
            }
            shapes.push((e, ts));
        }
        let obs_modes: &[bool] = if opts.maddpg_obs {
            &[false, true]
        } else {
            &[false]
        };
        for &obs in obs_modes {
            for (envs, counts) in &shapes {
                let envs = *envs;
                let mut runs: Vec<Vec<Measured>> = vec![Vec::new(); counts.len()];
                for r in 0..opts.repeats {
                    for (mine, &threads) in runs.iter_mut().zip(counts) {
                        mine.push(measure(&cfg, opts, envs, threads, r as u64, obs)?);
                    }
                }
                for (mine, &threads) in runs.iter().zip(counts) {
                    let rates: Vec<f64> = mine.iter().map(|m| m.rate).collect();
                    let median_rate = median(&rates);
                    let result = SimResult {
                        strategy: strategy.name().to_string(),
                        maddpg_obs: obs,
                        envs,
                        threads,
                        steps: opts.steps,
                        env_steps_per_s: median_rate,
                        runs: rates,
                        us_per_step_per_thread: threads as f64 * 1e6 / median_rate,
                        cpu_us_per_step: median(
                            &mine.iter().map(|m| m.cpu_us_per_step).collect::<Vec<_>>(),
                        ),
                        cores_used: median(&mine.iter().map(|m| m.cores).collect::<Vec<_>>()),
                    };
                    on_result(&result);
                    results.push(result);
                }
            }
        }
    }
    Ok(SimReport {
        machine,
        hunters: opts.hunters,
        obstacles: opts.obstacles,
        episode_steps: opts.episode_steps,
        results,
    })
}

/// The median of `v` (mean of the middle two for an even count).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => 0.0,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// What one run measured.
#[derive(Debug, Clone, Copy)]
struct Measured {
    /// Env steps per second (wall clock).
    rate: f64,
    /// Process CPU µs per env step.
    cpu_us_per_step: f64,
    /// CPU time over wall time.
    cores: f64,
}

/// CPU time of the whole process (every thread), seconds.
pub(crate) fn process_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own.
    unsafe {
        libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts);
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// One run: `envs` environments stepped round-robin on `threads` threads until `opts.steps`
/// env steps were taken in all.
fn measure(
    cfg: &Config,
    opts: &SimBenchOptions,
    envs: usize,
    threads: usize,
    run: u64,
    obs: bool,
) -> Result<Measured, BenchError> {
    let per_env = opts.steps.div_ceil(envs as u64);
    let seed = opts.seed.wrapping_add(run.wrapping_mul(1_000_003));
    let cpu0 = process_cpu_s();
    let start = Instant::now();
    let taken = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let mine: Vec<usize> = (t..envs).step_by(threads).collect();
                scope.spawn(move || step_envs(cfg, seed, &mine, per_env, obs))
            })
            .collect();
        let mut total = 0u64;
        for h in handles {
            total += h.join().map_err(|_| BenchError::ThreadPanicked)??;
        }
        Ok::<u64, BenchError>(total)
    })?;
    let secs = start.elapsed().as_secs_f64();
    let cpu = process_cpu_s() - cpu0;
    Ok(Measured {
        rate: if secs > 0.0 { taken as f64 / secs } else { 0.0 },
        cpu_us_per_step: cpu * 1e6 / taken.max(1) as f64,
        cores: if secs > 0.0 { cpu / secs } else { 0.0 },
    })
}

/// Steps each environment of `ids` `per_env` times (round-robin), resetting an environment
/// whose episode ended; returns the steps taken.
fn step_envs(
    cfg: &Config,
    seed: u64,
    ids: &[usize],
    per_env: u64,
    obs: bool,
) -> Result<u64, BenchError> {
    let spec = hfc_learn::ObservationSpec::default();
    let mut scratch = hfc_learn::task::ObsScratch::default();
    let mut out: Vec<f32> = Vec::with_capacity(spec.obs_dim());
    let mut checksum = 0.0f32;
    let env_seed =
        |id: usize, episode: u64| seed.wrapping_add((id as u64) << 32).wrapping_add(episode);
    let mut hunts = Vec::with_capacity(ids.len());
    for &id in ids {
        hunts.push((Hunt::new(cfg, env_seed(id, 0))?, 0u64));
    }
    let mut taken = 0u64;
    for _ in 0..per_env {
        for (k, (hunt, episode)) in hunts.iter_mut().enumerate() {
            let running = hunt.step();
            if obs {
                let world = hunt.world();
                for (i, c) in hunt.last_commands().iter().enumerate() {
                    let view = hfc_learn::task::ObsView {
                        pose: world.poses()[i],
                        velocity: c.velocity,
                        dp: c.dp,
                        bodies: world.poses(),
                        body_velocities: hfc_learn::task::BodyVelocities::Given(&[]),
                        map: world.map(),
                        radius: cfg.world.robot_radius,
                        max_speed: cfg.world.max_speed,
                    };
                    hfc_learn::task::observe_into(&spec, &view, &mut scratch, &mut out);
                    checksum += out[0];
                }
            }
            if !running {
                *episode += 1;
                *hunt = Hunt::new(cfg, env_seed(ids[k], *episode))?;
            }
            taken += 1;
        }
    }
    // Keeps the observations from being optimised away.
    std::hint::black_box(checksum);
    Ok(taken)
}

/// The results as an aligned text table.
pub fn table(results: &[SimResult]) -> String {
    let mut out = format!(
        "{:<8} {:>9} {:>5} {:>7} {:>9}  {:>14}  {:>13}  {:>12}  {:>10}\n",
        "strategy",
        "maddpg obs",
        "envs",
        "threads",
        "steps",
        "env steps/s",
        "µs/step/core",
        "cpu µs/step",
        "cores used"
    );
    for r in results {
        out.push_str(&format!(
            "{:<8} {:>9} {:>5} {:>7} {:>9}  {:>14.0}  {:>13.2}  {:>12.2}  {:>10.2}\n",
            r.strategy,
            if r.maddpg_obs { "yes" } else { "no" },
            r.envs,
            r.threads,
            r.steps,
            r.env_steps_per_s,
            r.us_per_step_per_thread,
            r.cpu_us_per_step,
            r.cores_used
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_episodes_run_to_their_fixed_length() {
        let opts = SimBenchOptions {
            episode_steps: 30,
            ..SimBenchOptions::default()
        };
        let cfg = env_config(&opts, StrategyKind::Hfc).expect("config");
        assert_eq!(cfg.world.obstacle_count, 4);
        let mut hunt = Hunt::new(&cfg, 3).expect("hunt");
        let mut steps = 0;
        while hunt.step() {
            steps += 1;
        }
        assert_eq!(steps + 1, 30, "one episode is episode_steps steps");
        assert!(!hunt.world().summary().captured);
    }

    #[test]
    fn vectorized_runs_take_every_step() {
        let opts = SimBenchOptions {
            episode_steps: 7,
            ..SimBenchOptions::default()
        };
        let cfg = env_config(&opts, StrategyKind::Random).expect("config");
        assert_eq!(step_envs(&cfg, 1, &[0, 1, 2], 10, false).ok(), Some(30));
        assert_eq!(step_envs(&cfg, 1, &[0, 1], 10, true).ok(), Some(20));
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
