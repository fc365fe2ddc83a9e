//! `hfc-encircle`: this project's strategy for a target as fast as its pursuers.
//!
//! Against an equal-speed evader, chasing does not close the distance; what captures is a
//! ring that leaves no escape direction (with four or more pursuers evenly spaced at radius
//! ρ, every gap point on the ring is nearer to a pursuer than to the target). So every tick:
//! 1. *Estimate* the target by trilateration from the robots that have a reading
//!    ([`estimate_target`]) and track its velocity from successive estimates (smoothed);
//!    without an estimate, extrapolate a recent track, else fall back to `hfc` (at an
//!    iteration's start) or hold the Dp.
//! 2. *Aim* at the target's position a short lead ahead of its estimated velocity.
//! 3. *Spread*: the alive robots take evenly spaced bearings around the aim point, in the
//!    circular order of their own bearings, the ring turned to the rotation that moves them
//!    least ([`spread_bearings`]), so paths do not cross and no one runs around the target.
//! 4. *Close*: the ring's radius ρ follows the formation — wide while the robots are still far
//!    from their bearings (so they arrive spread rather than pushing the target ahead of
//!    them), shrinking to `trilaterate.radius` as the angular gaps close ([`ring_radius`]).
//!
//! Against an evader (`target.behaviour = "evade"`) it decides every tick; against the walk,
//! which moves once per iteration, it decides once per iteration and aims at the estimate
//! itself (no lead: the walk has no velocity, and per-tick re-estimates would only add the
//! sensor noise to the Dp). It reads nothing but the peers' poses and fitness, like every
//! non-reference strategy. Its constants were tuned on seeds 0–299 only.

use super::hfc::{AntagonistRule, Hfc};
use super::trilaterate::estimate_target;
use super::{Decision, Strategy, SwarmView};
use crate::config::{Config, FitnessKind, TargetBehaviour};
use crate::hfc::{Role, assign_roles, correct_desired_position};
use crate::seeding::SimRng;
use glam::Vec2;
use std::f32::consts::TAU;

/// Ticks a track is extrapolated without a fresh estimate before it is dropped.
const TRACK_TICKS: u64 = 10;
/// β of the tracking filter: the share of a new estimate's residual (against the predicted
/// position) taken into the velocity; the position is the new estimate itself (α = 1: an
/// evader turns within a tick, a lagging position costs more than a noisy one).
const VELOCITY_GAIN: f32 = 0.5;
/// How much an open formation widens the ring: metres of radius per radian of a robot's
/// angular error times its distance to the centre.
const WIDENING: f32 = 0.1;
/// The widest ring, as a multiple of `trilaterate.radius`.
const WIDEST: f32 = 4.0;
/// How far ahead of the target the ring is centred, seconds.
const LEAD_S: f32 = 0.3;

/// The estimated target: where, how fast, and at which tick.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    tick: u64,
    position: Vec2,
    velocity: Vec2,
}

/// The encircling strategy, with one robot's memory (the track, the `hfc` fallback).
#[derive(Debug, Clone)]
pub struct HfcEncircle {
    fallback: Hfc,
    fitness: FitnessKind,
    min_conditioning: f32,
    radius: f32,
    clearance: f32,
    max_speed: f32,
    dt: f32,
    tracks: bool,
    track: Option<Track>,
}

impl HfcEncircle {
    /// A fresh `hfc-encircle` brain for one robot.
    pub fn new(cfg: &Config) -> HfcEncircle {
        HfcEncircle {
            fallback: Hfc::new(cfg, AntagonistRule::Configured),
            fitness: cfg.sensing.fitness,
            min_conditioning: cfg.trilaterate.min_conditioning,
            radius: cfg.trilaterate.radius,
            clearance: cfg.hfc.clearance,
            max_speed: cfg.world.max_speed,
            dt: cfg.world.tick_dt,
            tracks: cfg.target.behaviour == TargetBehaviour::Evade,
            track: None,
        }
    }

    /// Step 1: fold this tick's estimate into the track; the target's position and velocity.
    fn update_track(&mut self, view: &SwarmView<'_>) -> Option<Track> {
        let fresh = estimate_target(view.peers, self.fitness, self.min_conditioning);
        let track = match (fresh, self.track) {
            (Some(z), Some(old)) if self.tracks && view.tick > old.tick => {
                let dt = (view.tick - old.tick) as f32 * self.dt;
                let predicted = old.position + old.velocity * dt;
                let residual = z - predicted;
                Track {
                    tick: view.tick,
                    position: z,
                    velocity: (old.velocity + residual * (VELOCITY_GAIN / dt))
                        .clamp_length_max(2.0 * self.max_speed),
                }
            }
            (Some(p), _) => Track {
                tick: view.tick,
                position: p,
                velocity: Vec2::ZERO,
            },
            (None, Some(old)) if view.tick.saturating_sub(old.tick) <= TRACK_TICKS => {
                let dt = view.tick.saturating_sub(old.tick) as f32 * self.dt;
                return Some(Track {
                    tick: view.tick,
                    position: old.position + old.velocity * dt,
                    velocity: old.velocity,
                });
            }
            (None, _) => {
                self.track = None;
                return None;
            }
        };
        self.track = Some(track);
        Some(track)
    }

    /// Steps 2–4: this robot's slot on the closing ring around the tracked target.
    fn encircle(&self, view: &SwarmView<'_>, track: Track) -> Decision {
        let lead = if self.tracks { LEAD_S } else { 0.0 };
        let aim = track.position + track.velocity * lead;
        let members: Vec<usize> = (0..view.peers.len())
            .filter(|&i| view.peers[i].alive)
            .collect();
        let poses: Vec<Vec2> = members.iter().map(|&i| view.peers[i].pose).collect();
        let bearings = spread_bearings(aim, &poses);
        let rho = ring_radius(aim, &poses, &bearings, self.radius);
        let k = members.iter().position(|&i| i == view.me).unwrap_or(0);
        let a = bearings.get(k).copied().unwrap_or(0.0);
        let slot = aim + Vec2::new(a.cos(), a.sin()) * rho;
        let fitness: Vec<f32> = view.peers.iter().map(|s| s.fitness).collect();
        let reading: Vec<bool> = (0..view.peers.len()).map(|i| view.has_reading(i)).collect();
        let role = match assign_roles(&fitness, &reading, 0)[view.me] {
            Role::None if view.own().alive => Role::Follower,
            r => r,
        };
        Decision {
            role,
            dp: correct_desired_position(view.map, slot, self.clearance),
        }
    }
}

/// Evenly spaced bearings around `center` for robots at `poses` (same order): the robots keep
/// the circular order of their own bearings, and the ring is turned by the circular mean of
/// their offsets from the even spacing, the rotation that moves them least.
pub fn spread_bearings(center: Vec2, poses: &[Vec2]) -> Vec<f32> {
    let n = poses.len();
    if n == 0 {
        return Vec::new();
    }
    let own: Vec<f32> = poses
        .iter()
        .map(|p| {
            let d = *p - center;
            d.y.atan2(d.x)
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| own[a].total_cmp(&own[b]).then(a.cmp(&b)));
    let step = TAU / n as f32;
    let offset: Vec2 = order
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let o = own[i] - step * k as f32;
            Vec2::new(o.cos(), o.sin())
        })
        .sum();
    let base = if offset.length_squared() > 1e-12 {
        offset.y.atan2(offset.x)
    } else {
        own[order[0]]
    };
    let mut out = vec![0.0; n];
    for (k, &i) in order.iter().enumerate() {
        out[i] = base + step * k as f32;
    }
    out
}

/// The ring's radius: `r_min` once every robot is near its bearing, wider while the
/// formation is still open, so the robots close in spread out rather than one behind
/// another. Each robot's angular error e_i (radians, from its slot's bearing) allows it a
/// radius of r_min + w · |e_i| · d_i (d_i its distance to the centre, w = `WIDENING`); the
/// ring takes the largest, at most `WIDEST` · r_min.
pub fn ring_radius(center: Vec2, poses: &[Vec2], bearings: &[f32], r_min: f32) -> f32 {
    poses
        .iter()
        .zip(bearings)
        .map(|(p, b)| {
            let d = *p - center;
            let e = (d.y.atan2(d.x) - b + TAU * 1.5).rem_euclid(TAU) - TAU * 0.5;
            r_min + e.abs() * d.length() * WIDENING
        })
        .fold(r_min, f32::max)
        .min(r_min * WIDEST)
}

impl Strategy for HfcEncircle {
    fn decide(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Decision {
        match self.update_track(view) {
            Some(t) => {
                self.fallback.finish(view, Role::None);
                self.encircle(view, t)
            }
            None => self.fallback.decide(view, rng),
        }
    }

    fn track(&mut self, view: &SwarmView<'_>, _rng: &mut SimRng) -> Option<Decision> {
        if !self.tracks {
            return None;
        }
        let t = self.update_track(view)?;
        Some(self.encircle(view, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_bearings_are_even_and_keep_the_robots_order() {
        let c = Vec2::new(5.0, 5.0);
        let poses = [
            Vec2::new(8.0, 5.2),
            Vec2::new(5.1, 9.0),
            Vec2::new(1.0, 4.0),
            Vec2::new(5.0, 1.0),
        ];
        let b = spread_bearings(c, &poses);
        let mut sorted = b.clone();
        sorted.sort_by(f32::total_cmp);
        for w in sorted.windows(2) {
            assert!((w[1] - w[0] - TAU / 4.0).abs() < 1e-4, "{b:?}");
        }
        for (p, a) in poses.iter().zip(&b) {
            let d = *p - c;
            let e = (d.y.atan2(d.x) - a + TAU * 1.5).rem_euclid(TAU) - TAU * 0.5;
            assert!(e.abs() < 0.3, "each robot stays near its own bearing: {e}");
        }
    }

    #[test]
    fn the_ring_closes_only_when_the_robots_are_spread() {
        let c = Vec2::new(5.0, 5.0);
        let spread = [
            Vec2::new(8.0, 5.0),
            Vec2::new(5.0, 8.0),
            Vec2::new(2.0, 5.0),
            Vec2::new(5.0, 2.0),
        ];
        let b = spread_bearings(c, &spread);
        assert!((ring_radius(c, &spread, &b, 0.9) - 0.9).abs() < 1e-3);
        let bunched = [
            Vec2::new(8.0, 5.0),
            Vec2::new(8.0, 5.6),
            Vec2::new(8.0, 4.4),
            Vec2::new(8.0, 6.2),
        ];
        let b = spread_bearings(c, &bunched);
        assert!(ring_radius(c, &bunched, &b, 0.9) > 1.3);
    }
}
