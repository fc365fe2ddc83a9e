//! The hunt in one process: the lock-step loop of docs/ARCHITECTURE.md with function calls
//! instead of messages. Every robot decides from the same tick's snapshot; the world then
//! applies all commands in slot order. Also [`eval`]: many seeded hunts over the cores, and
//! [`compare`]: every strategy × planner on the same seeds.

pub mod compare;
pub mod eval;

use crate::config::{Config, ConfigError};
use crate::robot::{Robot, RobotCommand};
use crate::world::{HuntSummary, World, WorldError, WorldTick};

/// Why a hunt could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    World(#[from] WorldError),
}

/// One tick as [`Hunt::step_observed`] shows it: the world before the moves, the tick the
/// robots acted on, and their commands.
#[derive(Clone, Copy)]
pub struct TickView<'a> {
    pub world: &'a World,
    pub tick: &'a WorldTick,
    pub commands: &'a [RobotCommand],
}

/// A hunt in progress: the world and every robot's brain.
pub struct Hunt {
    world: World,
    robots: Vec<Robot>,
    last: Vec<RobotCommand>,
}

impl Hunt {
    /// Validate `cfg` and set up the hunt of run `seed`.
    pub fn new(cfg: &Config, seed: u64) -> Result<Hunt, SimError> {
        cfg.validate()?;
        let world = World::new(cfg, seed)?;
        let robots = (0..cfg.hunters)
            .map(|i| Robot::new(cfg, seed, i, 0))
            .collect();
        Ok(Hunt {
            world,
            robots,
            last: Vec::new(),
        })
    }

    /// The world (read-only).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The robots' commands of the last tick.
    pub fn last_commands(&self) -> &[RobotCommand] {
        &self.last
    }

    /// Run one tick; returns false once the hunt is over.
    pub fn step(&mut self) -> bool {
        self.step_observed(&mut |_| {})
    }

    /// Run one tick like [`Hunt::step`], and show `observe` the tick the robots acted on with
    /// their commands, before the world applies them (the recorder's hook; it changes nothing).
    pub fn step_observed(&mut self, observe: &mut dyn FnMut(TickView<'_>)) -> bool {
        if self.world.is_done() {
            return false;
        }
        // Snapshot first: every robot reads the same tick, nobody sees a move of this tick.
        let tick = self.world.observe();
        let oracle = self.world.oracle_target();
        let map = self.world.map();
        self.last = self
            .robots
            .iter_mut()
            .map(|r| {
                let o = r.wants_oracle().then_some(oracle);
                r.act(&tick, map, o)
            })
            .collect();
        observe(TickView {
            world: &self.world,
            tick: &tick,
            commands: &self.last,
        });
        let cmds: Vec<_> = self.last.iter().map(|c| Some(c.velocity)).collect();
        self.world.step(&cmds);
        !self.world.is_done()
    }

    /// Run to the end and return the summary.
    pub fn run(mut self) -> HuntSummary {
        while self.step() {}
        self.world.summary()
    }
}

/// Run one hunt to the end.
pub fn run_hunt(cfg: &Config, seed: u64) -> Result<HuntSummary, SimError> {
    Ok(Hunt::new(cfg, seed)?.run())
}
