//! The hunt as a multi-agent environment: one [`HuntEnv`] is one `swarm sim` hunt in which
//! the hunters' velocities come from outside instead of from their HFC brains.
//!
//! **Observation** of hunter i (float32, [`HuntEnv::obs_dim`] = 6 + 5·(N−1) + rays values,
//! physical units, what a robot process receives from the world tick and its own sensor):
//! `[x, y, vx, vy, φ, clock]` — its accepted pose (m), its own velocity command of the last
//! tick (m/s), its sensed fitness φ (−distance to the target plus sensor noise by default) and
//! `tick_in_iteration / ticks_per_iteration` ∈ [0, 1); then for every other hunter in slot
//! order `[x, y, vx, vy, φ]` (its published state: pose, last velocity, fitness); then `rays`
//! range readings (the MADDPG planner's ring: ray k at angle 2πk/rays from +x, the free
//! distance in metres from the body's surface to the nearest wall, obstacle or robot, clipped
//! to `[0, ray_range]`; `train.observation.rays` / `.ray_range` of the config).
//!
//! **Action** of hunter i: a velocity (m/s) per component in [−max_speed, max_speed]; the
//! world clamps its length to `max_speed` and moves the disc until contact, exactly as in
//! `swarm sim` (`World::step`, slot order). A non-finite action is no command (it stays).
//!
//! **Team reward** (the same for every hunter, per tick): `reward_progress` × the decrease of
//! the hunters' mean distance to the target over the tick (measured against the target where
//! it stood during the tick, so the target's own move is not scored), + `reward_capture` on
//! the tick of capture, − `reward_contact` × the moves of the tick that stopped at a contact.
//! Defaults 1, 10, 0.05. **Termination** on capture (the rule of `swarm sim`: ≥
//! `capture.min_hunters` within `capture.radius`, target in their hull); **truncation** when
//! `world.max_iterations` iterations are over without one.
//!
//! Invariants: the world is hfc-core's `World` and nothing else moves a robot, so driving every
//! hunter with [`HuntEnv::hfc_commands`] reproduces `swarm sim`'s `trajectory_hash` for the
//! same seed and config; a reset with a seed rebuilds everything from that seed alone, so the
//! same seed and actions give the same episode bit for bit.

use crate::error::{EnvError, Result};
use glam::Vec2;
use hfc_core::config::Config;
use hfc_core::hfc::Role;
use hfc_core::robot::{Robot, RobotCommand};
use hfc_core::world::map::Surroundings;
use hfc_core::world::{HuntSummary, World};

/// Values of the own entry: x, y, vx, vy, φ, clock.
pub const OWN_WIDTH: usize = 6;
/// Values per other hunter: x, y, vx, vy, φ.
pub const PEER_WIDTH: usize = 5;

/// The weights of the team reward (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    pub progress: f32,
    pub capture: f32,
    pub contact: f32,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            progress: 1.0,
            capture: 10.0,
            contact: 0.05,
        }
    }
}

impl RewardWeights {
    /// Each weight must be finite and in [0, 1000]; the error names the keyword.
    pub fn validate(&self) -> Result<()> {
        for (key, v) in [
            ("reward_progress", self.progress),
            ("reward_capture", self.capture),
            ("reward_contact", self.contact),
        ] {
            if !(v.is_finite() && (0.0..=1000.0).contains(&v)) {
                return Err(EnvError::Config(format!(
                    "invalid `{key}` = {v}: allowed range is [0, 1000]"
                )));
            }
        }
        Ok(())
    }
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The team reward of the tick.
    pub reward: f32,
    /// The hunt ended in capture at this tick.
    pub terminated: bool,
    /// The iteration limit ended the hunt at this tick.
    pub truncated: bool,
}

/// One hunt, its hunters driven from outside (see the module doc).
pub struct HuntEnv {
    cfg: Config,
    weights: RewardWeights,
    world: World,
    brains: Vec<Robot>,
    /// Each hunter's published velocity: its last command, length-clamped to max_speed.
    velocity: Vec<Vec2>,
    ray_dirs: Vec<Vec2>,
    ray_range: f32,
    contacts: u64,
    commands: Vec<Option<Vec2>>,
}

impl HuntEnv {
    /// The hunt of `cfg` (already validated) for `seed`.
    pub fn new(cfg: Config, weights: RewardWeights, seed: u64) -> Result<HuntEnv> {
        weights.validate()?;
        let spec = &cfg.train.observation;
        let ray_dirs = (0..spec.rays).map(|k| spec.ray_direction(k)).collect();
        let ray_range = spec.ray_range;
        let world = World::new(&cfg, seed)?;
        let n = cfg.hunters;
        Ok(HuntEnv {
            brains: (0..n).map(|i| Robot::new(&cfg, seed, i, 0)).collect(),
            cfg,
            weights,
            world,
            velocity: vec![Vec2::ZERO; n],
            ray_dirs,
            ray_range,
            contacts: 0,
            commands: vec![None; n],
        })
    }

    /// Start the hunt of `seed` again from nothing (world, brains, velocities).
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        self.world = World::new(&self.cfg, seed)?;
        self.brains = (0..self.cfg.hunters)
            .map(|i| Robot::new(&self.cfg, seed, i, 0))
            .collect();
        self.velocity.iter_mut().for_each(|v| *v = Vec2::ZERO);
        self.contacts = 0;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The world (read-only).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Number of hunters (agents).
    pub fn n_agents(&self) -> usize {
        self.cfg.hunters
    }

    /// Length of one hunter's observation.
    pub fn obs_dim(&self) -> usize {
        OWN_WIDTH + PEER_WIDTH * (self.n_agents() - 1) + self.ray_dirs.len()
    }

    /// Range readings per observation.
    pub fn rays(&self) -> usize {
        self.ray_dirs.len()
    }

    /// Largest range reading, metres.
    pub fn ray_range(&self) -> f32 {
        self.ray_range
    }

    /// Whether the hunt is over.
    pub fn is_done(&self) -> bool {
        self.world.is_done()
    }

    /// Writes every hunter's observation into `out` (`n_agents × obs_dim`, agent-major).
    pub fn observe_into(&self, out: &mut [f32]) {
        let d = self.obs_dim();
        let poses = self.world.poses();
        let tick = self.world.observe();
        let clock = tick.tick_in_iteration as f32 / self.cfg.world.ticks_per_iteration as f32;
        let r = self.cfg.world.robot_radius;
        let map = self.world.map();
        let mut near = Surroundings::default();
        for (i, row) in out.chunks_exact_mut(d).enumerate().take(poses.len()) {
            let p = poses[i];
            let v = self.velocity[i];
            row[..OWN_WIDTH].copy_from_slice(&[p.x, p.y, v.x, v.y, tick.slots[i].fitness, clock]);
            let mut k = OWN_WIDTH;
            for (j, slot) in tick.slots.iter().enumerate() {
                if j == i {
                    continue;
                }
                let vj = self.velocity[j];
                row[k..k + PEER_WIDTH].copy_from_slice(&[
                    slot.pose.x,
                    slot.pose.y,
                    vj.x,
                    vj.y,
                    slot.fitness,
                ]);
                k += PEER_WIDTH;
            }
            // What the rays can reach, gathered once for the robot's whole ring.
            let reach = self.ray_range + r;
            map.surroundings(p, reach, poses, r, &mut near);
            for (dir, cell) in self.ray_dirs.iter().zip(&mut row[k..]) {
                let free = map.ray_distance_in(&near, p, *dir, reach, r);
                *cell = (free - r).clamp(0.0, self.ray_range);
            }
        }
    }

    /// Applies one tick of `actions` (`n_agents × 2` velocities, m/s) and scores it. Once the
    /// hunt is over this changes nothing and scores zero.
    pub fn step(&mut self, actions: &[f32]) -> Result<StepOutcome> {
        let n = self.n_agents();
        if actions.len() != 2 * n {
            return Err(EnvError::Argument(format!(
                "expected {} action values ({n} hunters × 2), got {}",
                2 * n,
                actions.len()
            )));
        }
        if self.world.is_done() {
            return Ok(StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: false,
            });
        }
        let max_speed = self.cfg.world.max_speed;
        let dt = self.cfg.world.tick_dt;
        for i in 0..n {
            let v = Vec2::new(actions[2 * i], actions[2 * i + 1]);
            if v.is_finite() && (v * dt).is_finite() {
                // The world clamps the move itself; passing the command as given keeps its
                // bits equal to what a brain sends in `swarm sim` (a command a rounding
                // error above max_speed would otherwise be scaled twice).
                self.commands[i] = Some(v);
                self.velocity[i] = v.clamp_length_max(max_speed);
            } else {
                self.commands[i] = None;
                self.velocity[i] = Vec2::ZERO;
            }
        }
        let target = self.world.target_position();
        let before = mean_distance(self.world.poses(), target);
        self.world.step(&self.commands);
        let after = mean_distance(self.world.poses(), target);
        let summary = self.world.summary();
        let contacts = summary.collisions.obstacle + summary.collisions.robot;
        let new_contacts = contacts - self.contacts;
        self.contacts = contacts;
        let terminated = summary.captured;
        let truncated = self.world.is_done() && !terminated;
        let w = &self.weights;
        let mut reward = w.progress * (before - after) - w.contact * new_contacts as f32;
        if terminated {
            reward += w.capture;
        }
        Ok(StepOutcome {
            reward,
            terminated,
            truncated,
        })
    }

    /// What each hunter's HFC brain (the configured strategy and planner, as in `swarm sim`)
    /// commands at the current tick. Each call advances the brains' memory by one tick, as a
    /// robot process's `act` does; call it once per tick and step with its velocities to
    /// replay `swarm sim` exactly.
    pub fn hfc_commands(&mut self) -> Vec<RobotCommand> {
        let tick = self.world.observe();
        let oracle = self.world.oracle_target();
        let map = self.world.map();
        self.brains
            .iter_mut()
            .map(|b| {
                let o = b.wants_oracle().then_some(oracle);
                b.act(&tick, map, o)
            })
            .collect()
    }

    /// The hunt's result so far (the keys of `swarm sim --json`).
    pub fn summary(&self) -> HuntSummary {
        self.world.summary()
    }
}

/// The role's code for Python: 0 leader, 1 follower, 2 antagonist, 3 none.
pub fn role_code(role: Role) -> u8 {
    match role {
        Role::Leader => 0,
        Role::Follower => 1,
        Role::Antagonist => 2,
        Role::None => 3,
    }
}

fn mean_distance(poses: &[Vec2], target: Vec2) -> f32 {
    if poses.is_empty() {
        return 0.0;
    }
    poses.iter().map(|p| (*p - target).length()).sum::<f32>() / poses.len() as f32
}
