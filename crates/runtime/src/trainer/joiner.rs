//! Joining per-robot transitions into joint transitions: a pure state machine, no I/O.
//!
//! A robot publishes one [`Part`] per tick it acted on (its observation, action, reward and
//! next observation). MADDPG's centralized critic needs every agent's part of the same tick,
//! so [`Joiner`] collects parts by tick and emits a [`JointTransition`] once it holds a part of
//! that tick from **every** robot `0..n`, each from the robot's current generation.
//!
//! Rules (and the invariants they give):
//! - **Never padded.** A joint is emitted only when all `n` parts are there; a missing robot
//!   (dead, lost, restarting, or a message lost to a full buffer) makes the tick incomplete,
//!   and an incomplete tick is dropped and counted ([`JoinStats::dropped_incomplete`]).
//! - **One generation per robot.** A part from a generation older than the newest seen for
//!   that robot is stale and ignored ([`JoinStats::stale`]); a part of a newer generation
//!   removes the robot's pending parts of older generations (their ticks can then only be
//!   dropped). So a joint never mixes two incarnations of one robot.
//! - **In-order delivery decides completeness.** A robot's parts arrive in tick order, so once
//!   tick t is complete no pending tick < t can ever complete: those are dropped at once. At
//!   most `window` ticks are pending; the oldest beyond that are dropped.
//! - **Shape and finiteness are checked at the door.** A part with a robot id ≥ n, the wrong
//!   observation length or a non-finite value is rejected ([`JoinStats::rejected`]) and never
//!   reaches the replay buffer.
//! - A second part of the same robot for the same tick (a restarted world replays ticks)
//!   replaces the first ([`JoinStats::replaced`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One robot's transition of one tick, as the trainer received it.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// The robot's slot.
    pub robot: usize,
    /// The robot process's generation.
    pub generation: u32,
    /// World tick of `obs`.
    pub tick: u64,
    /// Observation before the action.
    pub obs: Vec<f32>,
    /// The action taken.
    pub action: [f32; 2],
    /// Reward for it.
    pub reward: f32,
    /// Observation after it.
    pub next_obs: Vec<f32>,
    /// Terminal flag.
    pub done: bool,
    /// Weights version the robot acted with.
    pub policy_version: u32,
    /// The robot's sequence number of this transition.
    pub sequence: u64,
}

/// Every robot's part of one tick, in robot order.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTransition {
    /// The tick.
    pub tick: u64,
    /// Joint observation (robot 0's first).
    pub obs: Vec<f32>,
    /// Joint action.
    pub actions: Vec<f32>,
    /// Per robot reward.
    pub rewards: Vec<f32>,
    /// Joint next observation.
    pub next_obs: Vec<f32>,
    /// Per robot terminal flag.
    pub done: Vec<bool>,
}

/// What the joiner did so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinStats {
    /// Parts accepted into a pending tick.
    pub parts: u64,
    /// Joint transitions emitted.
    pub joints: u64,
    /// Ticks dropped because some robot's part never came.
    pub dropped_incomplete: u64,
    /// Parts from an older generation than the robot's newest.
    pub stale: u64,
    /// Parts refused: robot id out of range, wrong length, non-finite value.
    pub rejected: u64,
    /// Parts that replaced an earlier part of the same robot and tick.
    pub replaced: u64,
}

/// Collects parts and emits complete joint transitions (see the module doc).
#[derive(Debug, Clone)]
pub struct Joiner {
    n: usize,
    obs_dim: usize,
    window: usize,
    generation: Vec<Option<u32>>,
    pending: BTreeMap<u64, Vec<Option<Part>>>,
    stats: JoinStats,
    /// Weights version in each robot's latest accepted part.
    versions: Vec<u32>,
}

impl Joiner {
    /// A joiner for `n` robots with observations of `obs_dim` values, holding at most `window`
    /// (≥ 1) pending ticks.
    pub fn new(n: usize, obs_dim: usize, window: usize) -> Self {
        Self {
            n,
            obs_dim,
            window: window.max(1),
            generation: vec![None; n],
            pending: BTreeMap::new(),
            stats: JoinStats::default(),
            versions: vec![0; n],
        }
    }

    /// The counters.
    pub fn stats(&self) -> JoinStats {
        self.stats
    }

    /// Restores counters (after a resume), so the reported totals continue.
    pub fn set_stats(&mut self, stats: JoinStats) {
        self.stats = stats;
    }

    /// Per robot: the weights version its latest accepted part was acted with.
    pub fn robot_versions(&self) -> &[u32] {
        &self.versions
    }

    /// Per robot: the generation whose parts are accepted (None before its first part).
    pub fn robot_generations(&self) -> &[Option<u32>] {
        &self.generation
    }

    /// Ticks waiting for parts.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    fn valid(&self, p: &Part) -> bool {
        p.robot < self.n
            && p.obs.len() == self.obs_dim
            && p.next_obs.len() == self.obs_dim
            && p.obs
                .iter()
                .chain(&p.next_obs)
                .chain(&p.action)
                .chain(std::iter::once(&p.reward))
                .all(|v| v.is_finite())
    }

    /// Takes one part; returns the joint transition it completed, if any.
    pub fn push(&mut self, part: Part) -> Option<JointTransition> {
        if !self.valid(&part) {
            self.stats.rejected += 1;
            return None;
        }
        let r = part.robot;
        match self.generation[r] {
            Some(g) if part.generation < g => {
                self.stats.stale += 1;
                return None;
            }
            Some(g) if part.generation == g => {}
            _ => {
                // A new incarnation: its predecessor's pending parts can no longer be joined
                // with parts of the same generation.
                self.generation[r] = Some(part.generation);
                for parts in self.pending.values_mut() {
                    if parts[r]
                        .as_ref()
                        .is_some_and(|p| p.generation != part.generation)
                    {
                        parts[r] = None;
                    }
                }
            }
        }
        self.versions[r] = part.policy_version;
        let tick = part.tick;
        let n = self.n;
        let slot = self.pending.entry(tick).or_insert_with(|| vec![None; n]);
        if slot[r].is_some() {
            self.stats.replaced += 1;
        }
        slot[r] = Some(part);
        self.stats.parts += 1;
        let complete = slot.iter().all(Option::is_some);
        let joint = if complete {
            let parts = self.pending.remove(&tick).unwrap_or_default();
            // In-order delivery: no older tick can complete any more.
            let older: Vec<u64> = self.pending.range(..tick).map(|(&t, _)| t).collect();
            for t in older {
                self.pending.remove(&t);
                self.stats.dropped_incomplete += 1;
            }
            self.stats.joints += 1;
            Some(self.join(tick, parts))
        } else {
            None
        };
        while self.pending.len() > self.window {
            self.pending.pop_first();
            self.stats.dropped_incomplete += 1;
        }
        joint
    }

    fn join(&self, tick: u64, parts: Vec<Option<Part>>) -> JointTransition {
        let mut j = JointTransition {
            tick,
            obs: Vec::with_capacity(self.n * self.obs_dim),
            actions: Vec::with_capacity(2 * self.n),
            rewards: Vec::with_capacity(self.n),
            next_obs: Vec::with_capacity(self.n * self.obs_dim),
            done: Vec::with_capacity(self.n),
        };
        for p in parts.into_iter().flatten() {
            j.obs.extend_from_slice(&p.obs);
            j.actions.extend_from_slice(&p.action);
            j.rewards.push(p.reward);
            j.next_obs.extend_from_slice(&p.next_obs);
            j.done.push(p.done);
        }
        j
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(robot: usize, generation: u32, tick: u64) -> Part {
        Part {
            robot,
            generation,
            tick,
            obs: vec![robot as f32, tick as f32],
            action: [0.1 * robot as f32, -0.1],
            reward: robot as f32,
            next_obs: vec![robot as f32, tick as f32 + 1.0],
            done: false,
            policy_version: 0,
            sequence: tick,
        }
    }

    #[test]
    fn a_tick_joins_when_every_robot_sent_its_part_in_robot_order() {
        let mut j = Joiner::new(3, 2, 8);
        assert!(j.push(part(2, 0, 5)).is_none());
        assert!(j.push(part(0, 0, 5)).is_none());
        let joint = j.push(part(1, 0, 5)).expect("complete");
        assert_eq!(joint.tick, 5);
        assert_eq!(joint.obs, vec![0.0, 5.0, 1.0, 5.0, 2.0, 5.0]);
        assert_eq!(joint.rewards, vec![0.0, 1.0, 2.0]);
        assert_eq!(joint.actions.len(), 6);
        assert_eq!(j.stats().joints, 1);
        assert_eq!(j.pending(), 0);
    }

    #[test]
    fn a_missing_robot_drops_the_tick_and_never_pads_it() {
        let mut j = Joiner::new(2, 2, 8);
        // Robot 1's part of tick 1 is lost; tick 2 completes, so tick 1 can never.
        assert!(j.push(part(0, 0, 1)).is_none());
        assert!(j.push(part(0, 0, 2)).is_none());
        assert!(j.push(part(1, 0, 2)).is_some());
        let s = j.stats();
        assert_eq!((s.joints, s.dropped_incomplete), (1, 1));
        assert_eq!(j.pending(), 0);
    }

    #[test]
    fn a_dead_robot_makes_every_tick_incomplete_within_the_window() {
        let mut j = Joiner::new(2, 2, 4);
        for t in 0..10 {
            assert!(
                j.push(part(0, 0, t)).is_none(),
                "never joined without robot 1"
            );
        }
        assert_eq!(j.pending(), 4);
        assert_eq!(j.stats().dropped_incomplete, 6);
        assert_eq!(j.stats().joints, 0);
    }

    #[test]
    fn parts_of_an_older_generation_are_stale_and_a_restart_clears_the_old_ones() {
        let mut j = Joiner::new(2, 2, 8);
        assert!(j.push(part(1, 0, 7)).is_none());
        // Robot 1 restarted: generation 1 replaces its pending generation-0 part of tick 7.
        assert!(j.push(part(1, 1, 8)).is_none());
        assert!(
            j.push(part(0, 0, 7)).is_none(),
            "robot 1's gen-0 part was removed"
        );
        assert!(j.push(part(1, 0, 9)).is_none());
        assert_eq!(j.stats().stale, 1);
        let joint = j.push(part(0, 0, 8)).expect("tick 8 from gen 1");
        assert_eq!(joint.tick, 8);
        assert_eq!(j.stats().dropped_incomplete, 1, "tick 7 dropped");
    }

    #[test]
    fn bad_parts_are_rejected_before_they_can_reach_the_buffer() {
        let mut j = Joiner::new(2, 2, 8);
        let mut nan = part(0, 0, 1);
        nan.reward = f32::NAN;
        let mut short = part(1, 0, 1);
        short.obs.pop();
        for p in [nan, short, part(2, 0, 1)] {
            assert!(j.push(p).is_none());
        }
        assert_eq!(j.stats().rejected, 3);
        assert_eq!(j.pending(), 0);
    }

    #[test]
    fn a_replayed_tick_replaces_the_part_and_versions_are_tracked() {
        let mut j = Joiner::new(2, 2, 8);
        let mut p = part(0, 0, 3);
        p.policy_version = 4;
        j.push(part(0, 0, 3));
        j.push(p);
        assert_eq!(j.stats().replaced, 1);
        assert!(j.push(part(1, 0, 3)).is_some());
        assert_eq!(j.robot_versions(), &[4, 0]);
        assert_eq!(j.robot_generations(), &[Some(0), Some(0)]);
    }
}
