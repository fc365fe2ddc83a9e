//! Correction of an inaccessible desired position (Algorithm 1, lines 8–9; Fig. 2): a Dp
//! inside an obstacle, closer than the clearance to one, or outside the world is moved to the
//! closest accessible point — its parry2d projection onto the obstacle's boundary, pushed out
//! by the clearance, then clamped inside the walls.
//!
//! Invariant: the returned point is accessible whenever the map has any accessible point
//! near `dp` (found by a widening search when projections alone do not settle).

use crate::world::map::Map;
use glam::Vec2;

/// The closest accessible point to `dp` for a robot that needs `clearance` around its centre.
pub fn correct_desired_position(map: &Map, dp: Vec2, clearance: f32) -> Vec2 {
    let dp = if dp.is_finite() {
        dp
    } else {
        Vec2::new(map.width, map.height) * 0.5
    };
    if map.is_accessible(dp, clearance) {
        return dp;
    }
    let lo = Vec2::splat(clearance);
    let hi = Vec2::new(map.width, map.height) - lo;
    let mut p = dp.clamp(lo, hi);
    let mut near = Vec::new();
    // Push out of the deepest offending obstacle, a few rounds (obstacles may touch).
    for _ in 0..8 {
        if map.is_accessible(p, clearance) {
            return p;
        }
        // Only an obstacle whose box comes within the clearance can offend: the map's
        // broad phase keeps the cost independent of the map's size (same candidates, same
        // order, so the same choice as a scan of every obstacle).
        map.obstacles_overlapping(
            p - Vec2::splat(clearance),
            p + Vec2::splat(clearance),
            &mut near,
        );
        let worst = near
            .iter()
            .map(|&k| &map.obstacles[k as usize])
            .map(|o| (o, o.distance_to_point(p)))
            .filter(|(_, d)| *d < clearance)
            .min_by(|a, b| {
                let (pa, ia) = a.0.project(p);
                let (pb, ib) = b.0.project(p);
                let da = if ia { -(pa - p).length() } else { a.1 };
                let db = if ib { -(pb - p).length() } else { b.1 };
                da.total_cmp(&db)
            });
        let Some((o, _)) = worst else {
            break;
        };
        let (q, _) = o.project(p);
        let n = o.outward_normal(p);
        p = (q + n * (clearance * 1.001 + 1e-4)).clamp(lo, hi);
    }
    if map.is_accessible(p, clearance) {
        return p;
    }
    nearest_accessible(map, dp, clearance).unwrap_or(p)
}

/// A widening ring search around `dp` for the nearest accessible point.
fn nearest_accessible(map: &Map, dp: Vec2, clearance: f32) -> Option<Vec2> {
    let step = (clearance * 0.25).max(0.02);
    let max_r = map.width.max(map.height);
    thread_local! {
        /// Unit directions of the search's rings, by ring number (the rings of every search
        /// with the same step are the same), computed as the search always computed them.
        static RINGS: std::cell::RefCell<Vec<Vec<Vec2>>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    // No accessible point lies outside the walls' box [lo, hi]: the rings closer to `dp`
    // than the box (a `dp` far outside the world) hold none and are skipped untested (their
    // radii still accumulated step by step, so every tested ring is the ring it always was).
    let lo = Vec2::splat(clearance);
    let hi = Vec2::new(map.width, map.height) - lo;
    let outside = dp - dp.clamp(lo, hi);
    let skip_below = outside.length() - 1e-3;
    let mut r = step;
    let mut ring_no = 0;
    while r <= max_r {
        if r < skip_below {
            ring_no += 1;
            r += step;
            continue;
        }
        let n = ((std::f32::consts::TAU * r / step).ceil() as usize).max(8);
        let best = RINGS.with(|rings| {
            let mut rings = rings.borrow_mut();
            if rings.len() <= ring_no {
                rings.resize(ring_no + 1, Vec::new());
            }
            let ring = &mut rings[ring_no];
            if ring.len() != n {
                ring.clear();
                ring.extend((0..n).map(|k| {
                    let a = std::f32::consts::TAU * k as f32 / n as f32;
                    Vec2::new(a.cos(), a.sin())
                }));
            }
            ring.iter()
                .map(|u| dp + *u * r)
                .find(|p| map.is_accessible(*p, clearance))
        });
        ring_no += 1;
        if best.is_some() {
            return best;
        }
        r += step;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::map::{Obstacle, ObstacleShape};

    #[test]
    fn dp_inside_a_disc_moves_to_its_boundary_plus_clearance() {
        let map = Map::new(
            10.0,
            10.0,
            vec![Obstacle {
                center: Vec2::new(5.0, 5.0),
                shape: ObstacleShape::Disc { radius: 1.0 },
            }],
        );
        let p = correct_desired_position(&map, Vec2::new(5.5, 5.0), 0.3);
        assert!((p - Vec2::new(6.3, 5.0)).length() < 0.01, "{p:?}");
        assert!(map.is_accessible(p, 0.3));
        let p = correct_desired_position(&map, Vec2::new(-1.0, 12.0), 0.3);
        assert_eq!(p, Vec2::new(0.3, 9.7));
        let free = Vec2::new(2.0, 2.0);
        assert_eq!(correct_desired_position(&map, free, 0.3), free);
    }

    /// The ring search as it was before skipping the rings outside the walls.
    fn nearest_accessible_every_ring(map: &Map, dp: Vec2, clearance: f32) -> Option<Vec2> {
        let step = (clearance * 0.25).max(0.02);
        let mut r = step;
        while r <= map.width.max(map.height) {
            let n = ((std::f32::consts::TAU * r / step).ceil() as usize).max(8);
            let best = (0..n)
                .map(|k| {
                    let a = std::f32::consts::TAU * k as f32 / n as f32;
                    dp + Vec2::new(a.cos(), a.sin()) * r
                })
                .find(|p| map.is_accessible(*p, clearance));
            if best.is_some() {
                return best;
            }
            r += step;
        }
        None
    }

    #[test]
    fn nearest_accessible_finds_what_a_search_of_every_ring_finds() {
        // Boxes flush with the walls, so a far-away Dp's clamped point is blocked and the
        // ring search runs, from inside and from far outside the world (within the search's
        // reach, the world's larger side).
        let walls = |x: f32, y: f32| Obstacle {
            center: Vec2::new(x, y),
            shape: ObstacleShape::Box {
                half_extents: [1.5, 1.5],
            },
        };
        let map = Map::new(
            20.0,
            20.0,
            vec![walls(18.5, 10.0), walls(1.5, 1.5), walls(10.0, 18.5)],
        );
        for dp in [
            Vec2::new(35.0, 10.0),
            Vec2::new(-12.0, -8.0),
            Vec2::new(10.0, 33.0),
            Vec2::new(19.0, 10.5),
            Vec2::new(1.0, 1.0),
        ] {
            let got = nearest_accessible(&map, dp, 0.3);
            let want = nearest_accessible_every_ring(&map, dp, 0.3);
            assert_eq!(
                got.map(|p| p.to_array()),
                want.map(|p| p.to_array()),
                "{dp}"
            );
            assert!(got.is_some_and(|p| map.is_accessible(p, 0.3)), "{dp}");
        }
    }
}
