//! A robot's decision state machine: its strategy, its planner, its own random stream, its
//! role and desired position. From one [`WorldTick`] it computes its command; at an
//! iteration's first tick (or the first tick it sees after a start) it re-runs the strategy,
//! and on the other ticks lets a tracking strategy revise its Dp ([`Strategy::track`]).
//!
//! The same `Robot` runs inside the in-process simulator and inside a robot process, so both
//! produce the same floats for the same ticks.

use crate::config::Config;
use crate::hfc::Role;
use crate::planner::{Planner, PlannerInput, make_planner};
use crate::seeding::{Owner, SimRng, owner_rng};
use crate::strategy::{Strategy, SwarmView, make_strategy};
use crate::world::map::Map;
use crate::world::{OracleTarget, WorldTick};
use glam::Vec2;

/// What a robot publishes for a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotCommand {
    /// Commanded velocity, m/s.
    pub velocity: Vec2,
    /// Current desired position.
    pub dp: Vec2,
    /// Current role.
    pub role: Role,
}

/// One robot's brain.
pub struct Robot {
    id: usize,
    generation: u32,
    cfg: Config,
    strategy: Box<dyn Strategy>,
    planner: Box<dyn Planner>,
    rng: SimRng,
    dp: Option<Vec2>,
    role: Role,
    velocity: Vec2,
    iteration: u32,
    /// Every slot's pose of the tick being acted on (kept to spare an allocation a tick).
    bodies: Vec<Vec2>,
}

impl Robot {
    /// Robot `id` in its `generation`-th start, for run `seed`.
    pub fn new(cfg: &Config, seed: u64, id: usize, generation: u32) -> Robot {
        Robot {
            id,
            generation,
            cfg: cfg.clone(),
            strategy: make_strategy(cfg),
            planner: make_planner(cfg),
            rng: owner_rng(
                seed,
                Owner::Robot {
                    id: id as u32,
                    generation,
                },
            ),
            dp: None,
            role: Role::None,
            velocity: Vec2::ZERO,
            iteration: 0,
            bodies: Vec::with_capacity(cfg.hunters),
        }
    }

    /// The slot this robot drives.
    pub fn id(&self) -> usize {
        self.id
    }

    /// This start's generation.
    pub fn generation(&self) -> u32 {
        self.generation
    }

    /// Whether this robot's strategy is the reference that may know the target.
    pub fn wants_oracle(&self) -> bool {
        self.strategy.wants_oracle()
    }

    /// The planner (the trainer's transitions read its [`Planner::experience`]).
    pub fn planner(&self) -> &dyn Planner {
        self.planner.as_ref()
    }

    /// The planner, to swap its actor's weights between iterations.
    pub fn planner_mut(&mut self) -> &mut dyn Planner {
        self.planner.as_mut()
    }

    /// Replace the planner (e.g. after new policy weights arrived, between iterations).
    pub fn set_planner(&mut self, planner: Box<dyn Planner>) {
        self.planner = planner;
    }

    /// The command for `tick`. `oracle` must be `None` unless [`Robot::wants_oracle`].
    pub fn act(
        &mut self,
        tick: &WorldTick,
        map: &Map,
        oracle: Option<OracleTarget>,
    ) -> RobotCommand {
        let Some(own) = tick.slots.get(self.id) else {
            return self.idle();
        };
        let pose = own.pose;
        let new_goal =
            self.dp.is_none() || tick.tick_in_iteration == 0 || tick.iteration != self.iteration;
        let view = SwarmView {
            me: self.id,
            iteration: tick.iteration,
            tick: tick.tick,
            peers: &tick.slots,
            map,
            oracle: if self.strategy.wants_oracle() {
                oracle
            } else {
                None
            },
        };
        let decision = if new_goal {
            self.iteration = tick.iteration;
            Some(self.strategy.decide(&view, &mut self.rng))
        } else {
            self.strategy.track(&view, &mut self.rng)
        };
        if let Some(d) = decision {
            self.dp = Some(d.dp);
            self.role = d.role;
        }
        let dp = self.dp.unwrap_or(pose);
        self.bodies.clear();
        self.bodies.extend(tick.slots.iter().map(|s| s.pose));
        let w = &self.cfg.world;
        let input = PlannerInput {
            pose,
            velocity: self.velocity,
            dp,
            bodies: &self.bodies,
            map,
            radius: w.robot_radius,
            max_speed: w.max_speed,
            dt: w.tick_dt,
            new_goal,
        };
        let v = self.planner.velocity(&input);
        self.velocity = if v.is_finite() { v } else { Vec2::ZERO };
        RobotCommand {
            velocity: self.velocity,
            dp,
            role: self.role,
        }
    }

    fn idle(&self) -> RobotCommand {
        RobotCommand {
            velocity: Vec2::ZERO,
            dp: self.dp.unwrap_or(Vec2::ZERO),
            role: Role::None,
        }
    }
}
