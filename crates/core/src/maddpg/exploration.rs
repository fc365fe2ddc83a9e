//! Seeded exploration noise on the actions of robots that train online
//! (`swarm-launch --train`).
//!
//! A deterministic policy shows its critic one action per state; to learn which actions are
//! better the critic needs others. So while a robot trains, its actor's action gets Gaussian
//! noise, as in `swarm train`: N(0, σ²) on each action component, the sum clamped to
//! [−1, 1], σ = [`TrainConfig::noise`](super::TrainConfig::noise) of the world tick — the
//! same linear decay from `noise_start` to `noise_end` over `noise_decay_steps` as
//! `swarm train`'s, with one joint transition per world tick in place of its transition
//! count.
//!
//! Invariants: the noise of robot slot `id` at tick `t` is a function of `(seed, id, t, σ)`
//! only (its own stream, [`Owner::Exploration`]), so it does not depend on the process, the
//! order robots act in, or a restart; σ = 0 gives no noise at all (the action is the actor's,
//! bit for bit); a robot without a trainer never draws any.

use crate::seeding::{Owner, owner_rng, standard_normal};

/// The noise robot slot `id` adds to its action at world tick `tick`, with standard deviation
/// `sigma` per component; `None` when `sigma` is 0.
pub fn exploration_noise(seed: u64, id: u32, tick: u64, sigma: f32) -> Option<[f32; 2]> {
    if sigma <= 0.0 {
        return None;
    }
    let mut rng = owner_rng(seed, Owner::Exploration { id, tick });
    Some([
        sigma * standard_normal(&mut rng),
        sigma * standard_normal(&mut rng),
    ])
}

/// `action` with `noise` added, each component clamped to the action range [−1, 1].
pub fn perturb(action: [f32; 2], noise: [f32; 2]) -> [f32; 2] {
    [
        (action[0] + noise[0]).clamp(-1.0, 1.0),
        (action[1] + noise[1]).clamp(-1.0, 1.0),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maddpg::TrainConfig;

    #[test]
    fn noise_is_a_function_of_seed_slot_and_tick() {
        let n = exploration_noise(1, 2, 1000, 0.3).unwrap();
        assert_eq!(
            exploration_noise(1, 2, 1000, 0.3),
            Some(n),
            "same draw again"
        );
        for other in [
            exploration_noise(2, 2, 1000, 0.3),
            exploration_noise(1, 3, 1000, 0.3),
            exploration_noise(1, 2, 1001, 0.3),
        ] {
            assert_ne!(other, Some(n));
        }
        assert_eq!(exploration_noise(1, 2, 1000, 0.0), None, "σ = 0: none");
    }

    #[test]
    fn noise_has_the_schedules_spread() {
        let t = TrainConfig::default();
        let sigma = t.noise(0);
        let draws: Vec<f32> = (0..4000)
            .flat_map(|tick| exploration_noise(7, 0, tick, sigma).unwrap())
            .collect();
        let mean = draws.iter().sum::<f32>() / draws.len() as f32;
        let sd =
            (draws.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / draws.len() as f32).sqrt();
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!(
            (sd - sigma).abs() < 0.03 * sigma.max(0.1),
            "sd {sd}, σ {sigma}"
        );
        assert_eq!(perturb([0.5, -0.25], [0.75, 0.125]), [1.0, -0.125]);
    }
}
