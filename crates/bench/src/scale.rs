//! `swarm bench sim --scale N,…`: what the in-process loop costs per robot and tick as the
//! team grows at a fixed density — issue 18's "cost per robot independent of N".
//!
//! Each size runs the hunt of `swarm bench swarm`'s in-process side ([`bench_config`]: the
//! default hunt, capture off, the world and its obstacle count grown to `area_per_hunter` m²
//! per hunter), so the figures compare with that benchmark's. One run builds the hunt
//! ([`Hunt::new`]: the seeded map with its connectivity check and the start positions, timed
//! apart as `build`) and runs it to its fixed end (timed as the ticks). The sizes are measured
//! round-robin, one run of each per round, so a change in the machine's load falls on every
//! size alike; each figure is the median over the rounds. Besides wall time the calling
//! thread's CPU time is read, which other processes on a loaded machine disturb less.
//!
//! Every run of a size must give the same trajectory hash (the same hunt, tick for tick);
//! a mismatch is an error, never a figure.

use super::swarm::bench_config;
use super::{BenchError, MachineInfo};
use hfc_core::sim::Hunt;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Settings of the scale measurement.
#[derive(Debug, Clone)]
pub struct ScaleOptions {
    /// Team sizes, the first is the reference of the ratios.
    pub hunters: Vec<usize>,
    /// HFC iterations per hunt (10 ticks each).
    pub iterations: u32,
    /// m² of world per hunter (`world.area_per_hunter`).
    pub area_per_hunter: f32,
    /// Rounds (one run of every size each); medians reported.
    pub repeats: usize,
    /// The hunt's seed.
    pub seed: u64,
}

impl Default for ScaleOptions {
    fn default() -> Self {
        ScaleOptions {
            hunters: vec![4, 16, 64, 256],
            iterations: 100,
            area_per_hunter: 100.0,
            repeats: 5,
            seed: 0,
        }
    }
}

/// One team size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaleResult {
    pub hunters: usize,
    /// Obstacles of the scaled world.
    pub obstacles: usize,
    /// World side lengths, metres.
    pub world: [f32; 2],
    /// Ticks per hunt.
    pub ticks: u64,
    /// Median ticks per second (wall time of the ticks, build excluded).
    pub ticks_per_s: f64,
    /// Every run's ticks per second.
    pub runs: Vec<f64>,
    /// Median wall µs per robot and tick.
    pub us_per_robot_tick: f64,
    /// Median CPU µs (the calling thread) per robot and tick.
    pub cpu_us_per_robot_tick: f64,
    /// `us_per_robot_tick` over the first size's.
    pub ratio_to_first: f64,
    /// `cpu_us_per_robot_tick` over the first size's.
    pub cpu_ratio_to_first: f64,
    /// Median wall milliseconds of building the hunt (map, its checks, start positions).
    pub build_ms: f64,
    /// `build_ms` over the wall time of the hunt's ticks.
    pub build_per_hunt: f64,
    /// The hunt's trajectory hash (the same in every run).
    pub trajectory_hash: String,
}

/// The result of the scale measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaleReport {
    pub machine: MachineInfo,
    pub iterations: u32,
    pub area_per_hunter: f32,
    pub seed: u64,
    pub results: Vec<ScaleResult>,
}

/// One run's clocks.
struct Run {
    build_s: f64,
    ticks_s: f64,
    ticks_cpu_s: f64,
    ticks: u64,
    hash: String,
}

/// CPU time of the calling thread, seconds.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own.
    unsafe {
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts);
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn run_once(cfg: &hfc_core::config::Config, seed: u64) -> Result<Run, BenchError> {
    let t0 = Instant::now();
    let mut hunt = Hunt::new(cfg, seed)?;
    let build_s = t0.elapsed().as_secs_f64();
    let (t1, c1) = (Instant::now(), thread_cpu_s());
    while hunt.step() {}
    let ticks_cpu_s = thread_cpu_s() - c1;
    let ticks_s = t1.elapsed().as_secs_f64();
    let summary = hunt.world().summary();
    Ok(Run {
        build_s,
        ticks_s,
        ticks_cpu_s,
        ticks: summary.ticks,
        hash: summary.trajectory_hash,
    })
}

/// Runs every size `repeats` times, round-robin; `on_round` is told each finished round.
pub fn run(
    opts: &ScaleOptions,
    on_round: &mut dyn FnMut(usize),
) -> Result<ScaleReport, BenchError> {
    if opts.hunters.is_empty() || opts.repeats == 0 || opts.iterations == 0 {
        return Err(BenchError::BadInput(
            "--scale must name a size; repeats and iterations must be at least 1".into(),
        ));
    }
    let cfgs = opts
        .hunters
        .iter()
        .map(|&n| bench_config(n, opts.iterations, Some(opts.area_per_hunter)))
        .collect::<Result<Vec<_>, _>>()?;
    let machine = MachineInfo::current();
    let mut runs: Vec<Vec<Run>> = cfgs.iter().map(|_| Vec::new()).collect();
    for round in 0..opts.repeats {
        for (cfg, mine) in cfgs.iter().zip(&mut runs) {
            let r = run_once(cfg, opts.seed)?;
            if let Some(first) = mine.first()
                && first.hash != r.hash
            {
                return Err(BenchError::Nondeterministic(format!(
                    "{} hunters: two runs of seed {} gave hashes {} and {}",
                    cfg.hunters, opts.seed, first.hash, r.hash
                )));
            }
            mine.push(r);
        }
        on_round(round + 1);
    }
    let med = |v: Vec<f64>| super::sim::median(&v);
    let mut results: Vec<ScaleResult> = Vec::new();
    for (cfg, mine) in cfgs.iter().zip(&runs) {
        let n = cfg.hunters as f64;
        let ticks = mine[0].ticks;
        let robot_ticks = n * ticks.max(1) as f64;
        let rates: Vec<f64> = mine
            .iter()
            .map(|r| r.ticks as f64 / r.ticks_s.max(1e-9))
            .collect();
        let us = med(mine.iter().map(|r| r.ticks_s * 1e6 / robot_ticks).collect());
        let cpu = med(mine
            .iter()
            .map(|r| r.ticks_cpu_s * 1e6 / robot_ticks)
            .collect());
        let build_ms = med(mine.iter().map(|r| r.build_s * 1e3).collect());
        let build_per_hunt = med(mine
            .iter()
            .map(|r| r.build_s / r.ticks_s.max(1e-9))
            .collect());
        let (first_us, first_cpu) = results.first().map_or((us, cpu), |f| {
            (f.us_per_robot_tick, f.cpu_us_per_robot_tick)
        });
        results.push(ScaleResult {
            hunters: cfg.hunters,
            obstacles: cfg.world.obstacle_count,
            world: [cfg.world.width, cfg.world.height],
            ticks,
            ticks_per_s: med(rates.clone()),
            runs: rates,
            us_per_robot_tick: us,
            cpu_us_per_robot_tick: cpu,
            ratio_to_first: us / first_us.max(1e-12),
            cpu_ratio_to_first: cpu / first_cpu.max(1e-12),
            build_ms,
            build_per_hunt,
            trajectory_hash: mine[0].hash.clone(),
        });
    }
    Ok(ScaleReport {
        machine,
        iterations: opts.iterations,
        area_per_hunter: opts.area_per_hunter,
        seed: opts.seed,
        results,
    })
}

/// The results as an aligned text table.
pub fn table(results: &[ScaleResult]) -> String {
    let mut out = format!(
        "{:>5} {:>9} {:>6} {:>12} {:>13} {:>9} {:>13} {:>9} {:>10} {:>10}  {}\n",
        "N",
        "obstacles",
        "ticks",
        "ticks/s",
        "µs/robot-tick",
        "÷ first",
        "cpu µs/r-tick",
        "÷ first",
        "build ms",
        "build/hunt",
        "hash"
    );
    for r in results {
        out.push_str(&format!(
            "{:>5} {:>9} {:>6} {:>12.1} {:>13.3} {:>9.2} {:>13.3} {:>9.2} {:>10.1} {:>10.2}  {}\n",
            r.hunters,
            r.obstacles,
            r.ticks,
            r.ticks_per_s,
            r.us_per_robot_tick,
            r.ratio_to_first,
            r.cpu_us_per_robot_tick,
            r.cpu_ratio_to_first,
            r.build_ms,
            r.build_per_hunt,
            r.trajectory_hash
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_size_is_measured_and_compared_with_the_first() {
        let opts = ScaleOptions {
            hunters: vec![2, 8],
            iterations: 2,
            repeats: 2,
            ..ScaleOptions::default()
        };
        let mut rounds = 0;
        let report = run(&opts, &mut |r| rounds = r).expect("scale");
        assert_eq!(rounds, 2);
        assert_eq!(report.results.len(), 2);
        let (a, b) = (&report.results[0], &report.results[1]);
        assert_eq!((a.hunters, b.hunters), (2, 8));
        assert_eq!(a.ratio_to_first, 1.0);
        assert!(b.world[0] > a.world[0], "the world grows with the team");
        for r in &report.results {
            assert_eq!(r.runs.len(), 2);
            assert_eq!(r.ticks, 20);
            assert!(r.ticks_per_s.is_finite() && r.ticks_per_s > 0.0);
            assert!(r.build_ms > 0.0 && r.us_per_robot_tick > 0.0);
            assert_eq!(r.trajectory_hash.len(), 16);
        }
    }
}
