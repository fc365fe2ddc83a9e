//! Strategies: what a robot knows (its pose, its fitness, the others' states) in, its role
//! and desired position Dp out — all through the one [`Strategy`] interface.
//!
//! A robot owns its strategy instance (with its memory) and its random stream; it decides
//! from the snapshot of one tick ([`SwarmView`]), never from another robot's move of the same
//! tick. Nothing in a `SwarmView` reveals the target, except the explicitly named
//! [`OracleTarget`] that the loop fills in only for a strategy whose
//! [`Strategy::wants_oracle`] is true (the `greedy-oracle` reference).
//!
//! A strategy decides once per iteration ([`Strategy::decide`]); one that tracks a target
//! moving every tick may also revise its Dp on the other ticks ([`Strategy::track`]). A peer
//! whose fitness slot is [`crate::world::sensing::NO_READING`] has no reading this tick;
//! strategies leave it out of whatever needs a reading ([`SwarmView::has_reading`]).

pub mod encircle;
pub mod hfc;
pub mod oracle;
pub mod random;
pub mod ring;
pub mod trilaterate;

use crate::config::{Config, StrategyKind};
use crate::hfc::Role;
use crate::seeding::SimRng;
use crate::world::map::Map;
use crate::world::{OracleTarget, Slot};
use glam::Vec2;

/// What a robot knows when it decides.
#[derive(Debug, Clone, Copy)]
pub struct SwarmView<'a> {
    /// The deciding robot's slot index.
    pub me: usize,
    /// The HFC iteration being started (from 1).
    pub iteration: u32,
    /// The world's tick counter of the snapshot (from 0).
    pub tick: u64,
    /// Every robot's published state at this tick (its own included).
    pub peers: &'a [Slot],
    /// The static map.
    pub map: &'a Map,
    /// The target, for the reference oracle only; `None` for every other strategy.
    pub oracle: Option<OracleTarget>,
}

impl SwarmView<'_> {
    /// The deciding robot's own slot.
    pub fn own(&self) -> &Slot {
        &self.peers[self.me]
    }

    /// Whether slot `i` is alive and has a reading this tick.
    pub fn has_reading(&self, i: usize) -> bool {
        self.peers[i].alive && crate::world::sensing::is_reading(self.peers[i].fitness)
    }
}

/// A strategy's output for one iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub role: Role,
    /// The desired position Dp (already corrected to an accessible point).
    pub dp: Vec2,
}

/// Turns what a robot knows into its role and desired position, once per iteration.
pub trait Strategy: Send {
    /// Decide for the robot `view.me`.
    fn decide(&mut self, view: &SwarmView<'_>, rng: &mut SimRng) -> Decision;
    /// On a tick that is not an iteration's first: a revised decision, or None to keep the
    /// iteration's Dp (the default: the paper decides once per iteration).
    fn track(&mut self, _view: &SwarmView<'_>, _rng: &mut SimRng) -> Option<Decision> {
        None
    }
    /// Whether this strategy is the reference that may know the target.
    fn wants_oracle(&self) -> bool {
        false
    }
}

/// A fresh strategy instance of the configured kind, for one robot.
pub fn make_strategy(cfg: &Config) -> Box<dyn Strategy> {
    match cfg.strategy {
        StrategyKind::Hfc => Box::new(hfc::Hfc::new(cfg, hfc::AntagonistRule::Configured)),
        StrategyKind::HfcRing => Box::new(ring::HfcRing::new(cfg)),
        StrategyKind::HfcTrilaterate => Box::new(trilaterate::HfcTrilaterate::new(cfg)),
        StrategyKind::HfcEncircle => Box::new(encircle::HfcEncircle::new(cfg)),
        StrategyKind::GreedyOracle => Box::new(oracle::GreedyOracle::new(cfg)),
        StrategyKind::Random => Box::new(random::RandomSearch::new(cfg)),
    }
}

/// Evenly spaced slots on a ring of `radius` around `center` for `members` (slot indices),
/// in the circular order of their bearings from the centre, so that paths do not cross; the
/// first member (by bearing) keeps its own bearing. Returns (member, slot) pairs.
pub fn ring_slots(
    center: Vec2,
    radius: f32,
    members: &[usize],
    peers: &[Slot],
) -> Vec<(usize, Vec2)> {
    if members.is_empty() {
        return Vec::new();
    }
    let mut by_angle: Vec<(f32, usize)> = members
        .iter()
        .map(|&m| {
            let d = peers[m].pose - center;
            (d.y.atan2(d.x), m)
        })
        .collect();
    by_angle.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let base = by_angle[0].0;
    let n = by_angle.len() as f32;
    by_angle
        .iter()
        .enumerate()
        .map(|(k, &(_, m))| {
            let a = base + std::f32::consts::TAU * k as f32 / n;
            (m, center + Vec2::new(a.cos(), a.sin()) * radius)
        })
        .collect()
}
