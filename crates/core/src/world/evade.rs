//! The evading target (`target.behaviour = "evade"`): it moves every tick, at
//! `target.speed` × `world.max_speed`, and flees the hunters it sees.
//!
//! The rule, every tick:
//! 1. It sees the alive hunters within `target.sensing_range`. When it sees none it wanders:
//!    it keeps its heading, turned by a small random angle, and turns away from walls and
//!    obstacles it would hit (the free distance still scores the headings).
//! 2. Otherwise it scores `target.headings` evenly spaced candidate headings (the fan turned by
//!    a random offset each tick, from the target's stream), each by the point q it would reach
//!    `target.lookahead` ahead along it (shortened to the free distance of that ray):
//!    - *who gets there first*: the margin min_h (|q − h| − |q − T| / ρ), ρ the speed ratio —
//!      positive where the target arrives before every seen hunter, so it runs for the gaps
//!      between hunters and toward space that is its own, not merely away from the nearest;
//!    - *room*: the free distance of the ray (a heading into a wall or corner scores low, so
//!      it does not run into places it can be trapped in);
//!    - *away*: the heading's agreement with the distance-weighted flight direction
//!      Σ_h (T − h)/|T − h|², a tie-breaker, and a little inertia against dithering.
//! 3. It takes the best heading whose one-tick step is free (swept as a disc against walls,
//!    obstacles and the hunters' bodies); when none is, it stays.
//!
//! Invariant, as for the walk: the target never leaves the world nor enters an obstacle.

use super::map::Map;
use crate::config::TargetConfig;
use crate::seeding::SimRng;
use glam::Vec2;
use rand::Rng;
use std::f32::consts::TAU;

/// Weight of the free distance (per lookahead) in a heading's score.
const ROOM_WEIGHT: f32 = 1.5;
/// Weight of the agreement with the weighted flight direction.
const AWAY_WEIGHT: f32 = 0.5;
/// Weight of keeping the previous heading.
const INERTIA_WEIGHT: f32 = 0.2;
/// Largest random turn per tick of a wandering target, radians.
const WANDER_TURN: f32 = 0.3;

/// What one evasive move needs to know about the world.
#[derive(Debug, Clone, Copy)]
pub struct EvadeInput<'a> {
    pub map: &'a Map,
    /// The alive hunters' positions.
    pub hunters: &'a [Vec2],
    /// The hunters' body radius (the target's step is swept against their discs).
    pub robot_radius: f32,
    /// The hunters' top speed, m/s.
    pub max_speed: f32,
    /// The tick length, s.
    pub dt: f32,
}

/// The evader's state between ticks: its heading.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Evader {
    heading: f32,
}

impl Evader {
    /// The heading it last moved along, radians.
    pub fn heading(&self) -> f32 {
        self.heading
    }

    /// An evader that moved along `heading` last (for a resumed world).
    pub fn with_heading(heading: f32) -> Evader {
        Evader { heading }
    }

    /// One tick's move of the target from `t`; returns the new position.
    pub fn step(
        &mut self,
        t: Vec2,
        cfg: &TargetConfig,
        input: &EvadeInput<'_>,
        rng: &mut SimRng,
    ) -> Vec2 {
        let step = cfg.speed * input.max_speed * input.dt;
        let seen: Vec<Vec2> = input
            .hunters
            .iter()
            .copied()
            .filter(|h| (*h - t).length() <= cfg.sensing_range)
            .collect();
        let offset = rng.random_range(0.0..TAU / cfg.headings as f32);
        let wander = self.heading + rng.random_range(-WANDER_TURN..=WANDER_TURN);
        let body = cfg.radius.max(1e-3);
        let mut best: Option<(f32, f32, Vec2)> = None;
        for k in 0..cfg.headings {
            let a = offset + TAU * k as f32 / cfg.headings as f32;
            let dir = Vec2::new(a.cos(), a.sin());
            let delta = dir * step;
            let sweep = input.map.sweep_disc(t, delta, body, &[]);
            if sweep.contact.is_some()
                || blocked_by_hunters(t + delta, &seen, body + input.robot_radius)
            {
                continue;
            }
            let score = if seen.is_empty() {
                wander_score(dir, wander, room(input.map, t, dir, cfg.lookahead, body))
            } else {
                flight_score(t, dir, self.heading, cfg, &seen, input.map, body)
            };
            if best.is_none_or(|(s, _, _)| score > s) {
                best = Some((score, a, t + delta));
            }
        }
        match best {
            Some((_, a, next)) => {
                self.heading = a;
                next
            }
            None => t,
        }
    }
}

/// Whether a target at `p` would overlap a hunter's body.
fn blocked_by_hunters(p: Vec2, hunters: &[Vec2], gap: f32) -> bool {
    hunters.iter().any(|h| (*h - p).length() < gap)
}

/// The free distance from `t` along unit `dir`, up to `lookahead`, less the target's body.
fn room(map: &Map, t: Vec2, dir: Vec2, lookahead: f32, body: f32) -> f32 {
    (map.ray_distance(t, dir, lookahead + body, &[], 0.0) - body).clamp(0.0, lookahead)
}

/// A wandering target's score of heading `dir`: close to its (randomly turned) heading, with
/// room ahead.
fn wander_score(dir: Vec2, wander: f32, room: f32) -> f32 {
    dir.dot(Vec2::new(wander.cos(), wander.sin())) + room
}

/// A fleeing target's score of heading `dir` (the rule of the module doc).
fn flight_score(
    t: Vec2,
    dir: Vec2,
    heading: f32,
    cfg: &TargetConfig,
    seen: &[Vec2],
    map: &Map,
    body: f32,
) -> f32 {
    let free = room(map, t, dir, cfg.lookahead, body);
    let q = t + dir * free;
    let own = (q - t).length() / cfg.speed;
    let margin = seen
        .iter()
        .map(|h| (q - *h).length() - own)
        .fold(f32::INFINITY, f32::min);
    let away: Vec2 = seen
        .iter()
        .map(|h| (t - *h) / (t - *h).length_squared().max(1e-4))
        .sum();
    let inertia = dir.dot(Vec2::new(heading.cos(), heading.sin()));
    margin
        + ROOM_WEIGHT * free
        + AWAY_WEIGHT * dir.dot(away.normalize_or_zero())
        + INERTIA_WEIGHT * inertia
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{TargetBehaviour, TargetConfig};
    use crate::seeding::{Owner, owner_rng};

    fn cfg() -> TargetConfig {
        TargetConfig {
            behaviour: TargetBehaviour::Evade,
            ..TargetConfig::default()
        }
    }

    fn input<'a>(map: &'a Map, hunters: &'a [Vec2]) -> EvadeInput<'a> {
        EvadeInput {
            map,
            hunters,
            robot_radius: 0.25,
            max_speed: 4.0,
            dt: 0.1,
        }
    }

    #[test]
    fn flees_from_a_hunter_at_full_speed() {
        let map = Map::new(20.0, 20.0, Vec::new());
        let hunters = [Vec2::new(8.0, 10.0)];
        let mut e = Evader::default();
        let mut rng = owner_rng(0, Owner::Target);
        let t = Vec2::new(10.0, 10.0);
        let next = e.step(t, &cfg(), &input(&map, &hunters), &mut rng);
        assert!(((next - t).length() - 0.4).abs() < 1e-4, "{next:?}");
        assert!(next.x > t.x, "moves away from the hunter: {next:?}");
    }

    #[test]
    fn runs_for_the_gap_rather_than_into_the_wall_behind_it() {
        let map = Map::new(20.0, 20.0, Vec::new());
        // Two hunters left of the target, a wall 1 m to its right: the way out is up or down.
        let hunters = [Vec2::new(16.0, 11.0), Vec2::new(16.0, 9.0)];
        let mut e = Evader::default();
        let mut rng = owner_rng(1, Owner::Target);
        let t = Vec2::new(19.0, 10.0);
        let next = e.step(t, &cfg(), &input(&map, &hunters), &mut rng);
        let d = next - t;
        assert!(d.y.abs() > d.x.abs(), "turns along the wall: {d:?}");
    }

    #[test]
    fn never_leaves_the_world_and_wanders_when_alone() {
        let map = Map::new(10.0, 10.0, Vec::new());
        let mut e = Evader::default();
        let mut rng = owner_rng(2, Owner::Target);
        let mut t = Vec2::new(5.0, 5.0);
        let mut moved = 0.0;
        for _ in 0..500 {
            let next = e.step(t, &cfg(), &input(&map, &[]), &mut rng);
            moved += (next - t).length();
            t = next;
            assert!(map.is_free(t, 0.25, 0.0), "{t:?}");
        }
        assert!(moved > 150.0, "keeps moving: {moved}");
    }
}
