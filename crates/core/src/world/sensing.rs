//! Sensing: the world turns a robot's position and the target's into the fitness φ(R, T),
//! larger when closer. This value, never the target's position, is what robots receive.
//!
//! Sensors may lie or fail: Gaussian noise on the distance (`sensing.noise_std`), a missing
//! reading with probability `sensing.dropout` per robot and tick, and `sensing.failures`
//! robots whose sensor fails for good at an iteration drawn from the seed
//! ([`FailureSchedule`]). A missing reading is published as [`NO_READING`], a finite value
//! no real reading can take (the wire formats and the lock-step admission need finite
//! numbers), and strategies test it with [`is_reading`].

use crate::config::{FitnessKind, SensingConfig};
use crate::seeding::{SimRng, standard_normal};
use glam::Vec2;
use rand::Rng;
use rand::seq::index::sample;

/// The fitness slot of a robot that has no reading this tick.
pub const NO_READING: f32 = f32::MIN;

/// Whether a published fitness is a reading (not [`NO_READING`]).
pub fn is_reading(phi: f32) -> bool {
    phi != NO_READING && !phi.is_nan()
}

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
/// from the world's sensing stream, then (if configured) whether the reading drops out.
pub fn sense(cfg: &SensingConfig, r: Vec2, t: Vec2, rng: &mut SimRng) -> f32 {
    let mut d = (r - t).length();
    if cfg.noise_std > 0.0 {
        d = (d + cfg.noise_std * standard_normal(rng)).max(0.0);
    }
    if cfg.dropout > 0.0 && rng.random::<f32>() < cfg.dropout {
        return NO_READING;
    }
    fitness_of_distance(cfg.fitness, d)
}

/// When each robot's sensor fails for good (None: never), drawn once per hunt from the
/// world's fault stream: `failures` distinct robots, each at an iteration uniform in
/// 1..=`failure_iteration`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FailureSchedule {
    fails_at: Vec<Option<u32>>,
}

impl FailureSchedule {
    /// The schedule of `hunters` robots under `cfg`, from the fault stream `rng`. Draws
    /// nothing when no sensor fails.
    pub fn draw(cfg: &SensingConfig, hunters: usize, rng: &mut SimRng) -> FailureSchedule {
        let mut fails_at = vec![None; hunters];
        let k = cfg.failures.min(hunters);
        if k > 0 {
            for i in sample(rng, hunters, k).into_vec() {
                fails_at[i] = Some(rng.random_range(1..=cfg.failure_iteration.max(1)));
            }
        }
        FailureSchedule { fails_at }
    }

    /// Whether robot `id`'s sensor has failed by `iteration`.
    pub fn has_failed(&self, id: usize, iteration: u32) -> bool {
        self.fails_at
            .get(id)
            .copied()
            .flatten()
            .is_some_and(|at| iteration >= at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeding::{Owner, owner_rng};

    #[test]
    fn dropout_makes_about_that_share_of_readings_missing() {
        let cfg = SensingConfig {
            dropout: 0.3,
            ..SensingConfig::default()
        };
        let mut rng = owner_rng(1, Owner::Sensing);
        let missing = (0..10_000)
            .filter(|_| !is_reading(sense(&cfg, Vec2::ZERO, Vec2::ONE, &mut rng)))
            .count();
        assert!((2700..3300).contains(&missing), "{missing}");
        let plain = SensingConfig::default();
        assert!(is_reading(sense(&plain, Vec2::ZERO, Vec2::ONE, &mut rng)));
    }

    #[test]
    fn failed_sensors_stay_failed_and_come_from_the_seed() {
        let cfg = SensingConfig {
            failures: 2,
            failure_iteration: 5,
            ..SensingConfig::default()
        };
        let a = FailureSchedule::draw(&cfg, 4, &mut owner_rng(3, Owner::Faults));
        let b = FailureSchedule::draw(&cfg, 4, &mut owner_rng(3, Owner::Faults));
        assert_eq!(a, b);
        assert_eq!((0..4).filter(|&i| a.has_failed(i, 5)).count(), 2);
        for i in 0..4 {
            assert!(!a.has_failed(i, 0));
            if a.has_failed(i, 3) {
                assert!(a.has_failed(i, 200), "a failed sensor never recovers");
            }
        }
        let none = FailureSchedule::draw(
            &SensingConfig::default(),
            4,
            &mut owner_rng(3, Owner::Faults),
        );
        assert!((0..4).all(|i| !none.has_failed(i, 200)));
    }
}
