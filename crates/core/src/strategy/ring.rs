//! `hfc-ring`: HFC's leader and antagonists, but followers take evenly spaced slots on a ring
//! of `ring.radius` around the leader instead of eq (7) — encirclement by construction rather
//! than by random overshoot.

use super::hfc::{AntagonistRule, Hfc};
use super::{Decision, Strategy, SwarmView, ring_slots};
use crate::config::Config;
use crate::hfc::{Role, correct_desired_position};
use crate::seeding::SimRng;

/// HFC with a ring formation of the followers.
#[derive(Debug, Clone)]
pub struct HfcRing {
    inner: Hfc,
    radius: f32,
    clearance: f32,
}

impl HfcRing {
    /// A fresh `hfc-ring` brain for one robot.
    pub fn new(cfg: &Config) -> HfcRing {
        HfcRing {
            inner: Hfc::new(cfg, AntagonistRule::Fixed(cfg.ring.antagonists)),
            radius: cfg.ring.radius,
            clearance: cfg.hfc.clearance,
        }
    }
}

impl Strategy for HfcRing {
    fn decide(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Decision {
        let roles = self.inner.roles(view);
        let role = roles[view.me];
        let leader_idx = roles.iter().position(|r| *r == Role::Leader);
        let leader = leader_idx
            .map(|i| view.peers[i].pose)
            .unwrap_or(view.own().pose);
        let dp = match role {
            Role::Leader => self.inner.leader_dp(view, rng),
            Role::Antagonist => self.inner.antagonist_dp(view, leader, rng),
            Role::Follower => {
                let followers: Vec<usize> = (0..roles.len())
                    .filter(|&i| roles[i] == Role::Follower)
                    .collect();
                let slot = ring_slots(leader, self.radius, &followers, view.peers)
                    .into_iter()
                    .find(|(m, _)| *m == view.me)
                    .map(|(_, p)| p)
                    .unwrap_or(leader);
                correct_desired_position(view.map, slot, self.clearance)
            }
            Role::None => view.own().pose,
        };
        self.inner.finish(view, role);
        Decision { role, dp }
    }
}
