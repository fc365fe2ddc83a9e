//! `apf`: an artificial potential field — attraction to Dp, repulsion from obstacles, walls
//! and robots within `influence` (surface to surface) — with a fix for local minima: when the
//! robot stops making progress toward Dp for `stall_ticks` ticks, it follows the boundary of
//! the nearest obstacle (turning toward the side that faces Dp) until it is closer to Dp
//! than where it got stuck.

use super::{Planner, PlannerInput, slide_move};
use crate::config::ApfConfig;
use glam::Vec2;

/// The potential-field planner with its escape state.
#[derive(Debug, Clone)]
pub struct Apf {
    cfg: ApfConfig,
    best: f32,
    stalled: u32,
    /// Boundary following: the distance to Dp at which it started, and the turn side.
    escape: Option<(f32, f32)>,
}

impl Apf {
    /// A fresh planner.
    pub fn new(cfg: &ApfConfig) -> Apf {
        Apf {
            cfg: cfg.clone(),
            best: f32::INFINITY,
            stalled: 0,
            escape: None,
        }
    }

    /// The repulsive push and the outward normal of the nearest surface within range.
    fn repulsion(&self, input: &PlannerInput<'_>) -> (Vec2, Option<Vec2>) {
        let p = input.pose;
        let r = input.radius;
        let d0 = self.cfg.influence;
        let mut force = Vec2::ZERO;
        let mut nearest: Option<(f32, Vec2)> = None;
        let mut push = |d: f32, n: Vec2| {
            if d < d0 && n != Vec2::ZERO {
                let d = d.max(1e-3);
                force += n * self.cfg.repulsion * (1.0 / d - 1.0 / d0) / (d * d);
                if nearest.is_none_or(|(bd, _)| d < bd) {
                    nearest = Some((d, n));
                }
            }
        };
        for o in &input.map.obstacles {
            let d = o.distance_to_point(p) - r;
            if d < d0 {
                push(d, o.outward_normal(p));
            }
        }
        let (w, h) = (input.map.width, input.map.height);
        push(p.x - r, Vec2::X);
        push(w - p.x - r, -Vec2::X);
        push(p.y - r, Vec2::Y);
        push(h - p.y - r, -Vec2::Y);
        for &b in input.bodies {
            let off = p - b;
            if off.length_squared() < 1e-12 {
                continue;
            }
            push(off.length() - 2.0 * r, off.normalize_or_zero());
        }
        (force, nearest.map(|(_, n)| n))
    }
}

impl Planner for Apf {
    fn velocity(&mut self, input: &PlannerInput<'_>) -> Vec2 {
        if input.new_goal {
            self.best = f32::INFINITY;
            self.stalled = 0;
            self.escape = None;
        }
        let to_goal = input.dp - input.pose;
        let dist = to_goal.length();
        let vmax = input.max_speed;
        if dist < 1e-4 {
            return Vec2::ZERO;
        }
        if dist < self.best - 0.02 {
            self.best = dist;
            self.stalled = 0;
        } else {
            self.stalled += 1;
        }
        let attract = (to_goal * self.cfg.attraction).clamp_length_max(vmax);
        let (repel, normal) = self.repulsion(input);
        if let Some((start, _)) = self.escape
            && dist < start - 0.05
        {
            self.escape = None;
            self.stalled = 0;
        }
        if self.escape.is_none()
            && self.stalled >= self.cfg.stall_ticks
            && dist > 0.1
            && let Some(n) = normal
        {
            let left = n.perp();
            let side = if left.dot(to_goal) >= 0.0 { 1.0 } else { -1.0 };
            self.escape = Some((dist, side));
        }
        let mut v = attract + repel;
        if let (Some((_, side)), Some(n)) = (self.escape, normal) {
            // Follow the boundary: tangent to the nearest surface, slightly toward it.
            v = (n.perp() * side - n * 0.1).normalize_or_zero() * vmax;
        }
        let v = v.clamp_length_max(vmax.min(dist / input.dt));
        slide_move(input, v * input.dt) / input.dt
    }
}
