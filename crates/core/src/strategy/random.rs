//! `random`, a reference: each iteration every robot steps β in a random direction (random
//! search). It measures what the pack's cooperation adds.

use super::{Decision, Strategy, SwarmView};
use crate::config::Config;
use crate::hfc::follower::step_vectors;
use crate::hfc::{Role, correct_desired_position};
use crate::seeding::SimRng;
use glam::Vec2;
use rand::Rng;

/// The random-search reference.
#[derive(Debug, Clone)]
pub struct RandomSearch {
    beta: Vec2,
    clearance: f32,
}

impl RandomSearch {
    /// A fresh random-search brain for one robot.
    pub fn new(cfg: &Config) -> RandomSearch {
        RandomSearch {
            beta: step_vectors(cfg.world.width, cfg.world.height, cfg.hfc.step_factor).beta,
            clearance: cfg.hfc.clearance,
        }
    }
}

impl Strategy for RandomSearch {
    fn decide(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Decision {
        let a = rng.random_range(0.0..std::f32::consts::TAU);
        let dp = view.own().pose + self.beta * Vec2::new(a.cos(), a.sin());
        Decision {
            role: Role::None,
            dp: correct_desired_position(view.map, dp, self.clearance),
        }
    }
}
