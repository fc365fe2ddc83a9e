//! Followers, eqs (5)–(8) and Algorithm 1: summoning toward the leader when far, preying
//! (encircling, with overshoot) when near.

use glam::Vec2;

/// The step vectors of eq (8): β = range·S, γ = ¾·β, α = 2·β, with range = (W, H).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepVectors {
    /// α, the advancing vector (summoning, eq 6).
    pub alpha: Vec2,
    /// β, the seeking factors (antagonist search, eq 3).
    pub beta: Vec2,
    /// γ, the preying vector (eq 7).
    pub gamma: Vec2,
}

/// Eq (8): β = (max xs − min xs, max ys − min ys)·S; γ = ¾β; α = 2β.
pub fn step_vectors(width: f32, height: f32, s: f32) -> StepVectors {
    let beta = Vec2::new(width, height) * s;
    StepVectors {
        alpha: beta * 2.0,
        beta,
        gamma: beta * 0.75,
    }
}

/// Eq (5): Dconv = σ · (1/(max xs − min xs) + 1/(max ys − min ys))⁻¹.
pub fn convergence_distance(width: f32, height: f32, sigma: f32) -> f32 {
    sigma / (1.0 / width + 1.0 / height)
}

/// Eq (6), summoning: R_f + α ⊙ (R_l − R_f) ⊙ ε ⊙ |R_l − R_f|⁻¹ — per axis a step of α·ε
/// toward the leader (the last two factors are the sign of the difference; 0 on an axis where
/// the two already agree).
pub fn summoning_step(rf: Vec2, rl: Vec2, alpha: Vec2, epsilon: Vec2) -> Vec2 {
    let d = rl - rf;
    let sign = Vec2::new(sign0(d.x), sign0(d.y));
    rf + alpha * sign * epsilon
}

/// Eq (7), preying: R_f + γ ⊙ (R_l − R_f) ⊙ τ, with τ ∈ [0, τ_max − i/max_iter] per axis.
pub fn preying_step(rf: Vec2, rl: Vec2, gamma: Vec2, tau: Vec2) -> Vec2 {
    rf + gamma * (rl - rf) * tau
}

/// The upper end of τ's range in eq (7) at iteration `i` of `max_iter` (never below 0).
pub fn tau_upper(tau_max: f32, i: u32, max_iter: u32) -> f32 {
    (tau_max - i as f32 / max_iter.max(1) as f32).max(0.0)
}

/// Algorithm 1, lines 2–6: which of eqs (6)/(7) applies.
pub fn is_summoning(rf: Vec2, rl: Vec2, dconv: f32) -> bool {
    (rf - rl).length() > dconv
}

fn sign0(v: f32) -> f32 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq8_step_vectors_for_the_paper_world() {
        let v = step_vectors(20.0, 20.0, 0.05);
        assert_eq!(v.beta, Vec2::splat(1.0));
        assert_eq!(v.gamma, Vec2::splat(0.75));
        assert_eq!(v.alpha, Vec2::splat(2.0));
    }

    #[test]
    fn eq5_dconv_is_ten_sigma_for_20_by_20() {
        assert!((convergence_distance(20.0, 20.0, 1.0) - 10.0).abs() < 1e-6);
        assert!((convergence_distance(20.0, 20.0, 0.5) - 5.0).abs() < 1e-6);
        // 10 x 40: (1/10 + 1/40)^-1 = 8.
        assert!((convergence_distance(10.0, 40.0, 1.0) - 8.0).abs() < 1e-5);
    }

    #[test]
    fn eq6_summoning_steps_alpha_epsilon_toward_the_leader_per_axis() {
        let p = summoning_step(
            Vec2::new(1.0, 9.0),
            Vec2::new(8.0, 2.0),
            Vec2::splat(2.0),
            Vec2::new(0.5, 0.25),
        );
        assert_eq!(p, Vec2::new(2.0, 8.5));
        // Same x as the leader: no step on x.
        let p = summoning_step(
            Vec2::new(3.0, 0.0),
            Vec2::new(3.0, 5.0),
            Vec2::splat(2.0),
            Vec2::ONE,
        );
        assert_eq!(p, Vec2::new(3.0, 2.0));
    }

    #[test]
    fn eq7_preying_scales_the_difference_by_gamma_tau() {
        let p = preying_step(
            Vec2::new(1.0, 1.0),
            Vec2::new(3.0, 5.0),
            Vec2::splat(0.75),
            Vec2::new(2.0, 0.0),
        );
        assert_eq!(p, Vec2::new(4.0, 1.0));
        assert!((tau_upper(2.0, 50, 100) - 1.5).abs() < 1e-6);
        assert!(is_summoning(Vec2::ZERO, Vec2::new(6.0, 0.0), 5.0));
        assert!(!is_summoning(Vec2::ZERO, Vec2::new(4.0, 0.0), 5.0));
    }
}
