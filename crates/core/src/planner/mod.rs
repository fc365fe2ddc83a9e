//! Planners: drive a robot from its pose toward its desired position Dp, tick by tick, at
//! bounded speed, without touching obstacles or other robots — local observation in,
//! velocity out, through the one [`Planner`] trait.
//!
//! A planner sees what a real robot would: its own pose and velocity, Dp, the static map it
//! was given, and the other robots' bodies as published at this tick (the snapshot). It never
//! sees the target. The world still resolves contacts: a commanded move that would penetrate
//! stops at contact and counts as a collision.

pub mod apf;
pub mod maddpg;
pub mod straight;

use crate::config::{Config, PlannerKind};
use crate::world::map::Map;
use glam::Vec2;

/// What a planner knows at one tick.
#[derive(Debug, Clone, Copy)]
pub struct PlannerInput<'a> {
    /// The robot's accepted pose.
    pub pose: Vec2,
    /// The velocity it commanded at the previous tick.
    pub velocity: Vec2,
    /// Its desired position for this iteration.
    pub dp: Vec2,
    /// Every robot's body centre at this tick (its own included; lost robots' bodies too).
    pub bodies: &'a [Vec2],
    /// The static map.
    pub map: &'a Map,
    /// Robot body radius.
    pub radius: f32,
    /// Speed limit, m/s.
    pub max_speed: f32,
    /// Tick length, s.
    pub dt: f32,
    /// Whether this is the first tick toward a new Dp.
    pub new_goal: bool,
}

/// What a learned planner observed and chose at its last [`Planner::velocity`] call: the
/// robot's half of a training transition.
#[derive(Debug, Clone, Copy)]
pub struct Experience<'a> {
    /// The observation the action was computed from.
    pub obs: &'a [f32],
    /// The action that became the velocity: the actor's, plus the exploration noise when
    /// there is any ([`Planner::set_exploration`]).
    pub action: [f32; 2],
}

/// Turns a local observation into a velocity command, once per tick.
pub trait Planner: Send {
    /// The velocity to command this tick (m/s; the world clamps it to the speed limit).
    fn velocity(&mut self, input: &PlannerInput<'_>) -> Vec2;

    /// The last observation and action, for planners that learn (`None` otherwise).
    fn experience(&self) -> Option<Experience<'_>> {
        None
    }

    /// The layer sizes of the actor this planner runs (`None` for planners without one).
    fn actor_sizes(&self) -> Option<Vec<usize>> {
        None
    }

    /// Replaces the actor's weights; false (nothing changed) if this planner has no actor
    /// or `actor` does not fit its observation.
    fn swap_actor(&mut self, _actor: crate::maddpg::Actor) -> bool {
        false
    }

    /// Exploration noise to add to the actor's action from the next [`Planner::velocity`]
    /// call on, until replaced (`None`: the actor's action as it is). Only a robot that trains
    /// online sets it (`maddpg::exploration`); planners without an actor ignore it.
    fn set_exploration(&mut self, _noise: Option<[f32; 2]>) {}
}

/// A fresh planner of the configured kind, for one robot.
pub fn make_planner(cfg: &Config) -> Box<dyn Planner> {
    match cfg.planner {
        PlannerKind::Straight => Box::new(straight::Straight),
        PlannerKind::Apf => Box::new(apf::Apf::new(&cfg.apf)),
        PlannerKind::Maddpg => Box::new(maddpg::MaddpgPlanner::from_config(cfg)),
    }
}

/// The displacement that moves along `want` as far as it is free, then slides the rest along
/// the surface it met (one slide), using the bodies as the planner sees them.
pub fn slide_move(input: &PlannerInput<'_>, want: Vec2) -> Vec2 {
    // The slide's three sweeps all stay within |want| of the pose (the second starts where
    // the first stopped, t·|want| away, and moves at most the (1 − t)·|want| left; the check
    // is no longer than the two), so each of them only ever looks at the bodies within
    // |want| + 2 radii (+ its skin and gap) of the pose. Those within twice |want| + 2 radii
    // (+ slack), gathered once in slot order, hold every robot each sweep would have picked
    // itself, in the same order: the sweeps' answers are unchanged, bit for bit.
    thread_local! {
        static NEAR: std::cell::RefCell<Vec<Vec2>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    let reach = 2.0 * want.length() + 2.0 * input.radius + SLIDE_SLACK;
    crate::world::map::with_scratch(&NEAR, |near| {
        crate::world::map::gather_within(input.bodies, input.pose, reach, near);
        slide_among(input, want, near)
    })
}

/// Slack of [`slide_move`]'s gathering, metres: above a sweep's skin and gap (about 10⁻³ m)
/// and f32 rounding, far below a body's size.
pub(crate) const SLIDE_SLACK: f32 = 0.01;

/// [`slide_move`] against the bodies `near` instead of `input.bodies`.
fn slide_among(input: &PlannerInput<'_>, want: Vec2, near: &[Vec2]) -> Vec2 {
    let first = input.map.sweep_disc(input.pose, want, input.radius, near);
    if first.contact.is_none() {
        return want;
    }
    let done = first.end - input.pose;
    let rest = want - done;
    let n = first.normal;
    let into = rest.dot(n);
    let tangent = if into < 0.0 { rest - n * into } else { rest };
    let second = input.map.sweep_disc(first.end, tangent, input.radius, near);
    let total = second.end - input.pose;
    // The world moves along one straight segment: make sure that segment is free too.
    let check = input.map.sweep_disc(input.pose, total, input.radius, near);
    check.end - input.pose
}

/// The straight step toward Dp that a tick allows.
pub fn step_toward(input: &PlannerInput<'_>, goal: Vec2) -> Vec2 {
    (goal - input.pose).clamp_length_max(input.max_speed * input.dt)
}
