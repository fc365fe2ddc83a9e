//! Many seeded hunts (seeds S..S+N) in parallel over the cores, and their statistics.
//! Results are gathered by seed, so the report does not depend on thread scheduling.

use super::{SimError, run_hunt};
use crate::config::Config;
use crate::world::HuntSummary;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Statistics over an evaluation, as `swarm eval --json` prints them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    pub episodes: u64,
    pub seed: u64,
    pub scenario: String,
    pub strategy: String,
    pub planner: String,
    pub hunters: usize,
    pub captured: u64,
    pub capture_rate: f64,
    /// 95 % Wilson score interval of the capture rate.
    pub capture_rate_ci95: [f64; 2],
    pub capture_iteration_median: Option<f64>,
    pub capture_iteration_p90: Option<f64>,
    pub collisions_per_hunt: f64,
    pub obstacle_collisions_per_hunt: f64,
    pub robot_collisions_per_hunt: f64,
    pub path_length_mean: f64,
    pub wall_time_s: f64,
}

/// The q-quantile (0..=1) of sorted values, linear interpolation.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64))
}

/// Wilson score interval for k successes in n trials at 95 %.
pub fn wilson95(k: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n, z) = (k as f64, n as f64, 1.959_963_985);
    let p = k / n;
    let den = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / den;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / den;
    [(c - h).max(0.0), (c + h).min(1.0)]
}

/// Aggregate hunt summaries into a report.
pub fn report(cfg: &Config, seed: u64, runs: &[HuntSummary], wall_time_s: f64) -> EvalReport {
    let n = runs.len() as u64;
    let captured = runs.iter().filter(|r| r.captured).count() as u64;
    let mut iters: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.capture_iteration.map(f64::from))
        .collect();
    iters.sort_by(f64::total_cmp);
    let per = |f: &dyn Fn(&HuntSummary) -> f64| {
        if n == 0 {
            0.0
        } else {
            runs.iter().map(f).sum::<f64>() / n as f64
        }
    };
    EvalReport {
        episodes: n,
        seed,
        scenario: cfg.scenario.name().into(),
        strategy: cfg.strategy.name().into(),
        planner: cfg.planner.name().into(),
        hunters: cfg.hunters,
        captured,
        capture_rate: if n == 0 {
            0.0
        } else {
            captured as f64 / n as f64
        },
        capture_rate_ci95: wilson95(captured, n),
        capture_iteration_median: quantile(&iters, 0.5),
        capture_iteration_p90: quantile(&iters, 0.9),
        collisions_per_hunt: per(&|r| (r.collisions.obstacle + r.collisions.robot) as f64),
        obstacle_collisions_per_hunt: per(&|r| r.collisions.obstacle as f64),
        robot_collisions_per_hunt: per(&|r| r.collisions.robot as f64),
        path_length_mean: per(&|r| {
            r.path_length.iter().map(|l| *l as f64).sum::<f64>() / r.path_length.len().max(1) as f64
        }),
        wall_time_s,
    }
}

/// Run hunts for seeds `seed..seed + episodes` on `threads` threads; `progress` is called
/// after each finished hunt with the count done so far.
pub fn evaluate(
    cfg: &Config,
    seed: u64,
    episodes: u64,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(EvalReport, Vec<HuntSummary>), SimError> {
    cfg.validate()?;
    let start = std::time::Instant::now();
    let runs = run_seeds(seed, episodes, threads, progress, |s| run_hunt(cfg, s))?;
    let wall = start.elapsed().as_secs_f64();
    Ok((report(cfg, seed, &runs, wall), runs))
}

/// `hunt(s)` for every seed `s` in `seed..seed + episodes`, spread over `threads` threads;
/// the results in seed order. The first error stops the remaining seeds and is returned.
/// `progress` is called after each finished hunt with the count done so far.
pub fn run_seeds<T: Send, E: Send>(
    seed: u64,
    episodes: u64,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
    hunt: impl Fn(u64) -> Result<T, E> + Sync,
) -> Result<Vec<T>, E> {
    let next = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let results: Mutex<Vec<Option<T>>> =
        Mutex::new((0..episodes).map(|_| None).collect::<Vec<_>>());
    let first_error: Mutex<Option<E>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= episodes {
                        break;
                    }
                    match hunt(seed.wrapping_add(k)) {
                        Ok(v) => {
                            if let Ok(mut r) = results.lock() {
                                r[k as usize] = Some(v);
                            }
                        }
                        Err(e) => {
                            if let Ok(mut f) = first_error.lock() {
                                f.get_or_insert(e);
                            }
                            next.store(episodes, Ordering::Relaxed);
                        }
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().ok().flatten() {
        return Err(e);
    }
    Ok(results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect())
}
