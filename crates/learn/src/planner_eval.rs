//! `swarm eval planner`: how well a planner drives robots to their Dps, on situations from
//! real hunts — success, contacts and path length against the shortest collision-free path.
//!
//! An **episode** is one HFC iteration of a situation drawn from a scenario pool
//! (`env::ScenarioPool`, hunts seeded from the evaluation's seed, so held out from training's
//! pool; Dps mixed with random reachable points as in training): every robot runs its own
//! instance of the planner under test from the same tick snapshots (`Planner::velocity`, as in
//! a hunt) for `world.ticks_per_iteration` ticks, and the world physics of `env::Episode`
//! moves them. Per episode and robot (a **trip**):
//! - success: the robot came within `train.reward.arrive_radius` of its Dp at some tick;
//! - contacts: moves that stopped at an obstacle, wall or robot (`contacts_per_episode`
//!   counts every robot's contacts of the episode);
//! - path ratio (successful trips only): distance travelled up to arrival over the length of
//!   the shortest path that avoids the static obstacles — the straight segment when a swept
//!   disc along it touches nothing, otherwise grid A* on 0.1 m cells (`FreeGrid`); trips
//!   shorter than 5 cm are left out.
//!
//! Episodes are seeded one by one and gathered by index, so the report does not depend on
//! the thread count.

// A TrainError is returned at most once per run (it ends the command), so its size on the
// error path costs nothing; boxing every variant would only obscure the code.
#![allow(clippy::result_large_err)]

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::env::{Episode, ScenarioPool, shortest_free_path};
use super::train::TrainError;
use hfc_core::config::{Config, PlannerKind};
use hfc_core::planner::{Planner, make_planner};
use hfc_core::world::grid::FreeGrid;

/// Trips shorter than this are left out of the path ratio, metres.
const MIN_TRIP: f32 = 0.05;

/// One planner's scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerScore {
    /// Planner name.
    pub planner: String,
    /// Fraction of trips that reached their Dp within the iteration's ticks.
    pub success_rate: f64,
    /// Contacts (all robots) per episode.
    pub contacts_per_episode: f64,
    /// Mean path length over shortest collision-free path length, successful trips.
    pub path_ratio: Option<f64>,
    /// Episodes played.
    pub episodes: u64,
    /// Trips (episodes × robots).
    pub trips: u64,
    /// Trips that arrived.
    pub arrived: u64,
}

/// What `swarm eval planner --json` prints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerEvalReport {
    /// Evaluation seed (scenario hunts and episodes derive from it).
    pub seed: u64,
    /// Episodes per planner.
    pub episodes: u64,
    /// Hunts whose situations were drawn from.
    pub hunts: usize,
    /// One entry per planner, in the order asked for.
    pub planners: Vec<PlannerScore>,
    /// Wall time of the whole evaluation, seconds.
    pub wall_time_s: f64,
}

/// The episodes of an evaluation: a pool, how draws are seeded and mixed, and (optionally)
/// the grids for shortest paths.
pub struct EvalSet<'a> {
    pool: &'a ScenarioPool,
    seed: u64,
    random_fraction: f32,
    grids: Option<Vec<FreeGrid>>,
}

impl<'a> EvalSet<'a> {
    /// Episodes drawn from `pool` with generators derived from `seed`; `with_paths` builds
    /// the grids the path ratio needs.
    pub fn new(
        pool: &'a ScenarioPool,
        seed: u64,
        cfg: &Config,
        random_fraction: f32,
        with_paths: bool,
    ) -> Self {
        let grids = with_paths.then(|| {
            let cell = (cfg.world.robot_radius * 0.4).clamp(0.05, 0.2);
            pool.maps()
                .iter()
                .map(|m| FreeGrid::new(m, cfg.world.robot_radius, cell))
                .collect()
        });
        Self {
            pool,
            seed,
            random_fraction,
            grids,
        }
    }
}

/// What one episode gave.
#[derive(Debug, Clone, Default)]
struct EpisodeScore {
    trips: u64,
    arrived: u64,
    contacts: u64,
    ratios: Vec<f64>,
}

fn play(
    set: &EvalSet<'_>,
    cfg: &Config,
    k: u64,
    make: &(dyn Fn() -> Box<dyn Planner> + Sync),
) -> EpisodeScore {
    let w = &cfg.world;
    let reach = w.max_speed * w.tick_dt * w.ticks_per_iteration as f32;
    let mut rng = ScenarioPool::episode_rng(set.seed, k);
    let sc = set
        .pool
        .draw(&mut rng, set.random_fraction, reach, cfg.hfc.clearance);
    let map = &set.pool.maps()[sc.map];
    let mut ep = Episode::new(map, &sc, w);
    let n = ep.robots();
    let mut planners: Vec<Box<dyn Planner>> = (0..n).map(|_| make()).collect();
    let mut velocities = vec![Vec2::ZERO; n];
    while !ep.is_over() {
        for (i, p) in planners.iter_mut().enumerate() {
            velocities[i] = p.velocity(&ep.planner_input(i));
        }
        ep.step(&velocities, &cfg.train.reward);
    }
    let mut s = EpisodeScore {
        trips: n as u64,
        arrived: ep.arrived_at().iter().filter(|a| a.is_some()).count() as u64,
        contacts: ep.contacts().iter().map(|&c| c as u64).sum(),
        ratios: Vec::new(),
    };
    if let Some(grids) = &set.grids {
        let paths = ep.path_to_arrival();
        #[allow(clippy::needless_range_loop)] // i indexes several per-robot arrays
        for i in 0..n {
            if ep.arrived_at()[i].is_none() {
                continue;
            }
            let (a, b) = (ep.starts()[i], ep.dps()[i]);
            if (b - a).length() < MIN_TRIP {
                continue;
            }
            let free = map
                .sweep_disc(a, b - a, w.robot_radius, &[])
                .contact
                .is_none();
            let shortest = if free {
                Some((b - a).length())
            } else {
                shortest_free_path(&grids[sc.map], a, b)
            };
            if let Some(l) = shortest.filter(|l| *l >= MIN_TRIP) {
                s.ratios.push(paths[i] as f64 / l as f64);
            }
        }
    }
    s
}

/// Scores the planner that `make` builds (one per robot) on `episodes` episodes of `set`.
pub fn score_planner(
    set: &EvalSet<'_>,
    cfg: &Config,
    episodes: u64,
    threads: usize,
    name: &str,
    make: &(dyn Fn() -> Box<dyn Planner> + Sync),
) -> PlannerScore {
    let next = AtomicU64::new(0);
    let results: Mutex<Vec<EpisodeScore>> =
        Mutex::new(vec![EpisodeScore::default(); episodes as usize]);
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= episodes {
                        break;
                    }
                    let r = play(set, cfg, k, make);
                    if let Ok(mut v) = results.lock() {
                        v[k as usize] = r;
                    }
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_default();
    let (mut trips, mut arrived, mut contacts) = (0u64, 0u64, 0u64);
    let (mut ratio_sum, mut ratio_n) = (0.0f64, 0u64);
    for r in &results {
        trips += r.trips;
        arrived += r.arrived;
        contacts += r.contacts;
        for x in &r.ratios {
            ratio_sum += x;
            ratio_n += 1;
        }
    }
    let per = |v: f64, n: u64| if n == 0 { 0.0 } else { v / n as f64 };
    PlannerScore {
        planner: name.to_string(),
        success_rate: per(arrived as f64, trips),
        contacts_per_episode: per(contacts as f64, episodes),
        path_ratio: (ratio_n > 0).then(|| ratio_sum / ratio_n as f64),
        episodes,
        trips,
        arrived,
    }
}

/// Hunts the evaluation draws its situations from, for `episodes` episodes.
pub fn eval_hunts(episodes: u64) -> usize {
    (episodes / 5).clamp(10, 200) as usize
}

/// Scores each planner of `kinds` on the same `episodes` episodes derived from `seed`.
pub fn evaluate_planners(
    cfg: &Config,
    seed: u64,
    episodes: u64,
    threads: usize,
    kinds: &[PlannerKind],
) -> Result<PlannerEvalReport, TrainError> {
    let start = Instant::now();
    let mut checked = Vec::with_capacity(kinds.len());
    for &kind in kinds {
        let mut c = cfg.clone();
        c.planner = kind;
        c.validate()?;
        checked.push(c);
    }
    let hunts = eval_hunts(episodes);
    let pool = ScenarioPool::from_hunts(cfg, seed, hunts, threads)?;
    let set = EvalSet::new(&pool, seed, cfg, cfg.train.random_dp_fraction, true);
    let planners = checked
        .iter()
        .map(|c| {
            let make = || make_planner(c);
            score_planner(&set, c, episodes, threads, c.planner.name(), &make)
        })
        .collect();
    Ok(PlannerEvalReport {
        seed,
        episodes,
        hunts,
        planners,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_is_deterministic_and_straight_beats_standing_still() {
        let mut cfg = Config::default();
        cfg.world.max_iterations = 30;
        let kinds = [PlannerKind::Straight, PlannerKind::Apf];
        let a = evaluate_planners(&cfg, 9, 12, 2, &kinds).unwrap();
        let b = evaluate_planners(&cfg, 9, 12, 1, &kinds).unwrap();
        assert_eq!(a.planners, b.planners);
        let s = &a.planners[0];
        assert_eq!((s.planner.as_str(), s.trips), ("straight", 48));
        assert!(s.success_rate > 0.5, "{s:?}");
        assert!(s.path_ratio.is_some_and(|r| r >= 0.99), "{s:?}");
        // A planner that never moves reaches only the Dps it already stands on.
        let pool = ScenarioPool::from_hunts(&cfg, 9, eval_hunts(12), 2).unwrap();
        let set = EvalSet::new(&pool, 9, &cfg, cfg.train.random_dp_fraction, false);
        struct Still;
        impl Planner for Still {
            fn velocity(&mut self, _: &hfc_core::planner::PlannerInput<'_>) -> Vec2 {
                Vec2::ZERO
            }
        }
        let make = || -> Box<dyn Planner> { Box::new(Still) };
        let still = score_planner(&set, &cfg, 12, 2, "still", &make);
        assert!(still.success_rate < s.success_rate);
        assert_eq!(still.contacts_per_episode, 0.0);
    }

    /// `straight` with the maddpg planner's safety filter (`task::command_velocity_filtered`):
    /// the ablation that says how much of the learned planner's result the filter alone makes.
    struct FilteredStraight {
        spec: hfc_core::maddpg::ObservationSpec,
        prev: Vec<Vec2>,
        vel: Vec<Vec2>,
        scratch: hfc_core::maddpg::task::FilterScratch,
    }

    impl Planner for FilteredStraight {
        fn velocity(&mut self, input: &hfc_core::planner::PlannerInput<'_>) -> Vec2 {
            use hfc_core::maddpg::task::{command_velocity_filtered, observed_velocities};
            observed_velocities(&self.prev, input.bodies, input.dt, &mut self.vel);
            self.prev.clear();
            self.prev.extend_from_slice(input.bodies);
            let a = (input.dp - input.pose).normalize_or_zero();
            command_velocity_filtered([a.x, a.y], input, &self.spec, &self.vel, &mut self.scratch)
        }
    }

    /// Prints `straight` with and without the safety filter on the tuning seed 0, as
    /// `swarm eval planner --episodes 300 --seed 0 [--hunters N]` would; run with
    /// `cargo test --release -p hfc-learn --lib filter_ablation -- --ignored --nocapture`.
    #[test]
    #[ignore = "measurement; run explicitly"]
    fn filter_ablation() {
        for hunters in [4, 8, 16, 64] {
            let cfg = Config {
                hunters,
                ..Config::default()
            };
            let episodes = 300;
            let pool = ScenarioPool::from_hunts(&cfg, 0, eval_hunts(episodes), 2).unwrap();
            let set = EvalSet::new(&pool, 0, &cfg, cfg.train.random_dp_fraction, true);
            let make = || -> Box<dyn Planner> {
                Box::new(FilteredStraight {
                    spec: hfc_core::maddpg::ObservationSpec {
                        safety_filter: true,
                        ..Default::default()
                    },
                    prev: Vec::new(),
                    vel: Vec::new(),
                    scratch: Default::default(),
                })
            };
            let s = score_planner(&set, &cfg, episodes, 2, "straight+filter", &make);
            println!(
                "N={hunters} straight+filter: success {:.1} % contacts/episode {:.3} path ratio {:.3}",
                100.0 * s.success_rate,
                s.contacts_per_episode,
                s.path_ratio.unwrap_or(f64::NAN)
            );
        }
    }
}
