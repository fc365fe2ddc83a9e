//! The planning task of `swarm train` as an environment: one HFC iteration of every robot
//! driving to its own desired position Dp, exactly as `hfc_learn::train` plays it.
//!
//! Start situations come from hfc-core's `ScenarioPool` (iteration starts of real hunts with
//! the configured strategy, `train.hunts` of them, Dps mixed with random reachable points by
//! `train.random_dp_fraction`); episode k of a pool seeded by `pool_seed` draws with
//! `ScenarioPool::episode_rng(pool_seed, k)`, so `reset(seed=k)` is the k-th draw of the
//! trainer's stream. Observation: layout v1 of `hfc_core::maddpg::task` (`train.observation`);
//! action: the actor's output in [−1, 1]², turned into a velocity by
//! `task::command_velocity_filtered` under `train.observation` as `swarm train` does (its
//! action mode and turn limit; bounded, no overshoot, contact-free slide; with
//! `safety_filter` also clear of the other robots one tick ahead at their observed
//! velocities); reward: the task's
//! (`train.reward`); the episode is truncated after `world.ticks_per_iteration` ticks, never
//! terminated (the task has no terminal state).
//!
//! Invariants: a pool is built once per (config digest, pool seed) in a process and shared,
//! read-only, by every environment that asks for it (pools are never freed: there is one per
//! distinct setting, and an episode borrows its map for as long as it runs).

use crate::error::{EnvError, Result};
use glam::Vec2;
use hfc_core::config::Config;
use hfc_core::maddpg::env::{Episode, ScenarioPool};
use hfc_core::maddpg::task::{FilterScratch, ObservationSpec, command_velocity_filtered};
use hfc_core::planner::maddpg::{Policy, shared_policy};
use std::sync::{Arc, Mutex};

type PoolKey = (u64, u64);
static POOLS: Mutex<Vec<(PoolKey, &'static ScenarioPool)>> = Mutex::new(Vec::new());

/// The scenario pool of `cfg` and `seed`, built on first use (on every core) and kept.
fn pool(cfg: &Config, seed: u64) -> Result<&'static ScenarioPool> {
    let key = (cfg.digest(), seed);
    let mut pools = POOLS
        .lock()
        .map_err(|_| EnvError::Internal("the scenario pool cache is poisoned".into()))?;
    if let Some((_, p)) = pools.iter().find(|(k, _)| *k == key) {
        return Ok(p);
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let built = ScenarioPool::from_hunts(cfg, seed, cfg.train.hunts, threads)?;
    let leaked: &'static ScenarioPool = Box::leak(Box::new(built));
    pools.push((key, leaked));
    Ok(leaked)
}

/// One planning episode at a time (see the module doc).
pub struct PlanEnv {
    cfg: Config,
    pool_seed: u64,
    pool: &'static ScenarioPool,
    episode: Episode<'static>,
    velocities: Vec<Vec2>,
    one: Vec<f32>,
    filter: FilterScratch,
    policy: Option<Arc<Policy>>,
}

impl PlanEnv {
    /// The task of `cfg` (already validated) on the pool of `pool_seed`, at draw `seed`.
    pub fn new(cfg: Config, pool_seed: u64, seed: u64) -> Result<PlanEnv> {
        let pool = pool(&cfg, pool_seed)?;
        let episode = draw(&cfg, pool, pool_seed, seed);
        let n = episode.robots();
        Ok(PlanEnv {
            cfg,
            pool_seed,
            pool,
            episode,
            velocities: vec![Vec2::ZERO; n],
            one: Vec::new(),
            filter: FilterScratch::default(),
            policy: None,
        })
    }

    /// Start draw `seed` of the pool.
    pub fn reset(&mut self, seed: u64) {
        self.episode = draw(&self.cfg, self.pool, self.pool_seed, seed);
        self.velocities = vec![Vec2::ZERO; self.episode.robots()];
    }

    /// Robots (agents) of the current episode (the config's hunters).
    pub fn n_agents(&self) -> usize {
        self.episode.robots()
    }

    /// Length of one observation (layout v1).
    pub fn obs_dim(&self) -> usize {
        self.cfg.train.observation.obs_dim()
    }

    /// Situations in the pool.
    pub fn pool_size(&self) -> usize {
        self.pool.scenarios().len()
    }

    /// The episode (poses, Dps, arrivals, contacts, returns).
    pub fn episode(&self) -> &Episode<'static> {
        &self.episode
    }

    /// Ticks per episode.
    pub fn ticks(&self) -> u32 {
        self.cfg.world.ticks_per_iteration
    }

    /// Writes every robot's observation into `out` (`n_agents × obs_dim`).
    pub fn observe_into(&mut self, out: &mut [f32]) {
        let d = self.obs_dim();
        for i in 0..self.n_agents() {
            self.episode
                .observe(&self.cfg.train.observation, i, &mut self.one);
            out[i * d..(i + 1) * d].copy_from_slice(&self.one);
        }
    }

    /// Applies one tick of actor outputs (`n_agents × 2`, clipped to [−1, 1]); returns each
    /// robot's reward and whether the episode's time is up.
    pub fn step(&mut self, actions: &[f32]) -> Result<(Vec<f32>, bool)> {
        let n = self.n_agents();
        if actions.len() != 2 * n {
            return Err(EnvError::Argument(format!(
                "expected {} action values ({n} robots × 2), got {}",
                2 * n,
                actions.len()
            )));
        }
        if self.episode.is_over() {
            return Ok((vec![0.0; n], true));
        }
        for i in 0..n {
            let a = [
                actions[2 * i].clamp(-1.0, 1.0),
                actions[2 * i + 1].clamp(-1.0, 1.0),
            ];
            self.velocities[i] = command_velocity_filtered(
                a,
                &self.episode.planner_input(i),
                &self.cfg.train.observation,
                self.episode.body_velocities(),
                &mut self.filter,
            );
        }
        let out = self.episode.step(&self.velocities, &self.cfg.train.reward);
        Ok((out.rewards, self.episode.is_over()))
    }

    /// The configured policy's actions (`maddpg.policy`, default the shipped one) for the
    /// observations in `obs` (`n_agents × obs_dim`), written to `out` (`n_agents × 2`). The
    /// policy must have been trained on this env's observation and action mode
    /// (`train.observation`, the safety filter and the command bounds `max_turn`,
    /// `turn_back`, `lateral_radius` aside: they are how the env moves robots,
    /// [`PlanEnv::step`]); with the policy's own values of those as well, the env moves the
    /// robots as the policy's planner does in `swarm eval planner` and in a hunt.
    pub fn policy_actions(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        if self.policy.is_none() {
            let p = shared_policy(&self.cfg).map_err(|e| EnvError::Internal(e.to_string()))?;
            // The safety filter and the bounds on a command (turn limit, lateral bound) are
            // part of how the env moves robots, not of what they observe or what an action
            // means: a policy runs on any env whose observation and action mode it was
            // trained on.
            let env_spec = ObservationSpec {
                safety_filter: p.spec.safety_filter,
                max_turn: p.spec.max_turn,
                turn_back: p.spec.turn_back,
                lateral_radius: p.spec.lateral_radius,
                ..self.cfg.train.observation.clone()
            };
            if p.spec != env_spec {
                return Err(EnvError::Config(format!(
                    "the policy {} was trained on observation {:?}, this env observes {:?} \
                     (train.observation)",
                    p.path.display(),
                    p.spec,
                    self.cfg.train.observation
                )));
            }
            self.policy = Some(p);
        }
        let (Some(policy), d) = (&self.policy, self.obs_dim()) else {
            return Err(EnvError::Internal("no policy".into()));
        };
        for (o, a) in obs.chunks_exact(d).zip(out.chunks_exact_mut(2)) {
            let act = policy
                .actor
                .act(o)
                .map_err(|e| EnvError::Internal(e.to_string()))?;
            a.copy_from_slice(&act);
        }
        Ok(())
    }
}

fn draw(cfg: &Config, pool: &'static ScenarioPool, pool_seed: u64, k: u64) -> Episode<'static> {
    let w = &cfg.world;
    let reach = w.max_speed * w.tick_dt * w.ticks_per_iteration as f32;
    let mut rng = ScenarioPool::episode_rng(pool_seed, k);
    let sc = pool.draw(
        &mut rng,
        cfg.train.random_dp_fraction,
        reach,
        cfg.hfc.clearance,
    );
    Episode::new(&pool.maps()[sc.map], &sc, w)
}
