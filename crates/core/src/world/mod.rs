//! The world: map, target, sensing, capture and the physics of one lock-step tick.
//!
//! [`World`] is a pure state machine. Each tick it offers a [`WorldTick`] (per robot slot: the
//! accepted pose, the sensed fitness, alive flag and generation), takes one velocity command
//! per slot, moves the robots in slot order (each move stops at contact, counted as a
//! collision), senses, hashes every position, and tests capture. At the start of each
//! iteration the target moves once. The in-process simulator and the world process both drive
//! exactly this code.
//!
//! **Several targets** (`target.count` = K): each moves by the same rule with a stream of its
//! own, each is captured by the same rule, a captured target stops where it was caught and is
//! no longer sensed, and the hunt ends when all are captured. A robot senses the fitness of the
//! nearest target still free: the paper's robots sense one scalar intensity and nothing of
//! identity, and the strongest signal is the nearest source's. One target (K = 1) is exactly
//! the single-target world: the same streams, the same hash.
//!
//! Invariants: the world is the only owner and writer of the targets, and nothing in a
//! `WorldTick` reveals them; no accepted pose ever overlaps an obstacle, a wall or another
//! robot.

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
    /// With several targets: the iteration each was captured in (None: still free). Empty
    /// (and not printed) for one target, whose capture is `capture_iteration`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub captures: Vec<Option<u32>>,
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
    /// Targets 1.. of a hunt of several (the fields above are target 0's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_targets: Vec<TargetSnapshot>,
}

/// The resumable state of one target beyond the first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetSnapshot {
    pub position: Vec2,
    pub rng: RngState,
    pub evader_heading: f32,
    pub capture: Option<(u32, Vec2)>,
}

/// One target of the hunt: where it is, its own stream, its flight, and its capture.
#[derive(Debug, Clone)]
struct Quarry {
    position: Vec2,
    rng: SimRng,
    evader: evade::Evader,
    /// (iteration, position) of its capture; a captured target stops and is not sensed.
    capture: Option<(u32, Vec2)>,
}

impl Quarry {
    fn new(position: Vec2, seed: u64, index: usize) -> Quarry {
        Quarry {
            position,
            rng: owner_rng(
                seed,
                Owner::NthTarget {
                    index: index as u32,
                },
            ),
            evader: evade::Evader::default(),
            capture: None,
        }
    }

    fn is_free(&self) -> bool {
        self.capture.is_none()
    }
}

/// The world state machine.
#[derive(Debug, Clone)]
pub struct World {
    cfg: Config,
    seed: u64,
    map: Map,
    /// At least one; target 0 first.
    targets: Vec<Quarry>,
    sensing_rng: SimRng,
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
    done: bool,
}

impl World {
    /// Build the world of `cfg` (already validated) for run `seed`, and start iteration 1
    /// (the target makes its first move).
    pub fn new(cfg: &Config, seed: u64) -> Result<World, WorldError> {
        let mut map_rng = owner_rng(seed, Owner::Map);
        let mut scenario_rng = owner_rng(seed, Owner::Scenario);
        let layout = mapgen::build_layout(cfg, &mut map_rng, &mut scenario_rng)?;
        let others =
            mapgen::other_targets(cfg, &layout, &mut owner_rng(seed, Owner::OtherTargetStarts))?;
        let targets = std::iter::once(layout.target)
            .chain(others)
            .enumerate()
            .map(|(k, p)| Quarry::new(p, seed, k))
            .collect();
        let n = cfg.hunters;
        let mut world = World {
            cfg: cfg.clone(),
            seed,
            map: layout.map,
            targets,
            sensing_rng: owner_rng(seed, Owner::Sensing),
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
    /// it in anything a robot reads. With several targets: the one in focus (the free target
    /// nearest to the live hunters' centroid; the last one captured once all are).
    pub fn target_position(&self) -> Vec2 {
        self.targets[self.focus()].position
    }

    /// Every target's position, target 0 first.
    pub fn target_positions(&self) -> Vec<Vec2> {
        self.targets.iter().map(|t| t.position).collect()
    }

    /// Whether each target is captured, target 0 first.
    pub fn targets_captured(&self) -> Vec<bool> {
        self.targets.iter().map(|t| !t.is_free()).collect()
    }

    /// The iteration each target was captured in (None while free), target 0 first.
    pub fn target_captures(&self) -> Vec<Option<u32>> {
        self.targets
            .iter()
            .map(|t| t.capture.map(|c| c.0))
            .collect()
    }

    /// Every target as (position, capture iteration: None while free), target 0 first,
    /// without allocating (the recorder's per-tick path).
    pub fn target_points(&self) -> impl ExactSizeIterator<Item = (Vec2, Option<u32>)> + '_ {
        self.targets
            .iter()
            .map(|t| (t.position, t.capture.map(|c| c.0)))
    }

    /// The index of the target in focus (see [`World::target_position`]).
    pub fn target_focus(&self) -> usize {
        self.focus()
    }

    /// The target for the `greedy-oracle` reference strategy, through its named path (the
    /// one in focus, see [`World::target_position`]).
    pub fn oracle_target(&self) -> OracleTarget {
        OracleTarget(self.target_position())
    }

    /// The target in focus: target 0 alone; else the free target nearest to the live
    /// hunters' centroid (ties to the lower index), or the last captured once none is free.
    fn focus(&self) -> usize {
        if self.targets.len() == 1 {
            return 0;
        }
        let hunters = self.alive_hunters();
        let centroid = if hunters.is_empty() {
            Vec2::ZERO
        } else {
            hunters.iter().copied().sum::<Vec2>() / hunters.len() as f32
        };
        let free = self
            .targets
            .iter()
            .enumerate()
            .filter(|(_, t)| t.is_free())
            .min_by(|(_, a), (_, b)| {
                (a.position - centroid)
                    .length_squared()
                    .total_cmp(&(b.position - centroid).length_squared())
            });
        match free {
            Some((k, _)) => k,
            None => self
                .targets
                .iter()
                .enumerate()
                .max_by_key(|(k, t)| (t.capture.map(|c| c.0), std::cmp::Reverse(*k)))
                .map_or(0, |(k, _)| k),
        }
    }

    /// (iteration, position) of the capture that ended the hunt: the only target's, or the
    /// last of several once all are captured.
    fn final_capture(&self) -> Option<(u32, Vec2)> {
        if self.targets.iter().any(Quarry::is_free) {
            return None;
        }
        self.targets[self.focus()].capture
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
            captured: self.final_capture().is_some(),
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
        let capture = self.final_capture();
        HuntSummary {
            seed: self.seed,
            hunters: self.poses.len(),
            scenario: self.cfg.scenario.name().into(),
            strategy: self.cfg.strategy.name().into(),
            planner: self.cfg.planner.name().into(),
            captured: capture.is_some(),
            capture_iteration: capture.map(|c| c.0),
            iterations: self.iteration,
            ticks: self.tick,
            collisions: self.collisions,
            path_length: self.path_length.clone(),
            capture_position: capture.map(|c| c.1.to_array()),
            trajectory_hash: self.hash.hex(),
            captures: if self.targets.len() > 1 {
                self.targets
                    .iter()
                    .map(|t| t.capture.map(|c| c.0))
                    .collect()
            } else {
                Vec::new()
            },
        }
    }

    /// Everything needed to resume this world exactly.
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            iteration: self.iteration,
            tick: self.tick,
            tick_in_iteration: self.tick_in_iteration,
            target: self.targets[0].position,
            poses: self.poses.clone(),
            fitness: self.fitness.clone(),
            alive: self.alive.clone(),
            generations: self.generations.clone(),
            target_rng: RngState::capture(&self.targets[0].rng),
            sensing_rng: RngState::capture(&self.sensing_rng),
            collisions: self.collisions,
            path_length: self.path_length.clone(),
            hash: self.hash,
            capture: self.targets[0].capture,
            done: self.done,
            evader_heading: self.targets[0].evader.heading(),
            other_targets: self.targets[1..]
                .iter()
                .map(|t| TargetSnapshot {
                    position: t.position,
                    rng: RngState::capture(&t.rng),
                    evader_heading: t.evader.heading(),
                    capture: t.capture,
                })
                .collect(),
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
        if snap.other_targets.len() + 1 != world.targets.len() {
            return Err(WorldError::Impossible(format!(
                "snapshot has {} targets, the configuration {}",
                snap.other_targets.len() + 1,
                world.targets.len()
            )));
        }
        world.iteration = snap.iteration;
        world.tick = snap.tick;
        world.tick_in_iteration = snap.tick_in_iteration;
        world.targets[0].position = snap.target;
        world.targets[0].rng = snap.target_rng.restore();
        world.targets[0].capture = snap.capture;
        world.targets[0].evader = evade::Evader::with_heading(snap.evader_heading);
        for (t, o) in world.targets[1..].iter_mut().zip(&snap.other_targets) {
            t.position = o.position;
            t.rng = o.rng.restore();
            t.capture = o.capture;
            t.evader = evade::Evader::with_heading(o.evader_heading);
        }
        world.poses = snap.poses.clone();
        world.fitness = snap.fitness.clone();
        world.alive = snap.alive.clone();
        world.generations = snap.generations.clone();
        world.sensing_rng = snap.sensing_rng.restore();
        world.collisions = snap.collisions;
        world.path_length = snap.path_length.clone();
        world.hash = snap.hash;
        world.done = snap.done;
        Ok(world)
    }

    fn begin_iteration(&mut self) {
        self.iteration += 1;
        self.tick_in_iteration = 0;
        if self.cfg.target.behaviour == TargetBehaviour::Walk {
            let hunters = self.alive_hunters();
            for t in self.targets.iter_mut().filter(|t| t.is_free()) {
                t.position = target::step_target(
                    t.position,
                    &self.map,
                    &self.cfg.target,
                    &hunters,
                    &mut t.rng,
                );
            }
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
        for t in self.targets.iter_mut().filter(|t| t.is_free()) {
            t.position = t
                .evader
                .step(t.position, &self.cfg.target, &input, &mut t.rng);
        }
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
            let p = self.poses[i];
            // The nearest free target (one target: it, captured or not, as ever).
            let source = self
                .targets
                .iter()
                .filter(|t| t.is_free() || self.targets.len() == 1)
                .map(|t| t.position)
                .min_by(|a, b| {
                    (*a - p)
                        .length_squared()
                        .total_cmp(&(*b - p).length_squared())
                })
                .unwrap_or(self.targets[0].position);
            self.fitness[i] = sensing::sense(&self.cfg.sensing, p, source, &mut self.sensing_rng);
            if self.failures.has_failed(i, self.iteration) {
                self.fitness[i] = sensing::NO_READING;
            }
        }
    }

    fn hash_positions(&mut self) {
        self.hash.push(self.targets[0].position);
        for p in &self.poses {
            self.hash.push(*p);
        }
        for t in &self.targets[1..] {
            self.hash.push(t.position);
        }
    }

    fn check_capture(&mut self) {
        let hunters = self.alive_hunters();
        let iteration = self.iteration;
        let mut caught = false;
        for t in self.targets.iter_mut().filter(|t| t.is_free()) {
            if capture::is_captured(t.position, &hunters, &self.cfg.capture) {
                t.capture = Some((iteration, t.position));
                caught = true;
            }
        }
        if self.targets.iter().all(|t| !t.is_free()) {
            self.done = true;
        } else if caught {
            // The caught one is no longer sensed: this tick's readings are of those still free.
            self.sense_all();
        }
    }
}

#[cfg(test)]
mod tests;
