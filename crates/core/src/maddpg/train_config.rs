//! The `[train]` table of the configuration: how `swarm train` trains the planner (plain
//! data and its validation; the training itself is `train`). Part of `Config`, so it is
//! stored with every checkpoint and recording.

use serde::{Deserialize, Serialize};

use super::config::MaddpgConfig;
use super::error::MaddpgError;
use super::task::{ObservationSpec, RewardConfig};
use crate::config::ConfigError;

/// The `[train]` table: how `swarm train` trains the planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Environments played at once, one episode each per round. Range 1..=4096. Default 32.
    pub envs: usize,
    /// Hunts whose iteration starts make the scenario pool. Range 1..=100000. Default 200.
    pub hunts: usize,
    /// Probability that a robot's Dp is replaced by a random accessible point within one
    /// iteration's reach. Range [0, 1]. Default 0.3.
    pub random_dp_fraction: f32,
    /// Standard deviation of the Gaussian exploration noise on each action component at the
    /// start. Range [0, 2]. Default 0.5.
    pub noise_start: f32,
    /// Noise standard deviation after `noise_decay_steps` transitions. Range [0, 2].
    /// Default 0.05.
    pub noise_end: f32,
    /// Transitions over which the noise decays linearly. Range ≥ 1. Default 400000.
    pub noise_decay_steps: u64,
    /// Rounds between checkpoints (one is always written at the end). Range ≥ 1. Default 1000.
    pub checkpoint_every: u64,
    /// Checkpoints kept (older ones are deleted). Range 1..=100. Default 2.
    pub keep_checkpoints: usize,
    /// Episodes each agent's actor plays when the shipped one is picked. Range 1..=100000.
    /// Default 100.
    pub select_episodes: usize,
    /// Seed of the selection episodes: they are the first `select_episodes` episodes of
    /// `swarm eval planner --seed select_seed` (a pool of its own hunts, not the training
    /// pool's), so a selection score can be reproduced from the command line. Range
    /// 0..=999 (the tuning seeds; other seeds are held out). Default 500.
    pub select_seed: u64,
    /// Updates between two scorings of every agent's actor on the selection episodes; each
    /// scored actor is kept as a candidate policy (`OUT/candidates/`). 0: only the final
    /// actors are candidates. Default 0.
    pub select_every: u64,
    /// The selection rule's success margin: among the candidates whose success is at least
    /// the best candidate's minus this margin — and, when the best reaches it, at least
    /// `straight`'s on the same episodes — the one with the fewest contacts is shipped (ties:
    /// higher success, then the earlier candidate). 0: highest success, then fewest contacts.
    /// Range [0, 1]. Default 0.
    pub select_margin: f32,
    /// Whole hunts each candidate also plays as the planner of all robots (seeds
    /// `select_seed..select_seed + select_hunts`, those of `swarm eval --seed select_seed
    /// --planner maddpg`); its collisions per hunt then count in the selection rule. 0: none.
    /// Range 0..=500, and `select_seed + select_hunts` ≤ 1000 (tuning seeds only).
    /// Default 0.
    pub select_hunts: usize,
    /// Candidates whose path ratio on the selection episodes exceeds this are not shipped
    /// while any candidate within it passes the success floor. 0: no limit. Range
    /// 0 or [1, 10]. Default 0.
    pub select_max_path_ratio: f32,
    /// The lateral bound (metres, `ObservationSpec::lateral_radius`) written into the shipped
    /// policy's spec after the selection: the actor is trained and its candidates scored
    /// without it, and the policy file acts with it wherever it is used. 0: the shipped spec
    /// is the training spec. Range [0, 100]; must be 0 when `observation.lateral_radius` is
    /// set (the bound is then in the loop already). Default 0 (left out of the serialized
    /// config when 0, so the digests of configs from before this key stay the same).
    #[serde(skip_serializing_if = "is_zero")]
    pub ship_lateral_radius: f32,
    /// The observation (stored with the policy).
    pub observation: ObservationSpec,
    /// The reward.
    pub reward: RewardConfig,
    /// MADDPG hyperparameters (defaults: the reference implementation's).
    pub learner: MaddpgConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            envs: 32,
            hunts: 200,
            random_dp_fraction: 0.3,
            noise_start: 0.5,
            noise_end: 0.05,
            noise_decay_steps: 400_000,
            checkpoint_every: 1000,
            keep_checkpoints: 2,
            select_episodes: 100,
            select_seed: 500,
            select_every: 0,
            select_margin: 0.0,
            select_hunts: 0,
            select_max_path_ratio: 0.0,
            ship_lateral_radius: 0.0,
            observation: ObservationSpec::default(),
            reward: RewardConfig::default(),
            learner: MaddpgConfig::default(),
        }
    }
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

fn invalid(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        rule: rule.into(),
    }
}

fn count(key: &str, v: u64, lo: u64, hi: u64) -> Result<(), ConfigError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(key, v, format!("allowed range is {lo}..={hi}")))
    }
}

fn unit(key: &str, v: f32, hi: f32) -> Result<(), ConfigError> {
    if v.is_finite() && (0.0..=hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(key, v, format!("allowed range is [0, {hi}]")))
    }
}

/// A `MaddpgError::InvalidConfig` of a nested table as a config error under `prefix`.
fn nested(prefix: &str, e: MaddpgError) -> ConfigError {
    match e {
        MaddpgError::InvalidConfig { key, reason } => ConfigError::Invalid {
            key: format!("{prefix}.{key}"),
            value: String::new(),
            rule: reason,
        },
        other => invalid(prefix, "", other.to_string()),
    }
}

impl TrainConfig {
    /// Checks every value; the error names the key (`train.…`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        count("train.envs", self.envs as u64, 1, 4096)?;
        count("train.hunts", self.hunts as u64, 1, 100_000)?;
        unit("train.random_dp_fraction", self.random_dp_fraction, 1.0)?;
        unit("train.noise_start", self.noise_start, 2.0)?;
        unit("train.noise_end", self.noise_end, 2.0)?;
        count(
            "train.noise_decay_steps",
            self.noise_decay_steps,
            1,
            u64::MAX,
        )?;
        count("train.checkpoint_every", self.checkpoint_every, 1, u64::MAX)?;
        count(
            "train.keep_checkpoints",
            self.keep_checkpoints as u64,
            1,
            100,
        )?;
        count(
            "train.select_episodes",
            self.select_episodes as u64,
            1,
            100_000,
        )?;
        count("train.select_seed", self.select_seed, 0, 999)?;
        unit("train.select_margin", self.select_margin, 1.0)?;
        count("train.select_hunts", self.select_hunts as u64, 0, 500)?;
        if self.select_seed + self.select_hunts as u64 > 1000 {
            return Err(invalid(
                "train.select_hunts",
                self.select_hunts,
                format!(
                    "select_seed + select_hunts must stay within the tuning seeds (≤ 1000), \
                     select_seed is {}",
                    self.select_seed
                ),
            ));
        }
        let cap = self.select_max_path_ratio;
        if !(cap == 0.0 || (cap.is_finite() && (1.0..=10.0).contains(&cap))) {
            return Err(invalid(
                "train.select_max_path_ratio",
                cap,
                "allowed: 0 (no limit) or [1, 10]",
            ));
        }
        unit("train.ship_lateral_radius", self.ship_lateral_radius, 100.0)?;
        if self.ship_lateral_radius > 0.0 && self.observation.lateral_radius > 0.0 {
            return Err(invalid(
                "train.ship_lateral_radius",
                self.ship_lateral_radius,
                format!(
                    "train.observation.lateral_radius is {} already (the bound is in the \
                     training loop); set one of the two",
                    self.observation.lateral_radius
                ),
            ));
        }
        self.observation
            .validate()
            .map_err(|e| nested("train.observation", e))?;
        self.reward
            .validate()
            .map_err(|e| nested("train.reward", e))?;
        self.learner
            .validate()
            .map_err(|e| nested("train.learner", e))
    }

    /// The observation spec the shipped policy is saved with: `observation`, with
    /// `ship_lateral_radius` as its lateral bound when that is set.
    pub fn shipped_observation(&self) -> ObservationSpec {
        let mut spec = self.observation.clone();
        if self.ship_lateral_radius > 0.0 {
            spec.lateral_radius = self.ship_lateral_radius;
        }
        spec
    }

    /// Exploration noise after `env_steps` transitions.
    pub fn noise(&self, env_steps: u64) -> f32 {
        let frac = (env_steps as f64 / self.noise_decay_steps as f64).min(1.0) as f32;
        self.noise_start + (self.noise_end - self.noise_start) * frac
    }
}
