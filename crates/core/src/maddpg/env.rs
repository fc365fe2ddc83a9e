//! The planning environment: one HFC iteration of every robot driving toward its own Dp
//! ([`Episode`]), and where its start situations come from ([`ScenarioPool`]).
//!
//! An [`Episode`] moves the robots exactly as `World::step` does — slot order, each move a
//! swept disc that stops at the first contact (counted), poses updated in place — for
//! `world.ticks_per_iteration` ticks, and scores each robot with the task's reward
//! (`task::RewardConfig`). It never sees a target: only poses, Dps and the map.
//!
//! A [`ScenarioPool`] holds situations taken from real hunts: every iteration start of hunts
//! run with the configured strategy and the `straight` planner (so the pool never depends on a
//! learned policy) gives the map, every robot's pose and the Dp its strategy chose. A draw
//! takes one uniformly and, per robot with probability `random_dp_fraction`, replaces its Dp
//! by a random accessible point within one iteration's reach. Everything is seeded: the pool
//! by its seed, each draw by the caller's generator; hunts are gathered by index, so the
//! pool does not depend on thread scheduling.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec2;
use rand::Rng;

use super::rng_state::{MaddpgRng, seeded_rng};
use super::task::{
    BodyVelocities, ObsScratch, ObsView, ObservationSpec, RewardConfig, observe_into,
};
use crate::config::{Config, PlannerKind, WorldConfig};
use crate::planner::PlannerInput;
use crate::sim::{Hunt, SimError};
use crate::world::grid::FreeGrid;
use crate::world::map::{Contact, Map};

/// One start situation: a map (index into the pool's maps), poses and desired positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Index of the map in [`ScenarioPool::maps`].
    pub map: usize,
    /// Every robot's start pose, in slot order.
    pub poses: Vec<Vec2>,
    /// Every robot's desired position, in slot order.
    pub dps: Vec<Vec2>,
}

/// Start situations from real hunts, and their maps.
#[derive(Debug, Clone)]
pub struct ScenarioPool {
    maps: Vec<Map>,
    scenarios: Vec<Scenario>,
}

/// SplitMix64 step: hunt seeds derived from the pool seed.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The iteration-start situations of one hunt.
fn hunt_scenarios(
    cfg: &Config,
    seed: u64,
    map_index: usize,
) -> Result<(Map, Vec<Scenario>), SimError> {
    let mut hunt = Hunt::new(cfg, seed)?;
    let map = hunt.world().map().clone();
    let mut out = Vec::new();
    loop {
        let tick = hunt.world().observe();
        if tick.done {
            break;
        }
        let more = hunt.step();
        if tick.tick_in_iteration == 0 {
            out.push(Scenario {
                map: map_index,
                poses: tick.slots.iter().map(|s| s.pose).collect(),
                dps: hunt.last_commands().iter().map(|c| c.dp).collect(),
            });
        }
        if !more {
            break;
        }
    }
    Ok((map, out))
}

impl ScenarioPool {
    /// The situations of `hunts` hunts of `cfg` (planner forced to `straight`), seeds derived
    /// from `seed`, run on `threads` threads.
    pub fn from_hunts(
        cfg: &Config,
        seed: u64,
        hunts: usize,
        threads: usize,
    ) -> Result<Self, SimError> {
        let mut cfg = cfg.clone();
        cfg.planner = PlannerKind::Straight;
        cfg.validate()?;
        let next = AtomicUsize::new(0);
        type HuntScenarios = Option<(Map, Vec<Scenario>)>;
        let results: Mutex<Vec<HuntScenarios>> = Mutex::new(vec![None; hunts]);
        let error: Mutex<Option<SimError>> = Mutex::new(None);
        std::thread::scope(|s| {
            for _ in 0..threads.clamp(1, hunts.max(1)) {
                s.spawn(|| {
                    loop {
                        let h = next.fetch_add(1, Ordering::Relaxed);
                        if h >= hunts {
                            break;
                        }
                        let hunt_seed = mix(seed ^ mix(h as u64 + 0x5eed));
                        match hunt_scenarios(&cfg, hunt_seed, h) {
                            Ok(r) => {
                                if let Ok(mut v) = results.lock() {
                                    v[h] = Some(r);
                                }
                            }
                            Err(e) => {
                                if let Ok(mut slot) = error.lock() {
                                    slot.get_or_insert(e);
                                }
                                next.store(hunts, Ordering::Relaxed);
                            }
                        }
                    }
                });
            }
        });
        if let Some(e) = error.into_inner().ok().flatten() {
            return Err(e);
        }
        let mut maps = Vec::with_capacity(hunts);
        let mut scenarios = Vec::new();
        for (map, sc) in results
            .into_inner()
            .unwrap_or_default()
            .into_iter()
            .flatten()
        {
            maps.push(map);
            scenarios.extend(sc);
        }
        if scenarios.is_empty() {
            return Err(SimError::World(crate::world::WorldError::Impossible(
                "the scenario hunts produced no situation (train.hunts = 0?)".into(),
            )));
        }
        Ok(Self { maps, scenarios })
    }

    /// The maps, by index.
    pub fn maps(&self) -> &[Map] {
        &self.maps
    }

    /// Every situation, in hunt order.
    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    /// One situation drawn uniformly, each robot's Dp replaced with probability
    /// `random_fraction` by a random point that a disc of `clearance` fits, within `reach`.
    pub fn draw(
        &self,
        rng: &mut MaddpgRng,
        random_fraction: f32,
        reach: f32,
        clearance: f32,
    ) -> Scenario {
        let mut sc = self.scenarios[rng.random_range(0..self.scenarios.len())].clone();
        let map = &self.maps[sc.map];
        for (pose, dp) in sc.poses.iter().zip(sc.dps.iter_mut()) {
            if rng.random::<f32>() >= random_fraction {
                continue;
            }
            for _ in 0..30 {
                let a = rng.random::<f32>() * std::f32::consts::TAU;
                let d = 0.2 + rng.random::<f32>() * (reach - 0.2).max(0.0);
                let p = *pose + Vec2::new(a.cos(), a.sin()) * d;
                if map.is_accessible(p, clearance) {
                    *dp = p;
                    break;
                }
            }
        }
        sc
    }

    /// An episode generator for draw number `k` of a pool seeded by `seed` (independent of
    /// every other draw, so episodes can run on any thread in any order).
    pub fn episode_rng(seed: u64, k: u64) -> MaddpgRng {
        seeded_rng(mix(seed ^ 0xe5a1_0000), k)
    }
}

/// What happened to each robot in one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepOutcome {
    /// Each robot's reward.
    pub rewards: Vec<f32>,
    /// Whether each robot's move stopped at a contact.
    pub contacts: Vec<bool>,
}

/// One iteration of every robot driving to its Dp (see the module doc).
#[derive(Debug, Clone)]
pub struct Episode<'a> {
    map: &'a Map,
    world: WorldConfig,
    poses: Vec<Vec2>,
    dps: Vec<Vec2>,
    commanded: Vec<Vec2>,
    start: Vec<Vec2>,
    tick: u32,
    arrived_at: Vec<Option<u32>>,
    path: Vec<f32>,
    path_at_arrival: Vec<f32>,
    contacts: Vec<u32>,
    returns: Vec<f32>,
    body_vel: Vec<Vec2>,
    scratch: ObsScratch,
}

impl<'a> Episode<'a> {
    /// The episode of `scenario` on `map`, with the world's bodies, speed and clock.
    pub fn new(map: &'a Map, scenario: &Scenario, world: &WorldConfig) -> Self {
        let n = scenario.poses.len();
        Self {
            map,
            world: world.clone(),
            poses: scenario.poses.clone(),
            dps: scenario.dps.clone(),
            commanded: vec![Vec2::ZERO; n],
            start: scenario.poses.clone(),
            tick: 0,
            arrived_at: vec![None; n],
            path: vec![0.0; n],
            path_at_arrival: vec![0.0; n],
            contacts: vec![0; n],
            returns: vec![0.0; n],
            body_vel: vec![Vec2::ZERO; n],
            scratch: ObsScratch::default(),
        }
    }

    /// Number of robots.
    pub fn robots(&self) -> usize {
        self.poses.len()
    }

    /// Ticks done so far.
    pub fn tick(&self) -> u32 {
        self.tick
    }

    /// Whether the iteration's ticks are used up.
    pub fn is_over(&self) -> bool {
        self.tick >= self.world.ticks_per_iteration
    }

    /// Robot poses now, in slot order.
    pub fn poses(&self) -> &[Vec2] {
        &self.poses
    }

    /// Desired positions, in slot order.
    pub fn dps(&self) -> &[Vec2] {
        &self.dps
    }

    /// Start poses, in slot order.
    pub fn starts(&self) -> &[Vec2] {
        &self.start
    }

    /// The tick (from 0) at which each robot first arrived, if it did.
    pub fn arrived_at(&self) -> &[Option<u32>] {
        &self.arrived_at
    }

    /// Distance each robot travelled up to its arrival (or so far, if it has not arrived).
    pub fn path_to_arrival(&self) -> Vec<f32> {
        (0..self.robots())
            .map(|i| {
                if self.arrived_at[i].is_some() {
                    self.path_at_arrival[i]
                } else {
                    self.path[i]
                }
            })
            .collect()
    }

    /// Contacts of each robot so far.
    pub fn contacts(&self) -> &[u32] {
        &self.contacts
    }

    /// Each robot's velocity between the previous tick and this one (zero before the first).
    pub fn body_velocities(&self) -> &[Vec2] {
        &self.body_vel
    }

    /// Sum of each robot's rewards so far.
    pub fn returns(&self) -> &[f32] {
        &self.returns
    }

    /// Robot `i`'s observation now (what `MaddpgPlanner` would compute from the same ticks).
    pub fn observe(&mut self, spec: &ObservationSpec, i: usize, out: &mut Vec<f32>) {
        let view = ObsView {
            pose: self.poses[i],
            velocity: self.commanded[i],
            dp: self.dps[i],
            bodies: &self.poses,
            body_velocities: BodyVelocities::Given(&self.body_vel),
            map: self.map,
            radius: self.world.robot_radius,
            max_speed: self.world.max_speed,
        };
        observe_into(spec, &view, &mut self.scratch, out);
    }

    /// [`Episode::observe`], and the slots of the robots it holds as neighbours, in the order
    /// of its neighbour entries, pushed to `neighbours` as f32 (−1 for an absent entry;
    /// `spec.neighbours` values). The observation is the same, float for float.
    pub fn observe_with_neighbours(
        &mut self,
        spec: &ObservationSpec,
        i: usize,
        out: &mut Vec<f32>,
        neighbours: &mut Vec<f32>,
    ) {
        self.observe(spec, i, out);
        neighbours.extend(
            self.scratch
                .neighbour_slots(spec)
                .map(|j| j.map_or(-1.0, |j| j as f32)),
        );
    }

    /// What a [`crate::planner::Planner`] of robot `i` is given now.
    pub fn planner_input(&self, i: usize) -> PlannerInput<'_> {
        PlannerInput {
            pose: self.poses[i],
            velocity: self.commanded[i],
            dp: self.dps[i],
            bodies: &self.poses,
            map: self.map,
            radius: self.world.robot_radius,
            max_speed: self.world.max_speed,
            dt: self.world.tick_dt,
            new_goal: self.tick == 0,
        }
    }

    /// Applies one tick of velocity commands (slot order, as `World::step`) and scores it.
    pub fn step(&mut self, velocities: &[Vec2], reward: &RewardConfig) -> StepOutcome {
        let w = &self.world;
        let max_step = w.max_speed * w.tick_dt;
        let n = self.robots();
        let before = self.poses.clone();
        let mut out = StepOutcome {
            rewards: vec![0.0; n],
            contacts: vec![false; n],
        };
        for i in 0..n {
            let v = velocities.get(i).copied().unwrap_or(Vec2::ZERO);
            let v = if v.is_finite() { v } else { Vec2::ZERO };
            self.commanded[i] = v;
            let delta = (v * w.tick_dt).clamp_length_max(max_step);
            let from = self.poses[i];
            let sweep = self
                .map
                .sweep_disc(from, delta, w.robot_radius, &self.poses);
            if matches!(sweep.contact, Some(Contact::Obstacle | Contact::Robot)) {
                out.contacts[i] = true;
                self.contacts[i] += 1;
            }
            self.path[i] += (sweep.end - from).length();
            self.poses[i] = sweep.end;
        }
        #[allow(clippy::needless_range_loop)] // i indexes five parallel per-robot arrays
        for i in 0..n {
            let d0 = (before[i] - self.dps[i]).length();
            let d1 = (self.poses[i] - self.dps[i]).length();
            let mut r = reward.progress * (d0 - d1);
            if reward.path != 0.0 {
                r -= reward.path * (self.poses[i] - before[i]).length();
            }
            if out.contacts[i] {
                r -= reward.contact;
            }
            if self.arrived_at[i].is_none() {
                r -= reward.time;
                if d1 <= reward.arrive_radius {
                    r += reward.arrival;
                    self.arrived_at[i] = Some(self.tick);
                    self.path_at_arrival[i] = self.path[i];
                }
            }
            out.rewards[i] = r;
            self.returns[i] += r;
        }
        let dt = w.tick_dt;
        self.body_vel.clear();
        self.body_vel
            .extend(self.poses.iter().zip(&before).map(|(a, b)| (*a - *b) / dt));
        self.tick += 1;
        out
    }
}

/// Length of the shortest collision-free path between `a` and `b` on `grid` (static
/// obstacles only): grid A* between the free cells nearest to each end (within two cells),
/// plus the two short legs to those cells. `None` when no such cells connect.
pub fn shortest_free_path(grid: &FreeGrid, a: Vec2, b: Vec2) -> Option<f32> {
    let snap = |p: Vec2| -> Option<Vec2> {
        let (i, j) = grid.cell_of(p)?;
        if grid.is_free(i, j) {
            return Some(p);
        }
        let mut best: Option<(f32, Vec2)> = None;
        for dj in -2i64..=2 {
            for di in -2i64..=2 {
                let (x, y) = (i as i64 + di, j as i64 + dj);
                if x < 0 || y < 0 || x as usize >= grid.nx || y as usize >= grid.ny {
                    continue;
                }
                if grid.is_free(x as usize, y as usize) {
                    let c = grid.center(x as usize, y as usize);
                    let d = (c - p).length();
                    if best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, c));
                    }
                }
            }
        }
        best.map(|(_, c)| c)
    };
    let (sa, sb) = (snap(a)?, snap(b)?);
    let mid = grid.shortest_path_length(sa, sb)?;
    Some(((sa - a).length() + mid + (b - sb).length()).max((b - a).length()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::map::{Obstacle, ObstacleShape};

    fn open_map() -> Map {
        Map::new(
            10.0,
            10.0,
            vec![Obstacle {
                center: Vec2::new(5.0, 5.0),
                shape: ObstacleShape::Box {
                    half_extents: [0.5, 0.5],
                },
            }],
        )
    }

    #[test]
    fn episode_moves_like_the_world_and_scores_arrival_and_contact() {
        let map = open_map();
        let world = WorldConfig::default();
        let sc = Scenario {
            map: 0,
            poses: vec![Vec2::new(2.0, 5.0), Vec2::new(8.0, 8.0)],
            dps: vec![Vec2::new(3.0, 5.0), Vec2::new(8.0, 8.0)],
        };
        let mut ep = Episode::new(&map, &sc, &world);
        let reward = RewardConfig::default();
        // Robot 0 heads east at 4 m/s: 0.4 m per tick; robot 1 pushes into nothing.
        let o = ep.step(&[Vec2::new(4.0, 0.0), Vec2::ZERO], &reward);
        assert!((ep.poses()[0].x - 2.4).abs() < 1e-5);
        assert!(
            (o.rewards[0] - (0.4 - 0.01)).abs() < 1e-5,
            "{:?}",
            o.rewards
        );
        // Robot 1 sits on its Dp: it arrives on the first tick.
        assert_eq!(ep.arrived_at()[1], Some(0));
        assert!((o.rewards[1] - (1.0 - 0.01)).abs() < 1e-5);
        ep.step(&[Vec2::new(4.0, 0.0), Vec2::ZERO], &reward);
        let o = ep.step(&[Vec2::new(2.0, 0.0), Vec2::ZERO], &reward);
        assert_eq!(ep.arrived_at()[0], Some(2));
        assert!(o.rewards[0] > 1.0);
        // Driving into the box: stops at contact, counted and penalised.
        let mut penalised = false;
        for _ in 0..5 {
            let o = ep.step(&[Vec2::new(40.0, 0.0), Vec2::ZERO], &reward);
            if o.contacts[0] {
                penalised = o.rewards[0] < 0.0;
            }
        }
        assert!(ep.poses()[0].x <= 4.25 && ep.poses()[0].x > 4.2);
        assert!(ep.contacts()[0] >= 1 && penalised);
        assert!(!ep.is_over());
        for _ in 0..2 {
            ep.step(&[Vec2::ZERO, Vec2::ZERO], &reward);
        }
        assert!(ep.is_over());
        assert!((ep.path_to_arrival()[0] - 1.0).abs() < 1e-4);
    }

    #[test]
    fn path_penalty_charges_every_metre_moved() {
        let map = open_map();
        let world = WorldConfig::default();
        let sc = Scenario {
            map: 0,
            poses: vec![Vec2::new(2.0, 2.0)],
            dps: vec![Vec2::new(4.0, 2.0)],
        };
        let reward = RewardConfig {
            path: 0.5,
            ..RewardConfig::default()
        };
        let mut ep = Episode::new(&map, &sc, &world);
        // Toward Dp: 0.4 m of progress, 0.4 m moved.
        let o = ep.step(&[Vec2::new(4.0, 0.0)], &reward);
        assert!(
            (o.rewards[0] - (0.4 - 0.5 * 0.4 - 0.01)).abs() < 1e-5,
            "{:?}",
            o.rewards
        );
        // Sideways: 0.4 m moved, a little regress; charged more than the default reward.
        let o = ep.step(&[Vec2::new(0.0, 4.0)], &reward);
        let progress = 1.6 - Vec2::new(1.6, 0.4).length();
        assert!(
            (o.rewards[0] - (progress - 0.5 * 0.4 - 0.01)).abs() < 1e-5,
            "{:?}",
            o.rewards
        );
        // Standing still costs only the time.
        let o = ep.step(&[Vec2::ZERO], &reward);
        assert!((o.rewards[0] + 0.01).abs() < 1e-6, "{:?}", o.rewards);
        // The default (0) leaves the serialized reward table as it was.
        let text = toml::to_string(&RewardConfig::default()).unwrap();
        assert!(!text.contains("path"), "{text}");
        assert!(toml::to_string(&reward).unwrap().contains("path = 0.5"));
    }

    #[test]
    fn pool_is_seeded_and_draws_reachable_points() {
        let cfg = Config::default();
        let a = ScenarioPool::from_hunts(&cfg, 3, 2, 2).unwrap();
        let b = ScenarioPool::from_hunts(&cfg, 3, 2, 1).unwrap();
        assert_eq!(a.scenarios(), b.scenarios());
        assert_eq!(a.maps().len(), 2);
        let mut r1 = ScenarioPool::episode_rng(1, 5);
        let mut r2 = ScenarioPool::episode_rng(1, 5);
        for _ in 0..20 {
            let s = a.draw(&mut r1, 1.0, 4.0, 0.3);
            assert_eq!(s, a.draw(&mut r2, 1.0, 4.0, 0.3));
            for (p, d) in s.poses.iter().zip(&s.dps) {
                assert!((*p - *d).length() <= 4.0 + 1e-4);
                assert!(a.maps()[s.map].is_accessible(*d, 0.3));
            }
        }
    }

    #[test]
    fn shortest_path_goes_around_the_box() {
        let map = open_map();
        let grid = FreeGrid::new(&map, 0.25, 0.1);
        let l = shortest_free_path(&grid, Vec2::new(3.0, 5.0), Vec2::new(7.0, 5.0)).unwrap();
        assert!(l > 4.2 && l < 5.2, "{l}");
        let l = shortest_free_path(&grid, Vec2::new(3.0, 2.0), Vec2::new(7.0, 2.0)).unwrap();
        assert!((l - 4.0).abs() < 0.25, "{l}");
    }
}
