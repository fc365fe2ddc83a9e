//! Timing helpers for the benchmark binary: one full MADDPG update, and batch-1 actor
//! inference through the hand-written forward and through candle.
//!
//! These functions only measure; they change no global state. Thread count of
//! candle's matmuls follows `RAYON_NUM_THREADS` (set it to 1 for the fastest batch-1 and
//! small-batch work on 2 cores; BENCHMARKS.md, "candle's thread pool and glibc's allocator").

use std::time::Instant;

use candle_core::{Device, Tensor};

use hfc_learn::{
    Actor, AgentLayout, Maddpg, MaddpgConfig, Mlp, ReplayBuffer, Result, TensorResult,
};

/// What one update benchmark measured, in milliseconds per full update (all agents' critic
/// and actor steps and the soft updates).
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateTiming {
    /// Median.
    pub median_ms: f64,
    /// Fastest.
    pub min_ms: f64,
    /// Slowest.
    pub max_ms: f64,
    /// Every sample, in run order.
    pub samples_ms: Vec<f64>,
    /// Median CPU time of the calling thread per update: robust to other processes' load,
    /// but blind to work on other threads (use with `RAYON_NUM_THREADS=1`).
    pub median_thread_cpu_ms: f64,
}

/// Latency percentiles of one batch-1 actor call, in nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActLatency {
    /// Median.
    pub p50_ns: f64,
    /// 99th percentile.
    pub p99_ns: f64,
    /// Slowest.
    pub max_ns: f64,
}

/// CPU time consumed by the calling thread, in milliseconds (0 where unsupported).
pub fn thread_cpu_ms() -> f64 {
    #[cfg(target_os = "linux")]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes one timespec through a valid pointer.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        if rc == 0 {
            return ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6;
        }
        0.0
    }
    #[cfg(not(target_os = "linux"))]
    {
        0.0
    }
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// Times `iters` full updates (after `warmup` untimed ones) of `n_agents` agents observing
/// `obs_dim` values each, with `config` (its batch size and widths set the work).
pub fn bench_update(
    config: &MaddpgConfig,
    n_agents: usize,
    obs_dim: usize,
    warmup: usize,
    iters: usize,
) -> Result<UpdateTiming> {
    bench_update_neighbours(config, n_agents, obs_dim, 0, warmup, iters)
}

/// [`bench_update`] of a learner whose critic sees `neighbours` neighbours' actions
/// (`config.critic_neighbour_actions`, shared), on a buffer with random neighbour slots;
/// with `neighbours` = 0 it is [`bench_update`].
pub fn bench_update_neighbours(
    config: &MaddpgConfig,
    n_agents: usize,
    obs_dim: usize,
    neighbours: usize,
    warmup: usize,
    iters: usize,
) -> Result<UpdateTiming> {
    let layout = AgentLayout::uniform(n_agents, obs_dim)?;
    let mut cfg = config.clone();
    let rows = 4 * cfg.batch_size;
    cfg.buffer_capacity = cfg.buffer_capacity.max(rows);
    cfg.learning_starts = cfg.batch_size;
    let mut learner = Maddpg::with_neighbours(cfg, layout.clone(), 1, neighbours)?;
    let k = learner.neighbours();
    let mut replay = if k == 0 {
        ReplayBuffer::random(&layout, rows, 2)?
    } else {
        ReplayBuffer::random_with_neighbours(&layout, rows, 2, k)?
    };
    for _ in 0..warmup {
        learner.update(&mut replay)?;
    }
    let mut samples_ms = Vec::with_capacity(iters);
    let mut cpu_ms = Vec::with_capacity(iters);
    for _ in 0..iters {
        let (t0, c0) = (Instant::now(), thread_cpu_ms());
        learner.update(&mut replay)?;
        samples_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        cpu_ms.push(thread_cpu_ms() - c0);
    }
    let mut sorted = samples_ms.clone();
    sorted.sort_by(f64::total_cmp);
    cpu_ms.sort_by(f64::total_cmp);
    Ok(UpdateTiming {
        median_ms: median(&sorted),
        min_ms: sorted.first().copied().unwrap_or(0.0),
        max_ms: sorted.last().copied().unwrap_or(0.0),
        samples_ms,
        median_thread_cpu_ms: median(&cpu_ms),
    })
}

fn latency(mut ns: Vec<f64>) -> ActLatency {
    ns.sort_by(f64::total_cmp);
    ActLatency {
        p50_ns: percentile(&ns, 0.5),
        p99_ns: percentile(&ns, 0.99),
        max_ns: ns.last().copied().unwrap_or(0.0),
    }
}

/// Latency of `iters` calls of the hand-written batch-1 forward on `obs`.
pub fn bench_act(actor: &Actor, obs: &[f32], iters: usize) -> Result<ActLatency> {
    let mut ns = Vec::with_capacity(iters);
    let mut sink = 0.0f32;
    for _ in 0..iters {
        let t0 = Instant::now();
        let a = actor.act(std::hint::black_box(obs))?;
        ns.push(t0.elapsed().as_nanos() as f64);
        sink += a[0];
    }
    std::hint::black_box(sink);
    Ok(latency(ns))
}

/// Latency of `iters` batch-1 forwards through candle (tensor from the slice, forward, copy
/// the action out), for comparison with [`bench_act`].
pub fn bench_act_candle(net: &Mlp, obs: &[f32], iters: usize) -> Result<ActLatency> {
    let dev = Device::Cpu;
    let mut ns = Vec::with_capacity(iters);
    let mut sink = 0.0f32;
    for _ in 0..iters {
        let t0 = Instant::now();
        let x = Tensor::from_slice(std::hint::black_box(obs), (1, obs.len()), &dev).tensor()?;
        let a = net
            .forward_detached(&x)?
            .out
            .flatten_all()
            .tensor()?
            .to_vec1::<f32>()
            .tensor()?;
        ns.push(t0.elapsed().as_nanos() as f64);
        sink += a[0];
    }
    std::hint::black_box(sink);
    Ok(latency(ns))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prints the shared learner's update time with and without neighbour actions at the
    /// training recipe's sizes (4 hunters, obs 36, 3 neighbours, batch 1024, 64-64 both);
    /// run with `cargo test --release -p hfc-bench --lib learner -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn print_neighbour_critic_update() {
        let tuned = hfc_learn::tune_allocator_for_training();
        for nbr in [false, true] {
            let cfg = MaddpgConfig {
                shared: true,
                critic_neighbour_actions: nbr,
                ..MaddpgConfig::default()
            };
            let t = bench_update_neighbours(&cfg, 4, 36, 3, 3, 30).unwrap();
            println!(
                "shared update 4 agents obs 36 batch 1024 (4096 rows) actor 64-64 critic 64-64 critic_neighbour_actions {nbr} (malloc tuned: {tuned}): median {:.2} ms min {:.2} max {:.2}; thread CPU median {:.2} ms",
                t.median_ms, t.min_ms, t.max_ms, t.median_thread_cpu_ms
            );
        }
    }

    /// Prints update and inference timings; run with
    /// `RAYON_NUM_THREADS=1 cargo test --release -p hfc-bench --lib learner -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn print_benchmarks() {
        let tuned = std::env::var_os("MADDPG_BENCH_NO_MALLOC_TUNE").is_none()
            && hfc_learn::tune_allocator_for_training();
        let mut cfg = MaddpgConfig {
            critic_hidden: vec![128, 128],
            ..MaddpgConfig::default()
        };
        for mb in [hfc_learn::Minibatch::PerAgent, hfc_learn::Minibatch::Shared] {
            cfg.minibatch = mb;
            let t = bench_update(&cfg, 4, 24, 3, 15).unwrap();
            println!(
                "update 4 agents obs 24 batch 1024 actor 64-64 critic 128-128 {mb:?} (malloc tuned: {tuned}): median {:.2} ms min {:.2} max {:.2}; thread CPU median {:.2} ms",
                t.median_ms, t.min_ms, t.max_ms, t.median_thread_cpu_ms
            );
        }
        let mut learner = Maddpg::new(cfg, AgentLayout::uniform(4, 24).unwrap(), 3).unwrap();
        let mut replay = ReplayBuffer::random(learner.layout(), 2048, 4).unwrap();
        learner.update(&mut replay).unwrap();
        let actor = learner.actor(0).unwrap();
        let obs: Vec<f32> = (0..24).map(|k| (k as f32 * 0.7).sin()).collect();
        let ours = bench_act(&actor, &obs, 200_000).unwrap();
        let theirs = bench_act_candle(learner.actor_net(0).unwrap(), &obs, 20_000).unwrap();
        // Stacking the 4 critics: one batched product [4, B, 128]·[4, 128, 128] against four
        // separate [B, 128]·[128, 128] products (the hidden layer, the bulk of critic work).
        let dev = Device::Cpu;
        let hs = Tensor::ones((4, 1024, 128), candle_core::DType::F32, &dev).unwrap();
        let ws = Tensor::ones((4, 128, 128), candle_core::DType::F32, &dev).unwrap();
        let (h1, w1) = (hs.get(0).unwrap(), ws.get(0).unwrap());
        let time = |f: &dyn Fn()| {
            let mut v: Vec<f64> = (0..30)
                .map(|_| {
                    let t0 = Instant::now();
                    f();
                    t0.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            v.sort_by(f64::total_cmp);
            median(&v)
        };
        let stacked = time(&|| drop(hs.matmul(&ws).unwrap()));
        let separate = time(&|| (0..4).for_each(|_| drop(h1.matmul(&w1).unwrap())));
        println!(
            "critic hidden layer x4: stacked batched matmul {stacked:.3} ms, 4 separate {separate:.3} ms"
        );
        println!(
            "act batch-1 obs 24 64-64: hand-written p50 {:.0} ns p99 {:.0} ns; candle p50 {:.0} ns p99 {:.0} ns",
            ours.p50_ns, ours.p99_ns, theirs.p50_ns, theirs.p99_ns
        );
    }
}
