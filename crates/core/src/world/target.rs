//! The target: T(i+1) = T(i) + ξ, ξ uniform in [−step, step] per axis (the paper's random
//! walk), or an evasive variant. The world is the only owner and writer of the target.
//!
//! Invariant: the target never leaves the world and never enters an obstacle; a step that
//! would is redrawn (at most `max_redraws` times, then the target stays where it is).

use super::map::Map;
use crate::config::{TargetConfig, TargetMode};
use crate::seeding::SimRng;
use glam::Vec2;
use rand::Rng;

/// Move the target once from `t`; returns the new position.
pub fn step_target(
    t: Vec2,
    map: &Map,
    cfg: &TargetConfig,
    hunters: &[Vec2],
    rng: &mut SimRng,
) -> Vec2 {
    let evade = cfg.mode == TargetMode::Evasive && rng.random::<f32>() < cfg.evasive_probability;
    let away = if evade {
        hunters
            .iter()
            .min_by(|a, b| {
                (**a - t)
                    .length_squared()
                    .total_cmp(&(**b - t).length_squared())
            })
            .map(|h| (t - *h).normalize_or_zero())
    } else {
        None
    };
    let body = cfg.radius.max(1e-3);
    for _ in 0..cfg.max_redraws {
        let xi = Vec2::new(
            rng.random_range(-cfg.step..=cfg.step),
            rng.random_range(-cfg.step..=cfg.step),
        );
        if let Some(a) = away
            && a != Vec2::ZERO
            && xi.dot(a) <= 0.0
        {
            continue;
        }
        let next = t + xi;
        if map.is_free(next, body, 0.0) && map.sweep_disc(t, xi, body, &[]).contact.is_none() {
            return next;
        }
    }
    t
}
