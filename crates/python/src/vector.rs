//! Many hunts stepped together: [`VecHunt`] holds `n_envs` [`HuntEnv`]s and steps them all in
//! one call over flat buffers (the numpy arrays of the Python side), optionally on several
//! threads.
//!
//! Seeds: episode e (from 0) of env i runs the hunt of seed `s_i + e·n_envs`, where `s_i` is
//! `base + i` after a reset with one seed (so env i's first episode is the single env reset
//! with `base + i`, and no two episodes of one VecHunt share a seed) or the i-th of the seeds
//! given to [`VecHunt::reset_each`]. An env whose hunt ends in a step is reset at once (auto-reset): that step
//! returns the reward and flags of the finished episode and the first observation of the next.
//!
//! Threads: with `threads > 1` a VecHunt owns a [`pool::StepPool`] of `threads − 1` threads,
//! started once in [`VecHunt::new`] and reused by every step (spawning them on every step cost
//! a fixed amount per step). A step cuts the envs into [`CHUNKS_PER_THREAD`] contiguous chunks
//! per thread; the calling thread and the pool's threads claim chunks from one counter, and the
//! caller waits only for chunks another thread has started, so a pool thread slow to wake costs
//! the step nothing (a rayon scope, used before, waited for every chunk handed to it, which lost
//! to one thread at small env counts: BENCHMARKS.md "VecHunt's threads at 16 envs",
//! `crates/python/tests/vec_threads.rs`).
//!
//! Invariants: every env is stepped by exactly one thread with its own state only, so the
//! results do not depend on the thread count or on which thread claimed which chunk (each env's
//! floats are those of a single env); errors are reported in chunk order.

pub mod pool;

use crate::error::{EnvError, Result};
use crate::hunt::{HuntEnv, RewardWeights};
use hfc_core::config::Config;
use std::sync::{Mutex, PoisonError};

/// Chunks per thread in a step: more than one, so that a thread that starts late or runs slow
/// leaves its share to the others in small pieces, and few enough that claiming stays a small
/// part of a chunk (one atomic add per chunk; chunks are at least one env).
pub const CHUNKS_PER_THREAD: usize = 8;

/// The outputs of the last reset or step, flat (env-major, then agent).
#[derive(Debug, Clone, Default)]
pub struct Buffers {
    /// `n_envs × n_agents × obs_dim`.
    pub obs: Vec<f32>,
    /// `n_envs` team rewards.
    pub rewards: Vec<f32>,
    /// `n_envs`: the episode ended in capture.
    pub terminated: Vec<bool>,
    /// `n_envs`: the episode hit the iteration limit.
    pub truncated: Vec<bool>,
}

/// `n_envs` hunts of one config (see the module doc).
pub struct VecHunt {
    envs: Vec<HuntEnv>,
    episodes: Vec<u64>,
    seeds: Vec<u64>,
    threads: usize,
    /// The step threads besides the caller's (`None` for one thread: the caller steps every
    /// env).
    pool: Option<pool::StepPool>,
    /// The last outputs.
    pub out: Buffers,
}

impl VecHunt {
    /// `n_envs` (1..=65536) hunts of `cfg` (validated), seeds from `seed`, stepped on
    /// `threads` threads (1..=256).
    pub fn new(
        cfg: &Config,
        weights: RewardWeights,
        n_envs: usize,
        seed: u64,
        threads: usize,
    ) -> Result<VecHunt> {
        if !(1..=65536).contains(&n_envs) {
            return Err(EnvError::Argument(format!(
                "n_envs = {n_envs}: allowed range is 1..=65536"
            )));
        }
        if !(1..=256).contains(&threads) {
            return Err(EnvError::Argument(format!(
                "threads = {threads}: allowed range is 1..=256"
            )));
        }
        let pool = if threads > 1 {
            let pool = pool::StepPool::new(threads - 1)
                .map_err(|e| EnvError::Internal(format!("cannot start {threads} threads: {e}")))?;
            Some(pool)
        } else {
            None
        };
        let envs = (0..n_envs)
            .map(|i| HuntEnv::new(cfg.clone(), weights, seed.wrapping_add(i as u64)))
            .collect::<Result<Vec<_>>>()?;
        let mut v = VecHunt {
            envs,
            episodes: vec![0; n_envs],
            seeds: (0..n_envs as u64).map(|i| seed.wrapping_add(i)).collect(),
            threads,
            pool,
            out: Buffers::default(),
        };
        let (n, d) = (v.n_agents(), v.obs_dim());
        v.out = Buffers {
            obs: vec![0.0; n_envs * n * d],
            rewards: vec![0.0; n_envs],
            terminated: vec![false; n_envs],
            truncated: vec![false; n_envs],
        };
        v.observe_all();
        Ok(v)
    }

    /// Number of environments.
    pub fn n_envs(&self) -> usize {
        self.envs.len()
    }

    /// Hunters per environment.
    pub fn n_agents(&self) -> usize {
        self.envs[0].n_agents()
    }

    /// Length of one hunter's observation.
    pub fn obs_dim(&self) -> usize {
        self.envs[0].obs_dim()
    }

    /// The environments (read-only).
    pub fn envs(&self) -> &[HuntEnv] {
        &self.envs
    }

    /// The environments, to ask their HFC brains.
    pub fn envs_mut(&mut self) -> &mut [HuntEnv] {
        &mut self.envs
    }

    /// Restart every env: env i from seed `seed + i` (episode counters back to 0).
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        let seeds: Vec<u64> = (0..self.n_envs() as u64)
            .map(|i| seed.wrapping_add(i))
            .collect();
        self.reset_each(&seeds)
    }

    /// Restart every env: env i from `seeds[i]` (one seed per env; repeats allowed).
    pub fn reset_each(&mut self, seeds: &[u64]) -> Result<()> {
        if seeds.len() != self.n_envs() {
            return Err(EnvError::Argument(format!(
                "expected {} seeds (one per env), got {}",
                self.n_envs(),
                seeds.len()
            )));
        }
        self.seeds.copy_from_slice(seeds);
        for (env, seed) in self.envs.iter_mut().zip(seeds) {
            env.reset(*seed)?;
        }
        self.episodes.iter_mut().for_each(|e| *e = 0);
        self.out.rewards.iter_mut().for_each(|r| *r = 0.0);
        self.out.terminated.iter_mut().for_each(|t| *t = false);
        self.out.truncated.iter_mut().for_each(|t| *t = false);
        self.observe_all();
        Ok(())
    }

    fn observe_all(&mut self) {
        let per = self.n_agents() * self.obs_dim();
        for (env, obs) in self.envs.iter().zip(self.out.obs.chunks_exact_mut(per)) {
            env.observe_into(obs);
        }
    }

    /// Step every env with `actions` (`n_envs × n_agents × 2` velocities), auto-resetting
    /// the ones whose hunt ended; the outputs are in [`VecHunt::out`].
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        let (e, n, d) = (self.n_envs(), self.n_agents(), self.obs_dim());
        if actions.len() != e * n * 2 {
            return Err(EnvError::Argument(format!(
                "expected actions of shape ({e}, {n}, 2), got {} values",
                actions.len()
            )));
        }
        let chunk = if self.pool.is_some() {
            e.div_ceil(self.threads * CHUNKS_PER_THREAD)
        } else {
            e
        };
        let out = &mut self.out;
        let work = self
            .envs
            .chunks_mut(chunk)
            .zip(
                self.episodes
                    .chunks_mut(chunk)
                    .zip(self.seeds.chunks(chunk)),
            )
            .zip(actions.chunks(chunk * n * 2))
            .zip(out.obs.chunks_mut(chunk * n * d))
            .zip(out.rewards.chunks_mut(chunk))
            .zip(out.terminated.chunks_mut(chunk))
            .zip(out.truncated.chunks_mut(chunk))
            .map(
                |((((((envs, (eps, seeds)), act), obs), rew), term), trunc)| Chunk {
                    n_envs: e,
                    seeds,
                    envs,
                    episodes: eps,
                    actions: act,
                    obs,
                    rewards: rew,
                    terminated: term,
                    truncated: trunc,
                },
            );
        let Some(pool) = self.pool.as_mut().filter(|_| chunk < e) else {
            for c in work {
                c.run()?;
            }
            return Ok(());
        };
        // Each chunk with its result; a chunk is taken by the one thread that claimed it.
        let slots: Vec<Mutex<(Option<Chunk>, Result<()>)>> =
            work.map(|c| Mutex::new((Some(c), Ok(())))).collect();
        let all_ran = pool.run(slots.len(), &|i| {
            let mut slot = slots[i].lock().unwrap_or_else(PoisonError::into_inner);
            if let Some(c) = slot.0.take() {
                slot.1 = c.run();
            }
        });
        if !all_ran {
            return Err(EnvError::Internal("a step thread panicked".into()));
        }
        slots
            .into_iter()
            .try_for_each(|s| s.into_inner().unwrap_or_else(PoisonError::into_inner).1)
    }
}

/// A piece of a step: contiguous envs and their slices of every buffer.
struct Chunk<'a> {
    n_envs: usize,
    seeds: &'a [u64],
    envs: &'a mut [HuntEnv],
    episodes: &'a mut [u64],
    actions: &'a [f32],
    obs: &'a mut [f32],
    rewards: &'a mut [f32],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
}

impl Chunk<'_> {
    fn run(self) -> Result<()> {
        let Some(env0) = self.envs.first() else {
            return Ok(());
        };
        let (n, d) = (env0.n_agents(), env0.obs_dim());
        for (k, env) in self.envs.iter_mut().enumerate() {
            let o = env.step(&self.actions[k * n * 2..(k + 1) * n * 2])?;
            self.rewards[k] = o.reward;
            self.terminated[k] = o.terminated;
            self.truncated[k] = o.truncated;
            if env.is_done() {
                self.episodes[k] += 1;
                let seed =
                    self.seeds[k].wrapping_add(self.episodes[k].wrapping_mul(self.n_envs as u64));
                env.reset(seed)?;
            }
            env.observe_into(&mut self.obs[k * n * d..(k + 1) * n * d]);
        }
        Ok(())
    }
}
