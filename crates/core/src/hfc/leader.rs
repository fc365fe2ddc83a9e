//! The leader's own motion, which the paper leaves open. Reading used here (docs/PAPER.md): the
//! leader *probes* — a trial-step climb of step β·probe_step. While its fitness improves it
//! keeps its heading; otherwise it steps back to the last better position and turns.
//!
//! A robot that has just become leader starts along its own last displacement if that
//! improved its fitness, else along a random heading from its own stream.

use crate::seeding::SimRng;
use glam::Vec2;
use rand::Rng;
use std::f32::consts::{PI, TAU};

/// The probing leader's memory across iterations.
#[derive(Debug, Clone, Default)]
pub struct LeaderProbe {
    heading: Option<f32>,
    /// The best position probed from and its fitness.
    base: Option<(Vec2, f32)>,
    /// Failed trials since the base was set: the target moves, so a base's fitness goes
    /// stale; after two failures the robot climbs on from where it stands.
    failures: u32,
}

impl LeaderProbe {
    /// Forget the climb (the robot is no longer the leader).
    pub fn reset(&mut self) {
        *self = LeaderProbe::default();
    }

    /// The leader's next desired position. `last` is the robot's own pose and fitness at the
    /// previous iteration, if it had one.
    pub fn next_position(
        &mut self,
        pos: Vec2,
        phi: f32,
        last: Option<(Vec2, f32)>,
        step: Vec2,
        rng: &mut SimRng,
    ) -> Vec2 {
        let heading = match (self.heading, self.base) {
            (Some(h), Some((_, base_phi))) => {
                if phi > base_phi {
                    self.base = Some((pos, phi));
                    self.failures = 0;
                    h
                } else {
                    self.failures += 1;
                    if self.failures >= 2 {
                        self.base = Some((pos, phi));
                        self.failures = 0;
                    }
                    // Turn away from the failed direction: anywhere in the back half.
                    (h + rng.random_range(PI * 0.5..PI * 1.5)).rem_euclid(TAU)
                }
            }
            _ => {
                self.base = Some((pos, phi));
                match last {
                    Some((lp, lphi)) if phi > lphi && (pos - lp).length() > 1e-3 => {
                        let d = pos - lp;
                        d.y.atan2(d.x)
                    }
                    _ => rng.random_range(0.0..TAU),
                }
            }
        };
        self.heading = Some(heading);
        let (from, _) = self.base.unwrap_or((pos, phi));
        from + Vec2::new(heading.cos(), heading.sin()) * step
    }
}
