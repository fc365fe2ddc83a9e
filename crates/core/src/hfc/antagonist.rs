//! Antagonists, eqs (1)–(4) and Algorithm 2: search a sector of directions around the
//! bearing to the leader, one trial step per iteration, keep a step that did not lower the
//! fitness, go back and try the next direction otherwise, and leave a spot it keeps
//! revisiting (stuck, Figs. 5–6) even if that leads away from the target.
//!
//! Reading (docs/PAPER.md, eq 4 and Algorithm 2): the sector is tried from its centre outwards (centre, then
//! alternating sides) rather than from its clockwise end; inaccessible candidates are skipped
//! without correction (Algorithm 2, lines 5–6).

use crate::seeding::SimRng;
use crate::world::map::Map;
use glam::Vec2;
use rand::Rng;
use std::collections::VecDeque;
use std::f32::consts::TAU;

/// Eq (1): Θ = 2·atan(y / (√(x² + y²) + x)) with (x, y) = R_l − R_a, the half-angle form of
/// atan2(y, x) (the garbled "+1" of the extracted text is read as noise). Returns (−π, π].
pub fn leader_bearing(leader: Vec2, antagonist: Vec2) -> f32 {
    let d = leader - antagonist;
    d.y.atan2(d.x)
}

/// Eq (2): Θ' = Θ for Θ ∈ [0, π], Θ + 2π otherwise — the bearing in [0, 2π).
pub fn wrap_bearing(theta: f32) -> f32 {
    if theta >= 0.0 { theta } else { theta + TAU }
}

/// Eq (4): the direction indices φ ∈ [ψΘ'/2π − l1, ψΘ'/2π + l2] (centre rounded to the
/// nearest direction), ordered from the centre outward.
pub fn search_directions(theta_p: f32, psi: u32, l1: u32, l2: u32) -> Vec<i32> {
    let c = (psi as f32 * theta_p / TAU).round() as i32;
    let mut out = vec![c];
    for k in 1..=l1.max(l2) as i32 {
        if k <= l1 as i32 {
            out.push(c - k);
        }
        if k <= l2 as i32 {
            out.push(c + k);
        }
    }
    out
}

/// Eq (3): the temporary position R_a + β ⊙ (cos(2πφ/ψ), sin(2πφ/ψ)).
pub fn candidate_position(ra: Vec2, beta: Vec2, phi: i32, psi: u32) -> Vec2 {
    let a = TAU * phi as f32 / psi as f32;
    ra + beta * Vec2::new(a.cos(), a.sin())
}

/// An antagonist's memory across iterations (Algorithm 2).
#[derive(Debug, Clone, Default)]
pub struct AntagonistSearch {
    /// The accepted position ("old R^a") and its fitness; None until the first search.
    origin: Option<(Vec2, f32)>,
    /// Index into the sector of the direction being tried.
    cursor: usize,
    /// Recently accepted positions, for stuck detection (line 10).
    memory: VecDeque<Vec2>,
}

/// Parameters of the antagonist search.
#[derive(Debug, Clone, Copy)]
pub struct SearchParams {
    pub beta: Vec2,
    pub psi: u32,
    pub l1: u32,
    pub l2: u32,
    pub clearance: f32,
    pub memory: usize,
    pub stuck_visits: usize,
}

impl AntagonistSearch {
    /// Forget the search (the robot left the antagonist role).
    pub fn reset(&mut self) {
        *self = AntagonistSearch::default();
    }

    /// One iteration of Algorithm 2 for the antagonist at `pos` with fitness `phi`, the
    /// leader at `leader`: returns the next desired position.
    pub fn next_position(
        &mut self,
        pos: Vec2,
        phi: f32,
        leader: Vec2,
        map: &Map,
        p: &SearchParams,
        rng: &mut SimRng,
    ) -> Vec2 {
        // Lines 9–14: keep the trial position if fitness did not drop, else go back and try
        // the next direction.
        match self.origin {
            Some((_, old)) if phi >= old => self.accept(pos, phi, p),
            Some(_) => self.cursor += 1,
            None => self.accept(pos, phi, p),
        }
        let (origin, _) = self.origin.unwrap_or((pos, phi));
        let theta_p = wrap_bearing(leader_bearing(leader, origin));
        let dirs = search_directions(theta_p, p.psi, p.l1, p.l2);
        while self.cursor < dirs.len() {
            let c = candidate_position(origin, p.beta, dirs[self.cursor], p.psi);
            // Lines 5–6: an inaccessible candidate is skipped, not corrected.
            if map.is_accessible(c, p.clearance) && !self.is_stuck_at(c, p) {
                return c;
            }
            self.cursor += 1;
        }
        // The sector is exhausted or stuck: take another path, even away from the target.
        let start = rng.random_range(0..p.psi as i32);
        for k in 0..p.psi as i32 {
            let phi_idx = start + k;
            if dirs.contains(&phi_idx.rem_euclid(p.psi as i32)) {
                continue;
            }
            let c = candidate_position(origin, p.beta, phi_idx, p.psi);
            if map.is_accessible(c, p.clearance) {
                // Accept it unconditionally on arrival.
                self.origin = None;
                self.cursor = 0;
                return c;
            }
        }
        self.cursor = 0;
        origin
    }

    fn accept(&mut self, pos: Vec2, phi: f32, p: &SearchParams) {
        self.origin = Some((pos, phi));
        self.cursor = 0;
        self.memory.push_back(pos);
        while self.memory.len() > p.memory {
            self.memory.pop_front();
        }
    }

    /// Stuck: the candidate is (nearly) a position already visited `stuck_visits − 1` times.
    fn is_stuck_at(&self, c: Vec2, p: &SearchParams) -> bool {
        let near = 0.5 * p.beta.min_element();
        self.memory
            .iter()
            .filter(|m| (**m - c).length() < near)
            .count()
            + 1
            >= p.stuck_visits
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    #[test]
    fn eq1_is_atan2_of_leader_minus_antagonist() {
        let t = leader_bearing(Vec2::new(1.0, 1.0), Vec2::ZERO);
        assert!((t - PI / 4.0).abs() < 1e-6);
        // The half-angle form of eq (1), evaluated literally without the "+1".
        let (x, y) = (-3.0f32, -4.0f32);
        let literal = 2.0 * (y / ((x * x + y * y).sqrt() + x)).atan();
        assert!((leader_bearing(Vec2::new(x, y), Vec2::ZERO) - literal).abs() < 1e-5);
    }

    #[test]
    fn eq2_maps_into_zero_two_pi() {
        assert!((wrap_bearing(-PI / 2.0) - 1.5 * PI).abs() < 1e-6);
        assert_eq!(wrap_bearing(1.0), 1.0);
    }

    #[test]
    fn eq3_eq4_candidates_around_the_bearing() {
        // Bearing π/2 with ψ = 8: centre direction 2, sector {2, 1, 3}.
        assert_eq!(search_directions(PI / 2.0, 8, 1, 1), vec![2, 1, 3]);
        assert_eq!(search_directions(0.1, 8, 2, 1), vec![0, -1, 1, -2]);
        let c = candidate_position(Vec2::new(1.0, 1.0), Vec2::splat(1.6), 2, 8);
        assert!((c - Vec2::new(1.0, 2.6)).length() < 1e-5);
    }
}
