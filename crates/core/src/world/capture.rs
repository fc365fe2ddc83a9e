//! The capture test: the hunt ends when at least `min_hunters` hunters are within `radius`
//! of the target and (optionally) the target lies inside the convex hull of those hunters.

use crate::config::CaptureConfig;
use glam::Vec2;

/// Whether the target at `t` is inside the convex hull of `points` (boundary included).
///
/// In 2-D a point lies in the hull of a set exactly when no half-plane through it holds the
/// whole set: sorted by angle around `t`, no gap between consecutive directions exceeds π.
pub fn inside_hull(t: Vec2, points: &[Vec2]) -> bool {
    const EPS: f32 = 1e-6;
    if points.iter().any(|p| (*p - t).length() <= EPS) {
        return true;
    }
    if points.len() < 2 {
        return false;
    }
    let mut angles: Vec<f32> = points
        .iter()
        .map(|p| {
            let d = *p - t;
            d.y.atan2(d.x)
        })
        .collect();
    angles.sort_by(f32::total_cmp);
    let mut max_gap = angles[0] + std::f32::consts::TAU - angles[angles.len() - 1];
    for w in angles.windows(2) {
        max_gap = max_gap.max(w[1] - w[0]);
    }
    max_gap <= std::f32::consts::PI + EPS
}

/// The capture test over the positions of the alive hunters.
pub fn is_captured(target: Vec2, hunters: &[Vec2], cfg: &CaptureConfig) -> bool {
    let near: Vec<Vec2> = hunters
        .iter()
        .copied()
        .filter(|h| (*h - target).length() <= cfg.radius)
        .collect();
    near.len() >= cfg.min_hunters && (!cfg.require_hull || inside_hull(target, &near))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> CaptureConfig {
        CaptureConfig::default()
    }

    #[test]
    fn three_around_is_a_capture_three_on_one_side_is_not() {
        let t = Vec2::new(5.0, 5.0);
        let around = [
            Vec2::new(6.0, 5.0),
            Vec2::new(4.5, 5.9),
            Vec2::new(4.5, 4.1),
        ];
        assert!(is_captured(t, &around, &cfg()));
        let one_side = [
            Vec2::new(6.0, 5.0),
            Vec2::new(6.0, 6.0),
            Vec2::new(6.0, 4.0),
        ];
        assert!(!is_captured(t, &one_side, &cfg()));
        let mut no_hull = cfg();
        no_hull.require_hull = false;
        assert!(is_captured(t, &one_side, &no_hull));
    }

    #[test]
    fn too_far_or_too_few_is_no_capture() {
        let t = Vec2::new(5.0, 5.0);
        let far = [
            Vec2::new(7.0, 5.0),
            Vec2::new(4.5, 5.9),
            Vec2::new(4.5, 4.1),
        ];
        assert!(!is_captured(t, &far, &cfg()));
        let two = [Vec2::new(6.0, 5.0), Vec2::new(4.0, 5.0)];
        assert!(!is_captured(t, &two, &cfg()));
        // Two hunters on opposite sides: the target is on the hull's boundary.
        assert!(inside_hull(t, &two));
    }
}
