//! Sensing: the world turns a robot's position and the target's into the fitness φ(R, T),
//! larger when closer. This value, never the target's position, is what robots receive.

use crate::config::{FitnessKind, SensingConfig};
use crate::seeding::{SimRng, standard_normal};
use glam::Vec2;

/// φ for a (possibly noisy) sensed distance `d`.
pub fn fitness_of_distance(kind: FitnessKind, d: f32) -> f32 {
    match kind {
        FitnessKind::NegativeDistance => -d,
        FitnessKind::Inverse => 1.0 / (1.0 + d),
    }
}

/// The distance a fitness value stands for, where the fitness is a distance.
pub fn distance_of_fitness(kind: FitnessKind, phi: f32) -> Option<f32> {
    match kind {
        FitnessKind::NegativeDistance => Some(-phi),
        FitnessKind::Inverse => None,
    }
}

/// The sensed fitness of a robot at `r` for the target at `t`; noise (if configured) is drawn
/// from the world's sensing stream.
pub fn sense(cfg: &SensingConfig, r: Vec2, t: Vec2, rng: &mut SimRng) -> f32 {
    let mut d = (r - t).length();
    if cfg.noise_std > 0.0 {
        d = (d + cfg.noise_std * standard_normal(rng)).max(0.0);
    }
    fitness_of_distance(cfg.fitness, d)
}
