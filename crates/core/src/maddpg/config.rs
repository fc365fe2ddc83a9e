//! MADDPG hyperparameters: [`MaddpgConfig`], strict to parse and checked by `validate()`.
//!
//! Defaults are the reference implementation's (Lowe et al. 2017, openai/maddpg): Adam lr 1e-2,
//! γ 0.95, τ 0.01, batch 1024, two 64-unit ReLU layers, gradient-norm clip 0.5, replay 1e6,
//! learning starts after 1024×25 transitions, one update every 100 environment steps.
//! Unknown keys are rejected when parsing; `validate()` rejects values out of range and names
//! the key. A config that passed `validate()` never makes network construction fail.

use serde::{Deserialize, Serialize};

use super::error::{MaddpgError, Result};

/// Widest hidden layer the batch-1 actor forward supports (its scratch lives on the stack).
pub const MAX_ACTOR_WIDTH: usize = 256;

/// How the minibatches of one update are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Minibatch {
    /// Each agent draws its own minibatch, as in Lowe et al. 2017, Algorithm 1.
    #[default]
    PerAgent,
    /// One minibatch is shared by all agents: the target actions are computed once, which
    /// saves N(N−1) target-actor passes per update.
    Shared,
}

/// Hyperparameters of MADDPG training. Every field has a default (see its doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaddpgConfig {
    /// Adam learning rate of every actor. Range (0, 1]. Default 1e-2.
    pub actor_lr: f64,
    /// Adam learning rate of every critic. Range (0, 1]. Default 1e-2.
    pub critic_lr: f64,
    /// Adam first-moment decay β₁. Range [0, 1). Default 0.9.
    pub adam_beta1: f64,
    /// Adam second-moment decay β₂. Range [0, 1). Default 0.999.
    pub adam_beta2: f64,
    /// Adam denominator epsilon. Range (0, 1). Default 1e-8.
    pub adam_eps: f64,
    /// Discount factor γ of the TD target (paper eq. 12). Range [0, 1]. Default 0.95.
    pub gamma: f64,
    /// Soft-update rate τ of the target networks, θ' ← τθ + (1−τ)θ'. Range (0, 1]. Default 0.01.
    pub tau: f64,
    /// Transitions per minibatch. Range ≥ 1. Default 1024.
    pub batch_size: usize,
    /// Hidden layer widths of every actor (ReLU). Each in 1..=256. Default [64, 64].
    pub actor_hidden: Vec<usize>,
    /// Hidden layer widths of every critic (ReLU). Each ≥ 1. Default [64, 64].
    pub critic_hidden: Vec<usize>,
    /// Largest global L2 norm of one network's gradient; larger gradients are scaled down to
    /// it before the Adam step. Range > 0 (may be +inf to disable). Default 0.5.
    pub grad_clip: f64,
    /// Weight of the actor regulariser mean(pre-tanh action²) that the reference adds to the
    /// actor loss to keep actions out of tanh saturation. Range ≥ 0. Default 1e-3.
    pub actor_reg: f64,
    /// Replay buffer capacity in transitions (ring, oldest overwritten). Range ≥ batch_size.
    /// Default 1_000_000.
    pub buffer_capacity: usize,
    /// Transitions collected before the first update. Range batch_size..=buffer_capacity.
    /// Default 25_600 (1024 × 25).
    pub learning_starts: usize,
    /// Environment steps between updates. Range ≥ 1. Default 100.
    pub update_every: usize,
    /// How minibatches are drawn: "per_agent" (paper) or "shared". Default "per_agent".
    pub minibatch: Minibatch,
    /// One actor μ(o) and one critic Q(o_i, a_i) shared by all agents (identical robots),
    /// trained on every agent's rows of each sampled joint transition: a minibatch of
    /// `batch_size` joint transitions gives `batch_size × N` rows. Neither network's input
    /// depends on N, so the learner (and its policy) fits any team size. `minibatch` is
    /// ignored. Default false (MADDPG: one actor and one centralized critic per agent).
    pub shared: bool,
    /// Updates at the start of training that step the critics only: the actors (and their
    /// targets) stay as they are until `updates() >= critic_warmup`. An actor step follows
    /// its critic's gradient, so an actor that starts trained beside a critic that starts
    /// from the seed is steered by noise until the critic has fitted the task; `swarm train`
    /// starts both from the seed and needs none. Unset: 0 here ([`Self::warmup`]); the
    /// online trainer sets its own default when it starts its actors from a policy. Range
    /// ≥ 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub critic_warmup: Option<u64>,
    /// With `shared`: the critic also sees the actions of the robot's observed neighbours,
    /// Q(o_i, a_i, a_j1..a_jk) — the k nearest robots of its observation, in the order they
    /// appear there, zeros for an absent one (its "present" flag in o_i is 0). The TD target
    /// takes the target actor's actions of the neighbours observed at the next tick; the
    /// actor's gradient flows through its own action only. k is the observation's
    /// neighbour count, given to the learner by its owner. Default false (the critic sees
    /// o_i and a_i only); when false it is not written, so existing configs and checkpoints
    /// read and write unchanged.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub critic_neighbour_actions: bool,
}

impl Default for MaddpgConfig {
    fn default() -> Self {
        Self {
            actor_lr: 1e-2,
            critic_lr: 1e-2,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            gamma: 0.95,
            tau: 0.01,
            batch_size: 1024,
            actor_hidden: vec![64, 64],
            critic_hidden: vec![64, 64],
            grad_clip: 0.5,
            actor_reg: 1e-3,
            buffer_capacity: 1_000_000,
            learning_starts: 1024 * 25,
            update_every: 100,
            minibatch: Minibatch::PerAgent,
            shared: false,
            critic_warmup: None,
            critic_neighbour_actions: false,
        }
    }
}

fn bad(key: &'static str, reason: impl Into<String>) -> MaddpgError {
    MaddpgError::InvalidConfig {
        key,
        reason: reason.into(),
    }
}

fn check_range(
    key: &'static str,
    v: f64,
    lo: f64,
    lo_incl: bool,
    hi: f64,
    hi_incl: bool,
) -> Result<()> {
    let lo_ok = if lo_incl { v >= lo } else { v > lo };
    let hi_ok = if hi_incl { v <= hi } else { v < hi };
    if v.is_nan() || !lo_ok || !hi_ok {
        let (l, r) = (
            if lo_incl { '[' } else { '(' },
            if hi_incl { ']' } else { ')' },
        );
        return Err(bad(key, format!("{v} is outside {l}{lo}, {hi}{r}")));
    }
    Ok(())
}

impl MaddpgConfig {
    /// Checks every field's range; the error names the first bad key.
    pub fn validate(&self) -> Result<()> {
        check_range("actor_lr", self.actor_lr, 0.0, false, 1.0, true)?;
        check_range("critic_lr", self.critic_lr, 0.0, false, 1.0, true)?;
        check_range("adam_beta1", self.adam_beta1, 0.0, true, 1.0, false)?;
        check_range("adam_beta2", self.adam_beta2, 0.0, true, 1.0, false)?;
        check_range("adam_eps", self.adam_eps, 0.0, false, 1.0, false)?;
        check_range("gamma", self.gamma, 0.0, true, 1.0, true)?;
        check_range("tau", self.tau, 0.0, false, 1.0, true)?;
        check_range("grad_clip", self.grad_clip, 0.0, false, f64::INFINITY, true)?;
        check_range("actor_reg", self.actor_reg, 0.0, true, f64::MAX, true)?;
        if self.batch_size == 0 {
            return Err(bad("batch_size", "must be at least 1"));
        }
        if self.actor_hidden.is_empty() {
            return Err(bad("actor_hidden", "needs at least one hidden layer"));
        }
        if let Some(w) = self
            .actor_hidden
            .iter()
            .find(|&&w| w == 0 || w > MAX_ACTOR_WIDTH)
        {
            return Err(bad(
                "actor_hidden",
                format!("width {w} is outside 1..={MAX_ACTOR_WIDTH}"),
            ));
        }
        if self.critic_hidden.is_empty() {
            return Err(bad("critic_hidden", "needs at least one hidden layer"));
        }
        if self.critic_hidden.contains(&0) {
            return Err(bad("critic_hidden", "a layer of width 0"));
        }
        if self.buffer_capacity < self.batch_size {
            return Err(bad(
                "buffer_capacity",
                format!(
                    "{} is smaller than batch_size {}",
                    self.buffer_capacity, self.batch_size
                ),
            ));
        }
        if self.learning_starts < self.batch_size || self.learning_starts > self.buffer_capacity {
            return Err(bad(
                "learning_starts",
                format!(
                    "{} is outside batch_size..=buffer_capacity ({}..={})",
                    self.learning_starts, self.batch_size, self.buffer_capacity
                ),
            ));
        }
        if self.update_every == 0 {
            return Err(bad("update_every", "must be at least 1"));
        }
        if self.critic_neighbour_actions && !self.shared {
            return Err(bad(
                "critic_neighbour_actions",
                "needs `shared` (an N-independent critic over agent rows)",
            ));
        }
        Ok(())
    }

    /// Critic-only updates at the start (`critic_warmup`, unset = 0).
    pub fn warmup(&self) -> u64 {
        self.critic_warmup.unwrap_or(0)
    }

    /// Whether a trainer that has taken `env_steps` environment steps and holds
    /// `replay_len` transitions should run an update now (reference schedule).
    pub fn should_update(&self, env_steps: u64, replay_len: usize) -> bool {
        replay_len >= self.learning_starts && env_steps.is_multiple_of(self.update_every as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_reference() {
        let c = MaddpgConfig::default();
        c.validate().unwrap();
        assert_eq!(c.batch_size, 1024);
        assert_eq!(c.learning_starts, 25_600);
        assert_eq!(c.actor_hidden, vec![64, 64]);
    }

    #[test]
    fn unknown_key_rejected_and_missing_keys_default() {
        let err = serde_json::from_str::<MaddpgConfig>(r#"{"gama": 0.9}"#).unwrap_err();
        assert!(err.to_string().contains("gama"), "{err}");
        let c: MaddpgConfig =
            serde_json::from_str(r#"{"gamma": 0.9, "minibatch": "shared"}"#).unwrap();
        assert_eq!(c.gamma, 0.9);
        assert_eq!(c.minibatch, Minibatch::Shared);
        assert_eq!(c.tau, 0.01);
    }

    #[test]
    fn validate_names_bad_key() {
        let cases: Vec<(&str, MaddpgConfig)> = vec![
            (
                "gamma",
                MaddpgConfig {
                    gamma: f64::NAN,
                    ..Default::default()
                },
            ),
            (
                "tau",
                MaddpgConfig {
                    tau: 0.0,
                    ..Default::default()
                },
            ),
            (
                "actor_lr",
                MaddpgConfig {
                    actor_lr: -1.0,
                    ..Default::default()
                },
            ),
            (
                "batch_size",
                MaddpgConfig {
                    batch_size: 0,
                    ..Default::default()
                },
            ),
            (
                "actor_hidden",
                MaddpgConfig {
                    actor_hidden: vec![64, 5000],
                    ..Default::default()
                },
            ),
            (
                "critic_hidden",
                MaddpgConfig {
                    critic_hidden: vec![],
                    ..Default::default()
                },
            ),
            (
                "learning_starts",
                MaddpgConfig {
                    learning_starts: 10,
                    ..Default::default()
                },
            ),
            (
                "grad_clip",
                MaddpgConfig {
                    grad_clip: 0.0,
                    ..Default::default()
                },
            ),
            (
                "update_every",
                MaddpgConfig {
                    update_every: 0,
                    ..Default::default()
                },
            ),
        ];
        for (key, c) in cases {
            match c.validate() {
                Err(MaddpgError::InvalidConfig { key: k, .. }) => assert_eq!(k, key),
                other => panic!("{key}: expected InvalidConfig, got {other:?}"),
            }
        }
    }
}
