//! The world: map, target, sensing, capture and the physics of one lock-step tick.
//!
//! [`World`] is a pure state machine. Each tick it offers a [`WorldTick`] (per robot slot: the
//! accepted pose, the sensed fitness, alive flag and generation), takes one velocity command
//! per slot, moves the robots in slot order (each move stops at contact, counted as a
//! collision), senses, hashes every position, and tests capture. At the start of each
//! iteration the target moves once. The in-process simulator and the world process both drive
//! exactly this code.
//!
//! Invariants: the world is the only owner and writer of the target, and nothing in a
//! `WorldTick` reveals it; no accepted pose ever overlaps an obstacle, a wall or another robot.

pub mod capture;
pub mod evade;
pub mod grid;
pub mod hash;
pub mod map;
pub mod mapgen;
pub mod obstacle_index;
pub mod sensing;
pub mod target;

use crate::config::{Config, TargetBehaviour};
use crate::seeding::{Owner, RngState, SimRng, owner_rng};
use glam::Vec2;
use hash::TrajectoryHash;
use map::{Contact, Map};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Why a world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// A map file could not be read or parsed, or holds a bad obstacle.
    #[error("map file {path}: {message}")]
    MapFile { path: PathBuf, message: String },
    /// The configuration describes a world in which no hunt can run.
    #[error("impossible world: {0}")]
    Impossible(String),
}

/// What the world says about one robot slot at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Slot {
    /// The accepted pose (centre of the robot's disc).
    pub pose: Vec2,
    /// The sensed fitness φ(R, T) at that pose.
    pub fitness: f32,
    /// Whether the robot takes part (a lost robot's body stays as an obstacle).
    pub alive: bool,
    /// The generation whose commands the world accepts for this slot.
    pub generation: u32,
}

/// Everything a robot may know at tick t, published by the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldTick {
    /// HFC iteration, from 1.
    pub iteration: u32,
    /// Global tick counter, from 0.
    pub tick: u64,
    /// Tick within the iteration, 0 at the iteration's first tick (the target just moved).
    pub tick_in_iteration: u32,
    pub slots: Vec<Slot>,
    /// The hunt ended in capture.
    pub captured: bool,
    /// The hunt is over (capture or iteration limit).
    pub done: bool,
}

/// Collisions counted over a hunt: moves that stopped at contact.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Collisions {
    pub obstacle: u64,
    pub robot: u64,
}

/// The result of a hunt, as `swarm sim --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HuntSummary {
    pub seed: u64,
    pub hunters: usize,
    pub scenario: String,
    pub strategy: String,
    pub planner: String,
    pub captured: bool,
    pub capture_iteration: Option<u32>,
    pub iterations: u32,
    pub ticks: u64,
    pub collisions: Collisions,
    pub path_length: Vec<f32>,
    pub capture_position: Option<[f32; 2]>,
    pub trajectory_hash: String,
}

/// The target's position, handed out only through this explicitly named type to the one
/// reference strategy allowed to know it (`greedy-oracle`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleTarget(Vec2);

impl OracleTarget {
    /// Wrap a target position received over the oracle service, for the reference strategy.
    pub fn for_reference_strategy(position: Vec2) -> OracleTarget {
        OracleTarget(position)
    }

    /// The true target position. Only the `greedy-oracle` reference strategy may call this.
    pub fn reveal(&self) -> Vec2 {
        self.0
    }
}

/// The world's resumable state: what a restarted world process continues from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub iteration: u32,
    pub tick: u64,
    pub tick_in_iteration: u32,
    pub target: Vec2,
    pub poses: Vec<Vec2>,
    pub fitness: Vec<f32>,
    pub alive: Vec<bool>,
    pub generations: Vec<u32>,
    pub target_rng: RngState,
    pub sensing_rng: RngState,
    pub collisions: Collisions,
    pub path_length: Vec<f32>,
    pub hash: TrajectoryHash,
    pub capture: Option<(u32, Vec2)>,
    pub done: bool,
    /// The evading target's heading (0 for a walking target).
    #[serde(default)]
    pub evader_heading: f32,
}

/// The world state machine.
#[derive(Debug, Clone)]
pub struct World {
    cfg: Config,
    seed: u64,
    map: Map,
    target: Vec2,
    target_rng: SimRng,
    sensing_rng: SimRng,
    evader: evade::Evader,
    failures: sensing::FailureSchedule,
    poses: Vec<Vec2>,
    fitness: Vec<f32>,
    alive: Vec<bool>,
    generations: Vec<u32>,
    iteration: u32,
    tick: u64,
    tick_in_iteration: u32,
    collisions: Collisions,
    path_length: Vec<f32>,
    hash: TrajectoryHash,
    capture: Option<(u32, Vec2)>,
    done: bool,
}

impl World {
    /// Build the world of `cfg` (already validated) for run `seed`, and start iteration 1
    /// (the target makes its first move).
    pub fn new(cfg: &Config, seed: u64) -> Result<World, WorldError> {
        let mut map_rng = owner_rng(seed, Owner::Map);
        let mut scenario_rng = owner_rng(seed, Owner::Scenario);
        let layout = mapgen::build_layout(cfg, &mut map_rng, &mut scenario_rng)?;
        let n = cfg.hunters;
        let mut world = World {
            cfg: cfg.clone(),
            seed,
            map: layout.map,
            target: layout.target,
            target_rng: owner_rng(seed, Owner::Target),
            sensing_rng: owner_rng(seed, Owner::Sensing),
            evader: evade::Evader::default(),
            failures: sensing::FailureSchedule::draw(
                &cfg.sensing,
                n,
                &mut owner_rng(seed, Owner::Faults),
            ),
            poses: layout.hunters,
            fitness: vec![0.0; n],
            alive: vec![true; n],
            generations: vec![0; n],
            iteration: 0,
            tick: 0,
            tick_in_iteration: 0,
            collisions: Collisions::default(),
            path_length: vec![0.0; n],
            hash: TrajectoryHash::default(),
            capture: None,
            done: false,
        };
        world.hash_positions();
        world.begin_iteration();
        Ok(world)
    }

    /// The static map (robots receive it once; it never changes).
    pub fn map(&self) -> &Map {
        &self.map
    }

    /// The configuration the world runs.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The target's position, for the world's own consumers (recorder, trainer). Never put
    /// it in anything a robot reads.
    pub fn target_position(&self) -> Vec2 {
        self.target
    }

    /// The target for the `greedy-oracle` reference strategy, through its named path.
    pub fn oracle_target(&self) -> OracleTarget {
        OracleTarget(self.target)
    }

    /// Whether the hunt is over.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The accepted robot poses, in slot order.
    pub fn poses(&self) -> &[Vec2] {
        &self.poses
    }

    /// The tick robots act on now.
    pub fn observe(&self) -> WorldTick {
        WorldTick {
            iteration: self.iteration,
            tick: self.tick,
            tick_in_iteration: self.tick_in_iteration,
            slots: (0..self.poses.len())
                .map(|i| Slot {
                    pose: self.poses[i],
                    fitness: self.fitness[i],
                    alive: self.alive[i],
                    generation: self.generations[i],
                })
                .collect(),
            captured: self.capture.is_some(),
            done: self.done,
        }
    }

    /// Mark slot `id` alive or lost (a lost body stays where it stopped, as an obstacle).
    pub fn set_alive(&mut self, id: usize, alive: bool) {
        if let Some(a) = self.alive.get_mut(id) {
            *a = alive;
        }
    }

    /// Register `generation` as the one whose commands slot `id` accepts.
    pub fn set_generation(&mut self, id: usize, generation: u32) {
        if let Some(g) = self.generations.get_mut(id) {
            *g = generation;
        }
    }

    /// Apply one tick: `commands[i]` is slot i's velocity (None: the robot sent nothing and
    /// stays). Moves are applied in slot order against the poses as they stand, so contacts
    /// resolve deterministically. Does nothing once the hunt is over.
    pub fn step(&mut self, commands: &[Option<Vec2>]) {
        if self.done {
            return;
        }
        let w = self.cfg.world.clone();
        let max_step = w.max_speed * w.tick_dt;
        for i in 0..self.poses.len() {
            let Some(v) = commands.get(i).copied().flatten() else {
                continue;
            };
            if !self.alive[i] || !v.is_finite() {
                continue;
            }
            let delta = (v * w.tick_dt).clamp_length_max(max_step);
            let from = self.poses[i];
            let sweep = self
                .map
                .sweep_disc(from, delta, w.robot_radius, &self.poses);
            match sweep.contact {
                Some(Contact::Obstacle) => self.collisions.obstacle += 1,
                Some(Contact::Robot) => self.collisions.robot += 1,
                None => {}
            }
            self.path_length[i] += (sweep.end - from).length();
            self.poses[i] = sweep.end;
        }
        if self.cfg.target.behaviour == TargetBehaviour::Evade {
            self.evade();
        }
        self.tick += 1;
        self.tick_in_iteration += 1;
        self.sense_all();
        self.hash_positions();
        self.check_capture();
        if self.done {
            return;
        }
        if self.tick_in_iteration >= w.ticks_per_iteration {
            if self.iteration >= w.max_iterations {
                self.done = true;
            } else {
                self.begin_iteration();
            }
        }
    }

    /// The hunt's result so far.
    pub fn summary(&self) -> HuntSummary {
        HuntSummary {
            seed: self.seed,
            hunters: self.poses.len(),
            scenario: self.cfg.scenario.name().into(),
            strategy: self.cfg.strategy.name().into(),
            planner: self.cfg.planner.name().into(),
            captured: self.capture.is_some(),
            capture_iteration: self.capture.map(|c| c.0),
            iterations: self.iteration,
            ticks: self.tick,
            collisions: self.collisions,
            path_length: self.path_length.clone(),
            capture_position: self.capture.map(|c| c.1.to_array()),
            trajectory_hash: self.hash.hex(),
        }
    }

    /// Everything needed to resume this world exactly.
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            iteration: self.iteration,
            tick: self.tick,
            tick_in_iteration: self.tick_in_iteration,
            target: self.target,
            poses: self.poses.clone(),
            fitness: self.fitness.clone(),
            alive: self.alive.clone(),
            generations: self.generations.clone(),
            target_rng: RngState::capture(&self.target_rng),
            sensing_rng: RngState::capture(&self.sensing_rng),
            collisions: self.collisions,
            path_length: self.path_length.clone(),
            hash: self.hash,
            capture: self.capture,
            done: self.done,
            evader_heading: self.evader.heading(),
        }
    }

    /// Rebuild the world of `cfg` and `seed` (the map is re-derived from the seed) and
    /// continue from `snap`. Fails when the snapshot does not fit the configuration.
    pub fn restore(cfg: &Config, seed: u64, snap: &WorldSnapshot) -> Result<World, WorldError> {
        let mut world = World::new(cfg, seed)?;
        let n = world.poses.len();
        let lens = [
            snap.poses.len(),
            snap.fitness.len(),
            snap.alive.len(),
            snap.generations.len(),
            snap.path_length.len(),
        ];
        if lens.iter().any(|l| *l != n) {
            return Err(WorldError::Impossible(format!(
                "snapshot has {} robot slots, the configuration {n}",
                snap.poses.len()
            )));
        }
        world.iteration = snap.iteration;
        world.tick = snap.tick;
        world.tick_in_iteration = snap.tick_in_iteration;
        world.target = snap.target;
        world.poses = snap.poses.clone();
        world.fitness = snap.fitness.clone();
        world.alive = snap.alive.clone();
        world.generations = snap.generations.clone();
        world.target_rng = snap.target_rng.restore();
        world.sensing_rng = snap.sensing_rng.restore();
        world.collisions = snap.collisions;
        world.path_length = snap.path_length.clone();
        world.hash = snap.hash;
        world.capture = snap.capture;
        world.done = snap.done;
        world.evader = evade::Evader::with_heading(snap.evader_heading);
        Ok(world)
    }

    fn begin_iteration(&mut self) {
        self.iteration += 1;
        self.tick_in_iteration = 0;
        if self.cfg.target.behaviour == TargetBehaviour::Walk {
            let hunters = self.alive_hunters();
            self.target = target::step_target(
                self.target,
                &self.map,
                &self.cfg.target,
                &hunters,
                &mut self.target_rng,
            );
        }
        self.sense_all();
        self.check_capture();
    }

    /// The evading target's move of this tick, after the hunters' ([`evade`]).
    fn evade(&mut self) {
        let hunters = self.alive_hunters();
        let w = &self.cfg.world;
        let input = evade::EvadeInput {
            map: &self.map,
            hunters: &hunters,
            robot_radius: w.robot_radius,
            max_speed: w.max_speed,
            dt: w.tick_dt,
        };
        self.target = self
            .evader
            .step(self.target, &self.cfg.target, &input, &mut self.target_rng);
    }

    fn alive_hunters(&self) -> Vec<Vec2> {
        self.poses
            .iter()
            .zip(&self.alive)
            .filter_map(|(p, a)| a.then_some(*p))
            .collect()
    }

    fn sense_all(&mut self) {
        for i in 0..self.poses.len() {
            self.fitness[i] = sensing::sense(
                &self.cfg.sensing,
                self.poses[i],
                self.target,
                &mut self.sensing_rng,
            );
            if self.failures.has_failed(i, self.iteration) {
                self.fitness[i] = sensing::NO_READING;
            }
        }
    }

    fn hash_positions(&mut self) {
        self.hash.push(self.target);
        for p in &self.poses {
            self.hash.push(*p);
        }
    }

    fn check_capture(&mut self) {
        if self.capture.is_some() {
            return;
        }
        let hunters: Vec<Vec2> = self
            .poses
            .iter()
            .zip(&self.alive)
            .filter_map(|(p, a)| a.then_some(*p))
            .collect();
        if capture::is_captured(self.target, &hunters, &self.cfg.capture) {
            self.capture = Some((self.iteration, self.target));
            self.done = true;
        }
    }
}
