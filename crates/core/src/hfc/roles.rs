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

/// One robot's entry of [`assign_roles_with_readings`] and the leader's slot, without
/// building every robot's role: `role_of(fitness, alive, reading, antagonists, me)` is
/// `(roles[me], roles.iter().position(|r| *r == Role::Leader))` of that function, for the
/// same inputs. One pass to elect the leader and one to rank `me` among the rest (the
/// antagonists are the first `antagonists` of the rest in the order the sort of
/// [`assign_roles`] uses: fitness ascending, ties to the higher id, which orders every pair),
/// so a robot's decision costs O(n) instead of a sort of all n and six buffers — each of the
/// n robots decides every iteration (BENCHMARKS.md, "In-process cost per robot-tick").
pub fn role_of(
    fitness: &dyn Fn(usize) -> f32,
    alive: &dyn Fn(usize) -> bool,
    reading: &dyn Fn(usize) -> bool,
    n: usize,
    antagonists: usize,
    me: usize,
) -> (Role, Option<usize>) {
    let sensing = |i: usize| alive(i) && reading(i);
    // `elect_leader` over the sensing robots, the same comparisons in the same order.
    let mut leader: Option<usize> = None;
    for i in 0..n {
        if !sensing(i) {
            continue;
        }
        match leader {
            Some(b) if fitness(i) <= fitness(b) => {}
            _ => leader = Some(i),
        }
    }
    if me >= n {
        return (Role::None, leader);
    }
    if !sensing(me) {
        let role = if alive(me) {
            Role::Follower
        } else {
            Role::None
        };
        return (role, leader);
    }
    let Some(l) = leader else {
        // Unreachable (`me` senses, so someone leads); `assign_roles` would say Follower.
        return (Role::Follower, None);
    };
    if l == me {
        return (Role::Leader, leader);
    }
    let mine = fitness(me);
    let ahead = (0..n)
        .filter(|&j| j != me && j != l && sensing(j))
        .filter(|&j| match fitness(j).total_cmp(&mine) {
            std::cmp::Ordering::Less => true,
            std::cmp::Ordering::Equal => j > me,
            std::cmp::Ordering::Greater => false,
        })
        .count();
    let role = if ahead < antagonists {
        Role::Antagonist
    } else {
        Role::Follower
    };
    (role, leader)
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// `role_of` is `assign_roles_with_readings`'s entry and leader for every slot:
        /// fitness values with many ties, NaN and no-reading slots, dead slots.
        #[test]
        fn role_of_is_every_slots_entry_of_the_full_assignment(
            robots in proptest::collection::vec((0u8..6, proptest::prelude::any::<bool>(), 0u8..8), 0..24),
            antagonists in 0usize..30,
        ) {
            let fitness: Vec<f32> = robots
                .iter()
                .map(|&(f, _, _)| match f {
                    5 => f32::NAN,
                    4 => -0.0,
                    f => -(f as f32),
                })
                .collect();
            let alive: Vec<bool> = robots.iter().map(|&(_, a, _)| a).collect();
            let reading: Vec<bool> = robots.iter().map(|&(_, _, r)| r != 0).collect();
            let n = robots.len();
            let all = assign_roles_with_readings(&fitness, &alive, &reading, antagonists);
            let leader = all.iter().position(|r| *r == Role::Leader);
            for me in 0..n + 1 {
                let got = role_of(&|i| fitness[i], &|i| alive[i], &|i| reading[i], n, antagonists, me);
                let want = (all.get(me).copied().unwrap_or(Role::None), leader);
                proptest::prop_assert_eq!(got, want, "slot {}", me);
            }
        }
    }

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
