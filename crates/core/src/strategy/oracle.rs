//! `greedy-oracle`, a reference: knows where the target is (the only strategy allowed to,
//! through [`crate::world::OracleTarget`]) and takes a slot on a ring around it. It measures
//! how fast a hunt can be when search costs nothing. Against a target that moves every tick
//! (`target.behaviour = "evade"`) it re-rings every tick.

use super::{Decision, Strategy, SwarmView, ring_slots};
use crate::config::{Config, TargetBehaviour};
use crate::hfc::{assign_roles, correct_desired_position};
use crate::seeding::SimRng;

/// The all-knowing reference hunter.
#[derive(Debug, Clone)]
pub struct GreedyOracle {
    radius: f32,
    clearance: f32,
    tracks: bool,
}

impl GreedyOracle {
    /// A fresh oracle brain for one robot.
    pub fn new(cfg: &Config) -> GreedyOracle {
        GreedyOracle {
            radius: cfg.trilaterate.radius,
            clearance: cfg.hfc.clearance,
            tracks: cfg.target.behaviour == TargetBehaviour::Evade,
        }
    }
}

impl Strategy for GreedyOracle {
    fn decide(&mut self, view: &SwarmView<'_>, _rng: &mut SimRng) -> Decision {
        let me = view.own();
        let fitness: Vec<f32> = view.peers.iter().map(|s| s.fitness).collect();
        let alive: Vec<bool> = view.peers.iter().map(|s| s.alive).collect();
        let role = assign_roles(&fitness, &alive, 0)[view.me];
        let Some(target) = view.oracle.map(|o| o.reveal()) else {
            // Run without the oracle's path: stand still rather than guess.
            return Decision { role, dp: me.pose };
        };
        let members: Vec<usize> = (0..view.peers.len()).filter(|&i| alive[i]).collect();
        let dp = ring_slots(target, self.radius, &members, view.peers)
            .into_iter()
            .find(|(m, _)| *m == view.me)
            .map(|(_, p)| p)
            .unwrap_or(target);
        Decision {
            role,
            dp: correct_desired_position(view.map, dp, self.clearance),
        }
    }

    fn track(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Option<Decision> {
        self.tracks.then(|| self.decide(view, rng))
    }

    fn wants_oracle(&self) -> bool {
        true
    }
}
