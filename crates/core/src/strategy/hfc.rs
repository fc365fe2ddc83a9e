//! `hfc`: the paper as read. Roles by fitness every iteration; the leader probes
//! ([`crate::hfc::leader`]); antagonists search by eqs (1)–(4); followers summon (eq 6) or
//! prey (eq 7) depending on Dconv (eq 5); followers' and the leader's Dp are corrected.
//!
//! Without a reading (a dropped or failed sensor) a robot cannot lead or search: it follows
//! the leader ([`assign_roles_with_readings`]) and keeps its last own reading for the next
//! climb; when no robot has one, every robot holds its last Dp.

use super::{Decision, Strategy, SwarmView};
use crate::config::Config;
use crate::hfc::antagonist::{AntagonistSearch, SearchParams};
use crate::hfc::follower::{self, StepVectors};
use crate::hfc::leader::LeaderProbe;
use crate::hfc::roles::role_of;
use crate::hfc::{Role, assign_roles_with_readings, correct_desired_position};
use crate::seeding::SimRng;
use glam::Vec2;
use rand::Rng;

/// How many antagonists the pack has.
#[derive(Debug, Clone, Copy)]
pub enum AntagonistRule {
    /// From the config: `hfc.antagonists`, else λ's interval.
    Configured,
    /// Exactly this many (fewer when fewer robots are alive).
    Fixed(usize),
}

/// The paper's HFC, with one robot's memory.
#[derive(Debug, Clone)]
pub struct Hfc {
    cfg: Config,
    rule: AntagonistRule,
    steps: StepVectors,
    dconv: f32,
    probe: LeaderProbe,
    search: AntagonistSearch,
    /// Own pose and fitness at the previous decision with a reading.
    last: Option<(Vec2, f32)>,
    /// The previous decision's Dp (held when no robot has a reading).
    last_dp: Option<Vec2>,
}

impl Hfc {
    /// A fresh HFC brain for one robot.
    pub fn new(cfg: &Config, rule: AntagonistRule) -> Hfc {
        let w = &cfg.world;
        Hfc {
            cfg: cfg.clone(),
            rule,
            steps: follower::step_vectors(w.width, w.height, cfg.hfc.step_factor),
            dconv: follower::convergence_distance(w.width, w.height, cfg.hfc.sigma),
            probe: LeaderProbe::default(),
            search: AntagonistSearch::default(),
            last: None,
            last_dp: None,
        }
    }

    /// The roles of every slot for this view.
    pub fn roles(&self, view: &SwarmView<'_>) -> Vec<Role> {
        let fitness: Vec<f32> = view.peers.iter().map(|s| s.fitness).collect();
        let alive: Vec<bool> = view.peers.iter().map(|s| s.alive).collect();
        let reading: Vec<bool> = (0..view.peers.len()).map(|i| view.has_reading(i)).collect();
        let n_sensing = reading.iter().filter(|r| **r).count();
        let na = match self.rule {
            AntagonistRule::Configured => self.cfg.antagonist_count(n_sensing),
            AntagonistRule::Fixed(k) => k.min(n_sensing.saturating_sub(1)),
        };
        assign_roles_with_readings(&fitness, &alive, &reading, na)
    }

    /// This robot's role in [`Hfc::roles`] and the leader's slot, without the roles of the
    /// others ([`role_of`]: O(n), nothing allocated).
    pub fn role_and_leader(&self, view: &SwarmView<'_>) -> (Role, Option<usize>) {
        let n = view.peers.len();
        let n_sensing = (0..n).filter(|&i| view.has_reading(i)).count();
        let na = match self.rule {
            AntagonistRule::Configured => self.cfg.antagonist_count(n_sensing),
            AntagonistRule::Fixed(k) => k.min(n_sensing.saturating_sub(1)),
        };
        role_of(
            &|i| view.peers[i].fitness,
            &|i| view.peers[i].alive,
            &|i| view.has_reading(i),
            n,
            na,
            view.me,
        )
    }

    /// The leader's desired position (the probe), corrected.
    pub fn leader_dp(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Vec2 {
        let me = view.own();
        let step = self.steps.beta * self.cfg.hfc.probe_step;
        let dp = self
            .probe
            .next_position(me.pose, me.fitness, self.last, step, rng);
        correct_desired_position(view.map, dp, self.cfg.hfc.clearance)
    }

    /// Algorithm 1 for a follower of the leader at `leader`, corrected.
    pub fn follower_dp(&self, view: &SwarmView<'_>, leader: Vec2, rng: &mut SimRng) -> Vec2 {
        let rf = view.own().pose;
        let h = &self.cfg.hfc;
        let dp = if follower::is_summoning(rf, leader, self.dconv) {
            let [lo, hi] = h.epsilon_range;
            // ε ∈ (lo, hi]: hi minus a draw from [0, hi − lo).
            let mut eps = || hi - rng.random_range(0.0..(hi - lo));
            let e = Vec2::new(eps(), eps());
            follower::summoning_step(rf, leader, self.steps.alpha, e)
        } else {
            let up = follower::tau_upper(h.tau_max, view.iteration, self.cfg.world.max_iterations);
            let tau = Vec2::new(rng.random_range(0.0..=up), rng.random_range(0.0..=up));
            follower::preying_step(rf, leader, self.steps.gamma, tau)
        };
        correct_desired_position(view.map, dp, h.clearance)
    }

    /// Algorithm 2 for an antagonist (candidates are not corrected, only skipped).
    pub fn antagonist_dp(&mut self, view: &SwarmView<'_>, leader: Vec2, rng: &mut SimRng) -> Vec2 {
        let me = view.own();
        let h = &self.cfg.hfc;
        let params = SearchParams {
            beta: self.steps.beta,
            psi: h.psi,
            l1: h.l1,
            l2: h.l2,
            clearance: h.clearance,
            memory: h.stuck_memory,
            stuck_visits: h.stuck_visits,
        };
        self.search
            .next_position(me.pose, me.fitness, leader, view.map, &params, rng)
    }

    /// Remember this iteration's own pose and fitness, and forget the memory of roles left.
    pub fn finish(&mut self, view: &SwarmView<'_>, role: Role) {
        if role != Role::Leader {
            self.probe.reset();
        }
        if role != Role::Antagonist {
            self.search.reset();
        }
        if view.has_reading(view.me) {
            let me = view.own();
            self.last = Some((me.pose, me.fitness));
        }
    }
}

impl Strategy for Hfc {
    fn decide(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Decision {
        let (role, leader) = self.role_and_leader(view);
        let dp = match (role, leader) {
            (Role::Follower, None) => self.last_dp.unwrap_or(view.own().pose),
            (Role::Leader, _) => self.leader_dp(view, rng),
            (Role::Follower, Some(l)) => self.follower_dp(view, view.peers[l].pose, rng),
            (Role::Antagonist, Some(l)) => self.antagonist_dp(view, view.peers[l].pose, rng),
            _ => view.own().pose,
        };
        self.finish(view, role);
        self.last_dp = Some(dp);
        Decision { role, dp }
    }
}
