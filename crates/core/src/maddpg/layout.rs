//! The agent layout: how many agents, each one's observation size, and where each agent's
//! slice sits in the joint vectors.
//!
//! Invariants: at least one agent; every observation size ≥ 1; every action has
//! [`ACTION_DIM`] components. The joint observation x is the agents' observations
//! concatenated in agent order; the joint action is the agents' actions concatenated the same
//! way; the centralized critic's input is `[x, a]` (paper §3.2, Q_i(x, a_1..a_N)).

use serde::{Deserialize, Serialize};

use super::error::{MaddpgError, Result};

/// Components of one agent's action (a 2-D velocity or displacement, tanh-bounded to [−1, 1]).
pub const ACTION_DIM: usize = 2;

/// Number of agents and each agent's observation size.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<usize>", into = "Vec<usize>")]
pub struct AgentLayout {
    obs_dims: Vec<usize>,
    obs_offsets: Vec<usize>,
}

impl AgentLayout {
    /// A layout from each agent's observation size, in agent order.
    pub fn new(obs_dims: Vec<usize>) -> Result<Self> {
        if obs_dims.is_empty() {
            return Err(MaddpgError::InvalidLayout("no agents".into()));
        }
        if let Some(i) = obs_dims.iter().position(|&d| d == 0) {
            return Err(MaddpgError::InvalidLayout(format!(
                "agent {i} has an empty observation"
            )));
        }
        let mut obs_offsets = Vec::with_capacity(obs_dims.len());
        let mut off = 0;
        for &d in &obs_dims {
            obs_offsets.push(off);
            off += d;
        }
        Ok(Self {
            obs_dims,
            obs_offsets,
        })
    }

    /// `n` agents that all observe `obs_dim` values.
    pub fn uniform(n: usize, obs_dim: usize) -> Result<Self> {
        Self::new(vec![obs_dim; n])
    }

    /// Number of agents N.
    pub fn n_agents(&self) -> usize {
        self.obs_dims.len()
    }

    /// Observation sizes, in agent order.
    pub fn obs_dims(&self) -> &[usize] {
        &self.obs_dims
    }

    /// Observation size of agent `i` (panics if `i` is out of range; callers check first).
    pub fn obs_dim(&self, i: usize) -> usize {
        self.obs_dims[i]
    }

    /// Offset of agent `i`'s observation in the joint observation.
    pub fn obs_offset(&self, i: usize) -> usize {
        self.obs_offsets[i]
    }

    /// Length of the joint observation x.
    pub fn joint_obs_dim(&self) -> usize {
        self.obs_dims.iter().sum()
    }

    /// Length of the joint action.
    pub fn joint_act_dim(&self) -> usize {
        ACTION_DIM * self.n_agents()
    }

    /// Input width of every centralized critic: joint observation plus joint action.
    pub fn critic_input_dim(&self) -> usize {
        self.joint_obs_dim() + self.joint_act_dim()
    }

    /// Errors unless `i` names an agent.
    pub fn check_agent(&self, i: usize) -> Result<()> {
        if i < self.n_agents() {
            Ok(())
        } else {
            Err(MaddpgError::NoSuchAgent {
                index: i,
                n_agents: self.n_agents(),
            })
        }
    }
}

impl TryFrom<Vec<usize>> for AgentLayout {
    type Error = MaddpgError;
    fn try_from(obs_dims: Vec<usize>) -> Result<Self> {
        Self::new(obs_dims)
    }
}

impl From<AgentLayout> for Vec<usize> {
    fn from(l: AgentLayout) -> Self {
        l.obs_dims
    }
}

/// Errors unless `values` has `expected` entries, all finite.
pub fn check_input(what: impl Fn() -> String, values: &[f32], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(MaddpgError::InputLength {
            what: what(),
            expected,
            got: values.len(),
        });
    }
    if let Some(index) = values.iter().position(|v| !v.is_finite()) {
        return Err(MaddpgError::NonFinite {
            what: what(),
            index,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_and_widths() {
        let l = AgentLayout::new(vec![3, 5, 2]).unwrap();
        assert_eq!(l.obs_offset(2), 8);
        assert_eq!(l.joint_obs_dim(), 10);
        assert_eq!(l.critic_input_dim(), 16);
        assert!(AgentLayout::new(vec![]).is_err());
        assert!(AgentLayout::new(vec![3, 0]).is_err());
        assert!(l.check_agent(3).is_err());
    }
}
