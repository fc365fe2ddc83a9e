//! Roles: the leader (highest fitness), the antagonists and the followers.
//!
//! Re-elected every iteration from the fitness values every robot shares, so every robot that
//! computes the roles from the same tick gets the same answer.

use serde::{Deserialize, Serialize};

/// A robot's role in the pack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// The robot with the highest fitness.
    Leader,
    /// Heads for the leader: summoning (eq 6) or preying (eq 7).
    Follower,
    /// Searches on its own around the leader's bearing (eqs 1–4).
    Antagonist,
    /// Not taking part (lost, or a strategy without roles).
    None,
}

impl Role {
    /// The wire code of the role (shm-layout's `role` byte).
    pub fn code(self) -> u8 {
        match self {
            Role::Leader => 0,
            Role::Follower => 1,
            Role::Antagonist => 2,
            Role::None => 3,
        }
    }
}

/// The antagonist count N_A for `n` robots and antagonism proportion factor λ: an integer
/// in [(n−1)/(λ+1), (n−1)/λ] — the smallest one, or the floor of the upper end when the
/// interval holds none.
pub fn antagonist_count(n: usize, lambda: f32) -> usize {
    if n <= 1 {
        return 0;
    }
    let m = (n - 1) as f64;
    let lam = lambda as f64;
    let lo = (m / (lam + 1.0)).ceil();
    let hi = (m / lam).floor();
    let c = if lo <= hi { lo } else { hi.max(0.0) };
    (c as usize).min(n - 1)
}

/// The leader: the alive robot with the highest fitness (ties: the lowest id).
pub fn elect_leader(fitness: &[f32], alive: &[bool]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for i in 0..fitness.len() {
        if !alive[i] {
            continue;
        }
        match best {
            Some(b) if fitness[i] <= fitness[b] => {}
            _ => best = Some(i),
        }
    }
    best
}

/// Roles for every slot: one leader, then `antagonists` of the remaining alive robots with
/// the lowest fitness (the farthest, most useful as scouts; ties: the higher id), the rest
/// followers; dead slots get [`Role::None`].
pub fn assign_roles(fitness: &[f32], alive: &[bool], antagonists: usize) -> Vec<Role> {
    let mut roles: Vec<Role> = alive
        .iter()
        .map(|a| if *a { Role::Follower } else { Role::None })
        .collect();
    let Some(leader) = elect_leader(fitness, alive) else {
        return roles;
    };
    roles[leader] = Role::Leader;
    let mut rest: Vec<usize> = (0..fitness.len())
        .filter(|&i| alive[i] && i != leader)
        .collect();
    rest.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]).then(b.cmp(&a)));
    for &i in rest.iter().take(antagonists) {
        roles[i] = Role::Antagonist;
    }
    roles
}

/// Roles when some robots have no reading this iteration (`reading[i]`, a failed or dropped
/// sensor): the leader and antagonists are chosen among the robots with a reading, by
/// [`assign_roles`] (a robot that cannot sense can neither climb nor search), and an alive
/// robot without one follows the leader. When no alive robot has a reading, nobody leads and
/// every alive robot gets [`Role::Follower`] (the strategy then holds its last Dp).
pub fn assign_roles_with_readings(
    fitness: &[f32],
    alive: &[bool],
    reading: &[bool],
    antagonists: usize,
) -> Vec<Role> {
    let sensing: Vec<bool> = alive.iter().zip(reading).map(|(a, r)| *a && *r).collect();
    let mut roles = assign_roles(fitness, &sensing, antagonists);
    for i in 0..roles.len() {
        if alive[i] && !sensing[i] {
            roles[i] = Role::Follower;
        }
    }
    roles
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn antagonist_count_follows_lambda_interval() {
        assert_eq!(antagonist_count(4, 2.0), 1); // [1, 1.5]
        assert_eq!(antagonist_count(4, 1.0), 2); // [1.5, 3]
        assert_eq!(antagonist_count(10, 2.0), 3); // [3, 4.5]
        assert_eq!(antagonist_count(10, 5.0), 1); // [1.5, 1.8] holds no integer: floor(1.8)
        assert_eq!(antagonist_count(1, 1.0), 0);
    }

    #[test]
    fn leader_is_highest_fitness_and_antagonists_the_lowest() {
        let fit = [-3.0, -1.0, -5.0, -2.0];
        let roles = assign_roles(&fit, &[true; 4], 1);
        assert_eq!(
            roles,
            vec![
                Role::Follower,
                Role::Leader,
                Role::Antagonist,
                Role::Follower
            ]
        );
        let roles = assign_roles(&fit, &[true, false, true, true], 1);
        assert_eq!(
            roles,
            vec![Role::Follower, Role::None, Role::Antagonist, Role::Leader]
        );
    }

    #[test]
    fn a_robot_without_a_reading_follows_and_never_leads() {
        // Robot 1 would lead, but its sensor gave nothing this iteration.
        let fit = [-3.0, -1.0, -5.0, -2.0];
        let reading = [true, false, true, true];
        let roles = assign_roles_with_readings(&fit, &[true; 4], &reading, 1);
        assert_eq!(
            roles,
            vec![
                Role::Follower,
                Role::Follower,
                Role::Antagonist,
                Role::Leader
            ]
        );
        let none = assign_roles_with_readings(&fit, &[true; 4], &[false; 4], 1);
        assert_eq!(none, vec![Role::Follower; 4]);
    }
}
