//! `hfc-trilaterate`: when fitness is a distance, every robot can estimate the target from the
//! positions and distances all robots share — a linear least-squares trilateration over the
//! alive robots — and the pack rings around the estimate. When fewer than three robots are
//! alive, the fitness is not a distance, or the robots are too nearly collinear for a
//! well-conditioned estimate, it falls back to `hfc`. Robots without a reading are left out
//! of the estimate. Against a target that moves every tick (`target.behaviour = "evade"`) it
//! re-estimates and re-rings every tick; otherwise once per iteration, as before.

use super::hfc::{AntagonistRule, Hfc};
use super::{Decision, Strategy, SwarmView, ring_slots};
use crate::config::{Config, FitnessKind, TargetBehaviour};
use crate::hfc::{Role, assign_roles, correct_desired_position};
use crate::seeding::SimRng;
use crate::world::Slot;
use crate::world::sensing::{distance_of_fitness, is_reading};
use glam::Vec2;

/// Least-squares target estimate from `(position, distance)` pairs: subtracting the first
/// circle equation from the others gives 2 (p_i − p_0)·T = |p_i − p_0|² − d_i² + d_0² (in
/// coordinates centred at p_0). Returns None when fewer than three pairs are given or the
/// normal matrix's eigenvalue ratio is below `min_conditioning`.
pub fn trilaterate(points: &[(Vec2, f32)], min_conditioning: f32) -> Option<Vec2> {
    if points.len() < 3 {
        return None;
    }
    let (p0, d0) = points[0];
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for &(p, d) in &points[1..] {
        let q = (p - p0).as_dvec2();
        let rhs = q.length_squared() - (d as f64).powi(2) + (d0 as f64).powi(2);
        let (ax, ay) = (2.0 * q.x, 2.0 * q.y);
        a11 += ax * ax;
        a12 += ax * ay;
        a22 += ay * ay;
        b1 += ax * rhs;
        b2 += ay * rhs;
    }
    let tr = a11 + a22;
    let det = a11 * a22 - a12 * a12;
    let disc = ((a11 - a22).powi(2) + 4.0 * a12 * a12).sqrt();
    let (l_max, l_min) = (0.5 * (tr + disc), 0.5 * (tr - disc));
    if l_max <= 0.0 || l_min / l_max < min_conditioning as f64 || det.abs() < 1e-12 {
        return None;
    }
    let tx = (a22 * b1 - a12 * b2) / det;
    let ty = (a11 * b2 - a12 * b1) / det;
    let t = p0 + Vec2::new(tx as f32, ty as f32);
    t.is_finite().then_some(t)
}

/// Trilaterating HFC, with an `hfc` brain to fall back on.
#[derive(Debug, Clone)]
pub struct HfcTrilaterate {
    fallback: Hfc,
    fitness: FitnessKind,
    radius: f32,
    min_conditioning: f32,
    clearance: f32,
    tracks: bool,
}

impl HfcTrilaterate {
    /// A fresh `hfc-trilaterate` brain for one robot.
    pub fn new(cfg: &Config) -> HfcTrilaterate {
        HfcTrilaterate {
            fallback: Hfc::new(cfg, AntagonistRule::Configured),
            fitness: cfg.sensing.fitness,
            radius: cfg.trilaterate.radius,
            min_conditioning: cfg.trilaterate.min_conditioning,
            clearance: cfg.hfc.clearance,
            tracks: cfg.target.behaviour == TargetBehaviour::Evade,
        }
    }

    fn estimate(&self, peers: &[Slot]) -> Option<Vec2> {
        estimate_target(peers, self.fitness, self.min_conditioning)
    }

    /// The ring decision around `target`.
    fn ring(&self, view: &SwarmView<'_>, target: Vec2) -> Decision {
        let fitness: Vec<f32> = view.peers.iter().map(|s| s.fitness).collect();
        let alive: Vec<bool> = view.peers.iter().map(|s| s.alive).collect();
        let role = assign_roles(&fitness, &alive, 0)[view.me];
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
}

/// The trilaterated target from the alive robots that have a reading, when the fitness is a
/// distance (None otherwise, or when [`trilaterate`] refuses).
pub fn estimate_target(peers: &[Slot], kind: FitnessKind, min_conditioning: f32) -> Option<Vec2> {
    let pts: Option<Vec<(Vec2, f32)>> = peers
        .iter()
        .filter(|s| s.alive && is_reading(s.fitness))
        .map(|s| distance_of_fitness(kind, s.fitness).map(|d| (s.pose, d)))
        .collect();
    trilaterate(&pts?, min_conditioning)
}

impl Strategy for HfcTrilaterate {
    fn decide(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Decision {
        let Some(target) = self.estimate(view.peers) else {
            return self.fallback.decide(view, rng);
        };
        self.fallback.finish(view, Role::None);
        self.ring(view, target)
    }

    fn track(&mut self, view: &SwarmView<'_>, _rng: &mut SimRng) -> Option<Decision> {
        if !self.tracks {
            return None;
        }
        let target = self.estimate(view.peers)?;
        Some(self.ring(view, target))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_distances_give_the_target_and_collinear_robots_none() {
        let t = Vec2::new(7.0, 3.0);
        let ps = [
            Vec2::new(1.0, 1.0),
            Vec2::new(9.0, 2.0),
            Vec2::new(4.0, 8.0),
            Vec2::new(8.0, 9.0),
        ];
        let pts: Vec<(Vec2, f32)> = ps.iter().map(|p| (*p, (*p - t).length())).collect();
        let e = trilaterate(&pts, 0.02).expect("well conditioned");
        assert!((e - t).length() < 1e-3, "{e:?}");
        let line: Vec<(Vec2, f32)> = (0..4)
            .map(|i| {
                let p = Vec2::new(i as f32, 2.0 * i as f32);
                (p, (p - t).length())
            })
            .collect();
        assert!(trilaterate(&line, 0.02).is_none());
        assert!(trilaterate(&pts[..2], 0.02).is_none());
    }
}
