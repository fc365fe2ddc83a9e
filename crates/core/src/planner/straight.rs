//! `straight`: head for Dp at full speed; on contact, slide along the surface.

use super::{Planner, PlannerInput, slide_move, step_toward};
use glam::Vec2;

/// The straight-line planner (stateless).
#[derive(Debug, Clone, Copy, Default)]
pub struct Straight;

impl Planner for Straight {
    fn velocity(&mut self, input: &PlannerInput<'_>) -> Vec2 {
        let want = step_toward(input, input.dp);
        slide_move(input, want) / input.dt
    }
}
