//! `swarm train`: MADDPG on the planning task (`task`), many environments at once, with
//! checkpoints that resume exactly.
//!
//! One **round**: every one of `train.envs` environments plays one episode (one HFC
//! iteration, `world.ticks_per_iteration` ticks) from a situation drawn from the scenario pool
//! (real HFC hunts' Dps mixed with random reachable points, `env::ScenarioPool`), each robot
//! acting with its agent's actor (batch-1 [`Actor::act`], the same forward the planner runs)
//! plus Gaussian exploration noise; environments run in parallel on std threads, each with its
//! own seeded generator and read-only copies of the actors, so results do not depend on the
//! thread count or scheduling. Then the main thread pushes the round's joint transitions into
//! the replay buffer in (environment, tick) order, and after every push runs an update when
//! the reference schedule says so (`MaddpgConfig::should_update`: after `learning_starts`
//! transitions, every `update_every` transitions).
//!
//! Exploration noise decays linearly from `noise_start` to `noise_end` over
//! `noise_decay_steps` transitions — a function of the transition count only, never of the
//! run's target length, so a run stopped and resumed explores exactly as one that was not.
//!
//! **Checkpoints** are taken at round boundaries only, where every environment is between
//! episodes, so the whole trainer state is: the learner and its Adam state, the replay buffer
//! with its sampling generator (`checkpoint`), and — in the sidecar's `extra` — the round and
//! transition counters, each environment's generator position, the seed and the whole
//! configuration. The scenario pool is rebuilt from the seed. Hence N updates, a checkpoint,
//! a resume and M more give bit-identical weights to N + M updates in one go.
//!
//! **Selection.** Every `select_every` updates (checked at round boundaries) and at the end,
//! every agent's actor is scored as the planner of all robots on the selection episodes — the
//! first `select_episodes` episodes of `swarm eval planner --seed select_seed`, a pool of
//! other hunts than the training pool's — and kept as a candidate policy file in
//! `OUT/candidates/` (its score in the trainer state). The shipped policy is the candidate
//! with the fewest contacts among those whose success is within `select_margin` of the best
//! candidate's and, when the best reaches it, at least `straight`'s on the same episodes
//! (ties: higher success, then the earlier candidate, then the lower agent index)
//! ([`choose_candidate`]). With margin 0 that is the highest success, then fewest contacts.
//! With `select_hunts` every candidate also plays that many whole hunts (seeds from
//! `select_seed`), and "fewest contacts" becomes the least contacts/APF's contacts +
//! collisions per hunt/APF's collisions per hunt, APF scored on the same episodes and hunts;
//! with `select_max_path_ratio` candidates with longer paths are left out while any within
//! it passes the success floor. With a shared learner (`MaddpgConfig::shared`) there is one
//! actor, so one candidate per scoring. The shipped file's spec is the training spec, plus
//! `ship_lateral_radius` as its lateral bound when that is set (an action bound applied to the
//! trained actor, not in the loop: candidates are trained and scored without it).
//!
//! With `train.learner.critic_neighbour_actions` each episode also records, per tick and
//! robot, the slots of the robots its observation holds as neighbours (as
//! `Episode::observe_with_neighbours` chose them: the same observation, float for float),
//! and the replay buffer stores them at x and x' for the learner's critic
//! (`update`, "Neighbour actions"); k is `train.observation.neighbours`.

// A TrainError is returned at most once per run (it ends the command), so its size on the
// error path costs nothing; boxing every variant would only obscure the code.
#![allow(clippy::result_large_err)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::env::{Episode, ScenarioPool};
use super::layout::{ACTION_DIM, AgentLayout};
use super::planner_eval::{EvalSet, PlannerScore, eval_hunts, score_planner};
use super::replay::{ReplayBuffer, Transition};
use super::rng_state::{MaddpgRng, RngState, seeded_rng};
use super::task::{FilterScratch, OBS_LAYOUT_VERSION, command_velocity_filtered};
use super::train_config::TrainConfig;
use super::{
    Actor, MaddpgError, PolicyMeta, load_latest, load_policy, save_checkpoint_with, save_policy,
};
use hfc_core::config::{Config, ConfigError, PlannerKind};
use hfc_core::planner::maddpg::{MaddpgPlanner, Policy, PolicyError};
use hfc_core::planner::{Planner, make_planner};
use hfc_core::seeding::standard_normal;
use hfc_core::sim::SimError;
use hfc_core::sim::eval::evaluate;

/// Version of the trainer state stored in a checkpoint's `extra`.
const TRAIN_STATE_VERSION: u32 = 1;
/// First generator stream of the environments (streams 0 and 1 are the learner's).
const ENV_STREAM: u64 = 100;
/// Subdirectory of the checkpoint directory that holds the candidate policies.
const CANDIDATES_DIR: &str = "candidates";

/// Why training could not run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A learner, checkpoint or policy file operation failed.
    #[error(transparent)]
    Maddpg(#[from] MaddpgError),
    /// The scenario hunts could not run.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A trained actor does not make a valid policy.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A fresh run was asked for in a directory that already holds checkpoints.
    #[error(
        "{dir} already holds checkpoints: pass --resume to continue them, or choose another --out"
    )]
    AlreadyStarted {
        /// The checkpoint directory.
        dir: PathBuf,
    },
    /// `--resume` with settings that differ from the checkpoint's.
    #[error("cannot resume from {path}: {what} differs (checkpoint: {stored}, now: {given})")]
    ResumeMismatch {
        /// The checkpoint sidecar.
        path: PathBuf,
        /// Which setting.
        what: String,
        /// The checkpoint's value.
        stored: String,
        /// The value asked for now.
        given: String,
    },
    /// A checkpoint lacks what a trainer needs (its state or its replay buffer).
    #[error("checkpoint {path} cannot resume training: {reason}")]
    BadState {
        /// The checkpoint sidecar.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
}

impl TrainError {
    /// Whether the error is the caller's input (config, flags, files): exit code 2.
    pub fn is_bad_input(&self) -> bool {
        match self {
            TrainError::Maddpg(e) => !matches!(
                e,
                MaddpgError::Tensor(_) | MaddpgError::MissingGradient(_) | MaddpgError::EmptyReplay
            ),
            TrainError::Sim(_) => true,
            TrainError::Config(_) | TrainError::Policy(_) => true,
            TrainError::AlreadyStarted { .. }
            | TrainError::ResumeMismatch { .. }
            | TrainError::BadState { .. } => true,
        }
    }
}

/// The trainer's own state, stored in each checkpoint's `extra`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainState {
    version: u32,
    seed: u64,
    round: u64,
    env_steps: u64,
    env_rngs: Vec<RngState>,
    config: Config,
    /// The candidates scored so far (selection), oldest first.
    #[serde(default)]
    candidates: Vec<Candidate>,
    /// Updates at the last scoring of candidates.
    #[serde(default)]
    last_select: u64,
}

/// One scored actor: a candidate for the shipped policy (see the module doc, "Selection").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Candidate {
    /// Updates done when it was scored.
    pub updates: u64,
    /// Transitions collected when it was scored.
    pub env_steps: u64,
    /// The agent whose actor it is.
    pub agent: usize,
    /// Success rate on the selection episodes.
    pub success_rate: f64,
    /// Contacts per episode on the selection episodes.
    pub contacts_per_episode: f64,
    /// Mean path ratio of its successful trips on the selection episodes.
    #[serde(default)]
    pub path_ratio: Option<f64>,
    /// Collisions per hunt on the selection hunts (`select_hunts` > 0 only).
    #[serde(default)]
    pub hunt_collisions: Option<f64>,
    /// Its policy file, relative to the checkpoint directory.
    pub file: PathBuf,
}

/// What the selection rule compares the candidates with (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SelectRule {
    /// `train.select_margin`.
    pub margin: f64,
    /// `straight`'s success on the selection episodes.
    pub straight_success: f64,
    /// `train.select_max_path_ratio` (0: no limit).
    pub max_path_ratio: f64,
    /// APF's contacts per episode on the selection episodes (used with hunts only).
    pub apf_contacts: f64,
    /// APF's collisions per hunt on the selection hunts; `None`: no hunts were scored.
    pub apf_hunt_collisions: Option<f64>,
}

impl SelectRule {
    /// What the rule minimises among the candidates that pass the floors.
    fn cost(&self, c: &Candidate) -> f64 {
        match (self.apf_hunt_collisions, c.hunt_collisions) {
            (Some(apf), Some(h)) => {
                let ratio = |v: f64, base: f64| v / base.max(1e-9);
                ratio(c.contacts_per_episode, self.apf_contacts) + ratio(h, apf)
            }
            _ => c.contacts_per_episode,
        }
    }
}

/// The candidate the selection rule ships (see the module doc): the index into `candidates`,
/// `None` when there is none.
pub fn choose_candidate(candidates: &[Candidate], rule: &SelectRule) -> Option<usize> {
    const EPS: f64 = 1e-12;
    let best = candidates
        .iter()
        .map(|c| c.success_rate)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut floor = best - rule.margin;
    if best + EPS >= rule.straight_success {
        floor = floor.max(rule.straight_success);
    }
    let passes = |c: &Candidate| c.success_rate + EPS >= floor;
    let short = |c: &Candidate| {
        rule.max_path_ratio <= 0.0 || c.path_ratio.is_some_and(|p| p <= rule.max_path_ratio)
    };
    let any_short = candidates.iter().any(|c| passes(c) && short(c));
    let mut chosen: Option<(usize, f64)> = None;
    for (i, c) in candidates.iter().enumerate() {
        if !passes(c) || (any_short && !short(c)) {
            continue;
        }
        let cost = rule.cost(c);
        let better = match chosen {
            None => true,
            Some((j, best_cost)) => {
                cost < best_cost
                    || (cost == best_cost && c.success_rate > candidates[j].success_rate)
            }
        };
        if better {
            chosen = Some((i, cost));
        }
    }
    chosen.map(|(i, _)| i)
}

/// One environment's episode: its joint transitions and what happened.
struct EpisodeRecord {
    /// Joint observations at ticks 0..=T, row-major `[T + 1, D]`.
    obs: Vec<f32>,
    /// Joint actions `[T, 2N]` (noisy, clipped to [−1, 1]).
    actions: Vec<f32>,
    /// Rewards `[T, N]`.
    rewards: Vec<f32>,
    /// Each robot's neighbour slots at ticks 0..=T, `[T + 1, N·k]` (−1 = absent); empty
    /// unless the critic sees the neighbours' actions.
    neighbours: Vec<f32>,
    ticks: usize,
    returns: Vec<f32>,
    arrived: usize,
    contacts: u64,
}

/// What the rounds since the last report did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Progress {
    /// Rounds done in total.
    pub round: u64,
    /// Transitions collected in total.
    pub env_steps: u64,
    /// Updates done in total.
    pub updates: u64,
    /// Mean return of one robot's episode.
    pub mean_return: f64,
    /// Fraction of robot episodes that arrived at Dp.
    pub success_rate: f64,
    /// Contacts per robot episode.
    pub contacts_per_trip: f64,
    /// Mean critic loss of the updates (None before learning starts).
    pub critic_loss: Option<f64>,
    /// Updates per second of wall time.
    pub updates_per_s: f64,
    /// Transitions per second of wall time.
    pub env_steps_per_s: f64,
    /// Exploration noise now.
    pub noise: f32,
}

#[derive(Default)]
struct Window {
    trips: u64,
    return_sum: f64,
    arrived: u64,
    contacts: u64,
    loss_sum: f64,
    loss_n: u64,
    updates: u64,
    env_steps: u64,
}

/// The trainer: learner, replay buffer, environments and their counters.
pub struct Trainer {
    cfg: Config,
    seed: u64,
    threads: usize,
    learner: super::Maddpg,
    replay: ReplayBuffer,
    env_rngs: Vec<MaddpgRng>,
    pool: Arc<ScenarioPool>,
    select_pool: Arc<ScenarioPool>,
    candidates: Vec<Candidate>,
    last_select: u64,
    round: u64,
    env_steps: u64,
    window: Window,
}

impl Trainer {
    /// A fresh trainer for `cfg` (its `[train]` table) and `seed`, acting on `threads` threads.
    pub fn new(cfg: &Config, seed: u64, threads: usize) -> Result<Self, TrainError> {
        cfg.train.validate()?;
        let t = &cfg.train;
        let layout = AgentLayout::uniform(cfg.hunters, t.observation.obs_dim())?;
        let k = critic_neighbours(t);
        let learner = super::Maddpg::with_neighbours(t.learner.clone(), layout.clone(), seed, k)?;
        let replay = ReplayBuffer::with_neighbours(layout, t.learner.buffer_capacity, seed, k)?;
        let env_rngs = (0..t.envs)
            .map(|e| seeded_rng(seed, ENV_STREAM + e as u64))
            .collect();
        let pool = Arc::new(ScenarioPool::from_hunts(cfg, seed, t.hunts, threads)?);
        let select_pool = Arc::new(selection_pool(cfg, threads)?);
        Ok(Self {
            cfg: cfg.clone(),
            seed,
            threads: threads.max(1),
            learner,
            replay,
            env_rngs,
            pool,
            select_pool,
            candidates: Vec::new(),
            last_select: 0,
            round: 0,
            env_steps: 0,
            window: Window::default(),
        })
    }

    /// Continues the newest loadable checkpoint in `dir`. `cfg` and `seed`, when given, must
    /// equal the checkpoint's (otherwise the checkpoint's are used). Returns the trainer and
    /// the newer checkpoints that were skipped as unloadable.
    pub fn resume(
        dir: &Path,
        cfg: Option<&Config>,
        seed: Option<u64>,
        threads: usize,
    ) -> Result<(Self, Vec<String>), TrainError> {
        let loaded = load_latest(dir, OBS_LAYOUT_VERSION)?;
        let path = loaded.path.clone();
        let state: TrainState =
            serde_json::from_value(loaded.extra.clone()).map_err(|e| TrainError::BadState {
                path: path.clone(),
                reason: format!("no trainer state ({e})"),
            })?;
        if state.version != TRAIN_STATE_VERSION {
            return Err(TrainError::BadState {
                path,
                reason: format!(
                    "trainer state version {}, this build reads {TRAIN_STATE_VERSION}",
                    state.version
                ),
            });
        }
        if let Some(s) = seed
            && s != state.seed
        {
            return Err(TrainError::ResumeMismatch {
                path,
                what: "--seed".into(),
                stored: state.seed.to_string(),
                given: s.to_string(),
            });
        }
        if let Some(c) = cfg
            && *c != state.config
        {
            let (what, stored, given) = first_difference(&state.config, c);
            return Err(TrainError::ResumeMismatch {
                path,
                what: format!("config key `{what}`"),
                stored,
                given,
            });
        }
        let cfg = state.config.clone();
        cfg.train.validate()?;
        let replay = loaded.replay.ok_or_else(|| TrainError::BadState {
            path: path.clone(),
            reason: "it holds no replay buffer".into(),
        })?;
        if state.env_rngs.len() != cfg.train.envs {
            return Err(TrainError::BadState {
                path,
                reason: format!(
                    "{} environment generators for {} environments",
                    state.env_rngs.len(),
                    cfg.train.envs
                ),
            });
        }
        let env_rngs = state
            .env_rngs
            .iter()
            .map(RngState::restore)
            .collect::<Result<Vec<_>, _>>()?;
        if *loaded.learner.config() != cfg.train.learner {
            return Err(TrainError::BadState {
                path,
                reason: "the learner's hyperparameters differ from the stored config".into(),
            });
        }
        let k = critic_neighbours(&cfg.train);
        if loaded.learner.neighbours() != k || replay.neighbours_per_agent() != k {
            return Err(TrainError::BadState {
                path,
                reason: format!(
                    "the critic sees {} neighbours' actions and the buffer holds {}; the \
                     config says {k}",
                    loaded.learner.neighbours(),
                    replay.neighbours_per_agent()
                ),
            });
        }
        let pool = Arc::new(ScenarioPool::from_hunts(
            &cfg,
            state.seed,
            cfg.train.hunts,
            threads,
        )?);
        let select_pool = Arc::new(selection_pool(&cfg, threads)?);
        Ok((
            Self {
                cfg,
                seed: state.seed,
                threads: threads.max(1),
                learner: loaded.learner,
                replay,
                env_rngs,
                pool,
                select_pool,
                candidates: state.candidates,
                last_select: state.last_select,
                round: state.round,
                env_steps: state.env_steps,
                window: Window::default(),
            },
            loaded.skipped,
        ))
    }

    /// The configuration being trained.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.learner.updates()
    }

    /// Transitions collected so far.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Rounds done so far.
    pub fn rounds(&self) -> u64 {
        self.round
    }

    /// The learner.
    pub fn learner(&self) -> &super::Maddpg {
        &self.learner
    }

    /// Plays one round and runs the updates it makes due (see the module doc).
    pub fn round(&mut self) -> Result<(), TrainError> {
        let n = self.learner.layout().n_agents();
        let actors = (0..n)
            .map(|i| self.learner.actor(i))
            .collect::<Result<Vec<_>, _>>()?;
        let noise = self.cfg.train.noise(self.env_steps);
        let records = self.play(&actors, noise)?;
        let d = self.learner.layout().joint_obs_dim();
        let done = vec![false; n];
        let learner_cfg = self.cfg.train.learner.clone();
        let w = n * self.learner.neighbours();
        for rec in &records {
            for t in 0..rec.ticks {
                let tr = Transition {
                    obs: &rec.obs[t * d..(t + 1) * d],
                    actions: &rec.actions[t * n * ACTION_DIM..(t + 1) * n * ACTION_DIM],
                    rewards: &rec.rewards[t * n..(t + 1) * n],
                    next_obs: &rec.obs[(t + 1) * d..(t + 2) * d],
                    // Time-limit ends are truncations: bootstrap (see the `task` module doc).
                    done: &done,
                };
                if w > 0 {
                    self.replay.push_with_neighbours(
                        &tr,
                        &rec.neighbours[t * w..(t + 1) * w],
                        &rec.neighbours[(t + 1) * w..(t + 2) * w],
                    )?;
                } else {
                    self.replay.push(&tr)?;
                }
                self.env_steps += 1;
                self.window.env_steps += 1;
                if learner_cfg.should_update(self.env_steps, self.replay.len()) {
                    let stats = self.learner.update(&mut self.replay)?;
                    let mean = stats.critic_loss.iter().map(|&l| l as f64).sum::<f64>()
                        / stats.critic_loss.len().max(1) as f64;
                    self.window.loss_sum += mean;
                    self.window.loss_n += 1;
                    self.window.updates += 1;
                }
            }
            self.window.trips += rec.returns.len() as u64;
            self.window.return_sum += rec.returns.iter().map(|&r| r as f64).sum::<f64>();
            self.window.arrived += rec.arrived as u64;
            self.window.contacts += rec.contacts;
        }
        self.round += 1;
        Ok(())
    }

    /// Every environment's episode, in environment order, played on the worker threads.
    fn play(&mut self, actors: &[Actor], noise: f32) -> Result<Vec<EpisodeRecord>, TrainError> {
        let envs = self.env_rngs.len();
        let per = envs.div_ceil(self.threads);
        let pool = &*self.pool;
        let cfg = &self.cfg;
        let results: Vec<Result<Vec<EpisodeRecord>, TrainError>> = std::thread::scope(|s| {
            let handles: Vec<_> = self
                .env_rngs
                .chunks_mut(per)
                .map(|chunk| {
                    s.spawn(move || {
                        chunk
                            .iter_mut()
                            .map(|rng| play_episode(cfg, pool, actors, noise, rng))
                            .collect::<Result<Vec<_>, _>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(TrainError::BadState {
                            path: PathBuf::new(),
                            reason: "an environment thread panicked".into(),
                        })
                    })
                })
                .collect()
        });
        let mut out = Vec::with_capacity(envs);
        for r in results {
            out.extend(r?);
        }
        Ok(out)
    }

    /// What the rounds since the last call did; `elapsed_s` is their wall time.
    pub fn take_progress(&mut self, elapsed_s: f64) -> Progress {
        let w = std::mem::take(&mut self.window);
        let per = |v: f64, n: u64| if n == 0 { 0.0 } else { v / n as f64 };
        let rate = |v: u64| {
            if elapsed_s > 0.0 {
                v as f64 / elapsed_s
            } else {
                0.0
            }
        };
        Progress {
            round: self.round,
            env_steps: self.env_steps,
            updates: self.learner.updates(),
            mean_return: per(w.return_sum, w.trips),
            success_rate: per(w.arrived as f64, w.trips),
            contacts_per_trip: per(w.contacts as f64, w.trips),
            critic_loss: (w.loss_n > 0).then(|| w.loss_sum / w.loss_n as f64),
            updates_per_s: rate(w.updates),
            env_steps_per_s: rate(w.env_steps),
            noise: self.cfg.train.noise(self.env_steps),
        }
    }

    /// Writes a checkpoint of the whole trainer into `dir` (keeping the newest
    /// `train.keep_checkpoints`); returns the sidecar's path.
    pub fn checkpoint(&self, dir: &Path) -> Result<PathBuf, TrainError> {
        let state = TrainState {
            version: TRAIN_STATE_VERSION,
            seed: self.seed,
            round: self.round,
            env_steps: self.env_steps,
            env_rngs: self.env_rngs.iter().map(RngState::capture).collect(),
            config: self.cfg.clone(),
            candidates: self.candidates.clone(),
            last_select: self.last_select,
        };
        let extra = serde_json::to_value(&state).map_err(|source| MaddpgError::Json {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(save_checkpoint_with(
            dir,
            &self.learner,
            Some(&self.replay),
            self.env_steps,
            OBS_LAYOUT_VERSION,
            self.cfg.train.keep_checkpoints,
            &extra,
        )?)
    }

    fn selection_set(&self) -> EvalSet<'_> {
        EvalSet::new(
            &self.select_pool,
            self.cfg.train.select_seed,
            &self.cfg,
            self.cfg.train.random_dp_fraction,
            // Path ratios need the free-space grids: only when the rule caps them.
            self.cfg.train.select_max_path_ratio > 0.0,
        )
    }

    /// Scores every distinct actor (every agent's; the one actor of a shared learner) as the
    /// planner of all robots on the selection episodes.
    pub fn score_agents(&self) -> Result<Vec<PlannerScore>, TrainError> {
        let spec = &self.cfg.train.observation;
        let set = self.selection_set();
        let mut out = Vec::new();
        for i in 0..self.learner.agents().len() {
            let policy = Arc::new(Policy::from_actor(
                self.learner.actor(i)?,
                spec.clone(),
                self.meta(i, None),
                PathBuf::from("<in memory>"),
            )?);
            let make = || -> Box<dyn Planner> { Box::new(MaddpgPlanner::new(policy.clone())) };
            let s = score_planner(
                &set,
                &self.cfg,
                self.cfg.train.select_episodes as u64,
                self.threads,
                "maddpg",
                &make,
            );
            out.push(s);
        }
        Ok(out)
    }

    /// Collisions per hunt of `cfg`'s planner on the selection hunts (`select_hunts` hunts
    /// from seed `select_seed`, as `swarm eval --seed select_seed` plays them).
    fn hunt_collisions(&self, cfg: &Config) -> Result<f64, TrainError> {
        let t = &self.cfg.train;
        let (report, _) = evaluate(
            cfg,
            t.select_seed,
            t.select_hunts as u64,
            self.threads,
            &|_| {},
        )?;
        Ok(report.collisions_per_hunt)
    }

    /// A baseline planner's success rate and contacts per episode on the selection episodes.
    pub fn score_baseline(&self, kind: PlannerKind) -> (f64, f64) {
        let mut cfg = self.cfg.clone();
        cfg.planner = kind;
        let make = || make_planner(&cfg);
        let s = score_planner(
            &self.selection_set(),
            &cfg,
            self.cfg.train.select_episodes as u64,
            self.threads,
            kind.name(),
            &make,
        );
        (s.success_rate, s.contacts_per_episode)
    }

    /// The candidates scored so far, oldest first.
    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    /// Whether `select_every` updates have passed since the last scoring of candidates.
    pub fn selection_due(&self) -> bool {
        let every = self.cfg.train.select_every;
        every > 0 && self.updates() / every > self.last_select / every
    }

    /// Scores every agent's actor now and keeps each as a candidate policy file in
    /// `dir/candidates/` (nothing happens if this update count was scored already). Returns
    /// each agent's score.
    pub fn add_candidates(&mut self, dir: &Path) -> Result<Vec<(f64, f64)>, TrainError> {
        let pairs = |v: &[PlannerScore]| -> Vec<(f64, f64)> {
            v.iter()
                .map(|s| (s.success_rate, s.contacts_per_episode))
                .collect()
        };
        let updates = self.updates();
        let scores = self.score_agents()?;
        self.last_select = updates;
        if self.candidates.iter().any(|c| c.updates == updates) {
            return Ok(pairs(&scores));
        }
        let cdir = dir.join(CANDIDATES_DIR);
        std::fs::create_dir_all(&cdir).map_err(|e| MaddpgError::Io {
            path: cdir.clone(),
            source: e,
        })?;
        for (i, score) in scores.iter().enumerate() {
            let file =
                PathBuf::from(CANDIDATES_DIR).join(format!("u{updates:07}-agent{i}.safetensors"));
            save_policy(
                &dir.join(&file),
                &self.learner.actor(i)?,
                &self.meta(i, Some(format!("swarm train candidate, {updates} updates"))),
            )?;
            let hunt_collisions = if self.cfg.train.select_hunts > 0 {
                let mut cfg = self.cfg.clone();
                cfg.planner = PlannerKind::Maddpg;
                cfg.maddpg.policy = Some(dir.join(&file));
                Some(self.hunt_collisions(&cfg)?)
            } else {
                None
            };
            self.candidates.push(Candidate {
                updates,
                env_steps: self.env_steps,
                agent: i,
                success_rate: score.success_rate,
                contacts_per_episode: score.contacts_per_episode,
                path_ratio: score.path_ratio,
                hunt_collisions,
                file,
            });
        }
        Ok(pairs(&scores))
    }

    fn meta(&self, agent: usize, source: Option<String>) -> PolicyMeta {
        PolicyMeta {
            agent,
            step: self.env_steps,
            layout_version: OBS_LAYOUT_VERSION,
            observation: Some(self.cfg.train.observation.clone()),
            source,
        }
    }

    /// Scores the final actors as candidates ([`Trainer::add_candidates`] into `dir`), picks
    /// the shipped one ([`choose_candidate`]) and saves it as the policy file `path`
    /// (+ sidecar), recording `source` (how it was made).
    pub fn save_best_policy(
        &mut self,
        dir: &Path,
        path: &Path,
        source: &str,
    ) -> Result<Selection, TrainError> {
        let final_scores = self.add_candidates(dir)?;
        let straight = self.score_baseline(PlannerKind::Straight);
        let apf = self.score_baseline(PlannerKind::Apf);
        let t = &self.cfg.train;
        let apf_hunt_collisions = if t.select_hunts > 0 {
            let mut cfg = self.cfg.clone();
            cfg.planner = PlannerKind::Apf;
            Some(self.hunt_collisions(&cfg)?)
        } else {
            None
        };
        let rule = SelectRule {
            margin: t.select_margin as f64,
            straight_success: straight.0,
            max_path_ratio: t.select_max_path_ratio as f64,
            apf_contacts: apf.1,
            apf_hunt_collisions,
        };
        let chosen =
            choose_candidate(&self.candidates, &rule).ok_or_else(|| TrainError::BadState {
                path: dir.to_path_buf(),
                reason: "no candidate policy was scored".into(),
            })?;
        let c = self.candidates[chosen].clone();
        let (actor, mut meta) = load_policy(&dir.join(&c.file), OBS_LAYOUT_VERSION)?;
        meta.source = Some(source.to_string());
        // The candidate was trained and scored with the training spec; the shipped file acts
        // with its bound as well (`train.ship_lateral_radius`).
        meta.observation = Some(t.shipped_observation());
        if let Some(parent) = path.parent()
            && !parent.as_os_str().is_empty()
        {
            std::fs::create_dir_all(parent).map_err(|e| MaddpgError::Io {
                path: parent.to_path_buf(),
                source: e,
            })?;
        }
        save_policy(path, &actor, &meta)?;
        Ok(Selection {
            chosen: c,
            final_scores,
            straight,
            apf,
            rule,
        })
    }
}

/// What the selection shipped, and what it compared.
#[derive(Debug, Clone, Serialize)]
pub struct Selection {
    /// The shipped candidate.
    pub chosen: Candidate,
    /// The final actors' scores, by agent: success rate, contacts per episode.
    pub final_scores: Vec<(f64, f64)>,
    /// `straight`'s score on the selection episodes.
    pub straight: (f64, f64),
    /// `apf`'s score on the selection episodes.
    pub apf: (f64, f64),
    /// What the rule compared (APF's collisions per hunt when hunts were scored).
    pub rule: SelectRule,
}

/// The pool of the selection episodes: that of `swarm eval planner --seed select_seed
/// --episodes select_episodes`.
fn selection_pool(cfg: &Config, threads: usize) -> Result<ScenarioPool, TrainError> {
    let t = &cfg.train;
    Ok(ScenarioPool::from_hunts(
        cfg,
        t.select_seed,
        eval_hunts(t.select_episodes as u64),
        threads,
    )?)
}

/// What `swarm train` asks for.
#[derive(Debug, Clone)]
pub struct TrainRun {
    /// The configuration; `None` on `--resume` without `--config`/`--envs` (the checkpoint's
    /// is used). A fresh run without one trains `Config::default()`.
    pub cfg: Option<Config>,
    /// The seed; `None`: 0 for a fresh run, the checkpoint's on resume.
    pub seed: Option<u64>,
    /// Train until at least this many updates are done (checked at round boundaries).
    pub updates: u64,
    /// Checkpoint directory.
    pub out: PathBuf,
    /// Where the policy goes [default: `out/planner.safetensors`].
    pub policy_out: Option<PathBuf>,
    /// Continue the newest checkpoint in `out`.
    pub resume: bool,
    /// Threads that play the environments.
    pub threads: usize,
    /// How the run was started (stored in the policy sidecar).
    pub source: String,
    /// Seconds between progress reports.
    pub progress_every_s: f64,
}

/// What a finished `swarm train` did.
#[derive(Debug, Clone, Serialize)]
pub struct TrainReport {
    /// The run's seed.
    pub seed: u64,
    /// Rounds played in total.
    pub rounds: u64,
    /// Transitions collected in total.
    pub env_steps: u64,
    /// Updates done in total.
    pub updates: u64,
    /// Wall time of this invocation, seconds (pool building, training, selection, saving).
    pub wall_time_s: f64,
    /// Wall time of this invocation's rounds alone, seconds.
    pub train_time_s: f64,
    /// The checkpoint written last.
    pub checkpoint: PathBuf,
    /// Checkpoints skipped on resume because they did not load.
    pub skipped: Vec<String>,
    /// The policy file written.
    pub policy: PathBuf,
    /// The agent whose actor was shipped.
    pub agent: usize,
    /// Each final agent's selection score: success rate, contacts per episode.
    pub agent_scores: Vec<(f64, f64)>,
    /// The shipped candidate and the baselines' scores on the selection episodes.
    pub selection: Selection,
    /// Every candidate scored, oldest first (the learning curve on the selection episodes).
    pub candidates: Vec<Candidate>,
    /// The last progress report.
    pub last: Progress,
}

/// Runs `swarm train`: a fresh run or a resumed one, up to `run.updates` updates, with a
/// checkpoint every `train.checkpoint_every` rounds and at the end, then the policy file.
/// `on_progress` is called every `run.progress_every_s` seconds and once at the end.
pub fn run(
    run: &TrainRun,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<TrainReport, TrainError> {
    let start = Instant::now();
    let has_checkpoints = run.out.is_dir()
        && !super::list_checkpoints(&run.out)
            .map(|v| v.is_empty())
            .unwrap_or(true);
    let (mut trainer, skipped) = if run.resume {
        Trainer::resume(&run.out, run.cfg.as_ref(), run.seed, run.threads)?
    } else {
        if has_checkpoints {
            return Err(TrainError::AlreadyStarted {
                dir: run.out.clone(),
            });
        }
        let cfg = run.cfg.clone().unwrap_or_default();
        (
            Trainer::new(&cfg, run.seed.unwrap_or(0), run.threads)?,
            Vec::new(),
        )
    };
    let mut last_print = Instant::now();
    let mut train_time = 0.0;
    let every = trainer.cfg.train.checkpoint_every;
    let mut checkpoint = None;
    while trainer.updates() < run.updates {
        let t0 = Instant::now();
        trainer.round()?;
        train_time += t0.elapsed().as_secs_f64();
        if trainer.selection_due() {
            trainer.add_candidates(&run.out)?;
        }
        if trainer.rounds().is_multiple_of(every) {
            checkpoint = Some(trainer.checkpoint(&run.out)?);
        }
        if last_print.elapsed().as_secs_f64() >= run.progress_every_s {
            let p = trainer.take_progress(last_print.elapsed().as_secs_f64());
            on_progress(&p);
            last_print = Instant::now();
        }
    }
    let checkpoint = match checkpoint {
        Some(c) if trainer.rounds().is_multiple_of(every) => c,
        _ => trainer.checkpoint(&run.out)?,
    };
    let last = trainer.take_progress(last_print.elapsed().as_secs_f64());
    on_progress(&last);
    let policy = run
        .policy_out
        .clone()
        .unwrap_or_else(|| run.out.join("planner.safetensors"));
    let selection = trainer.save_best_policy(&run.out, &policy, &run.source)?;
    Ok(TrainReport {
        seed: trainer.seed(),
        rounds: trainer.rounds(),
        env_steps: trainer.env_steps(),
        updates: trainer.updates(),
        wall_time_s: start.elapsed().as_secs_f64(),
        train_time_s: train_time,
        checkpoint,
        skipped,
        policy,
        agent: selection.chosen.agent,
        agent_scores: selection.final_scores.clone(),
        candidates: trainer.candidates().to_vec(),
        selection,
        last,
    })
}

/// Neighbours whose actions the critic sees under `t`: the observation's neighbour count
/// with `critic_neighbour_actions`, else 0.
fn critic_neighbours(t: &TrainConfig) -> usize {
    if t.learner.critic_neighbour_actions {
        t.observation.neighbours
    } else {
        0
    }
}

/// One environment's episode with the current actors and exploration noise `noise`.
fn play_episode(
    cfg: &Config,
    pool: &ScenarioPool,
    actors: &[Actor],
    noise: f32,
    rng: &mut MaddpgRng,
) -> Result<EpisodeRecord, TrainError> {
    let t = &cfg.train;
    let w = &cfg.world;
    let reach = w.max_speed * w.tick_dt * w.ticks_per_iteration as f32;
    let sc = pool.draw(rng, t.random_dp_fraction, reach, cfg.hfc.clearance);
    let mut ep = Episode::new(&pool.maps()[sc.map], &sc, w);
    let n = ep.robots();
    let ticks = w.ticks_per_iteration as usize;
    let d = t.observation.obs_dim();
    let mut rec = EpisodeRecord {
        obs: Vec::with_capacity((ticks + 1) * n * d),
        actions: Vec::with_capacity(ticks * n * ACTION_DIM),
        rewards: Vec::with_capacity(ticks * n),
        neighbours: Vec::new(),
        ticks,
        returns: Vec::new(),
        arrived: 0,
        contacts: 0,
    };
    let mut one = Vec::with_capacity(d);
    let with_neighbours = critic_neighbours(t) > 0;
    let observe_all = |ep: &mut Episode<'_>, rec: &mut EpisodeRecord, one: &mut Vec<f32>| {
        for i in 0..n {
            if with_neighbours {
                ep.observe_with_neighbours(&t.observation, i, one, &mut rec.neighbours);
            } else {
                ep.observe(&t.observation, i, one);
            }
            rec.obs.extend_from_slice(one);
        }
    };
    observe_all(&mut ep, &mut rec, &mut one);
    let mut velocities = vec![Vec2::ZERO; n];
    let mut filter = FilterScratch::default();
    for tick in 0..ticks {
        let base = tick * n * d;
        for i in 0..n {
            let o = &rec.obs[base + i * d..base + (i + 1) * d];
            let mut a = actors[i].act(o)?;
            for v in &mut a {
                *v = (*v + noise * standard_normal(rng)).clamp(-1.0, 1.0);
            }
            rec.actions.extend_from_slice(&a);
            velocities[i] = command_velocity_filtered(
                a,
                &ep.planner_input(i),
                &t.observation,
                ep.body_velocities(),
                &mut filter,
            );
        }
        let out = ep.step(&velocities, &t.reward);
        rec.rewards.extend_from_slice(&out.rewards);
        observe_all(&mut ep, &mut rec, &mut one);
    }
    rec.returns = ep.returns().to_vec();
    rec.arrived = ep.arrived_at().iter().filter(|a| a.is_some()).count();
    rec.contacts = ep.contacts().iter().map(|&c| c as u64).sum();
    Ok(rec)
}

/// The first key (dotted path) where two configs differ, with both values as JSON.
fn first_difference(a: &Config, b: &Config) -> (String, String, String) {
    fn walk(
        path: &str,
        a: &serde_json::Value,
        b: &serde_json::Value,
    ) -> Option<(String, String, String)> {
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                for k in keys {
                    let null = serde_json::Value::Null;
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    if let Some(d) = walk(&p, x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null))
                    {
                        return Some(d);
                    }
                }
                None
            }
            _ if a != b => Some((path.to_string(), a.to_string(), b.to_string())),
            _ => None,
        }
    }
    let (va, vb) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    walk("", &va, &vb).unwrap_or_else(|| ("?".into(), String::new(), String::new()))
}

impl hfc_core::failure::Failure for TrainError {
    fn exit_code(&self) -> i32 {
        hfc_core::failure::exit_code(self.is_bad_input())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TrainConfig;
    use hfc_core::maddpg::task::ObservationSpec;

    /// A tiny config: two envs, small networks, learning after 64 transitions.
    pub(crate) fn tiny() -> Config {
        let mut cfg = Config::default();
        cfg.world.max_iterations = 20;
        let t = &mut cfg.train;
        t.envs = 2;
        t.hunts = 2;
        t.select_episodes = 4;
        t.learner.batch_size = 16;
        t.learner.buffer_capacity = 500;
        t.learner.learning_starts = 64;
        t.learner.update_every = 10;
        t.learner.actor_hidden = vec![16];
        t.learner.critic_hidden = vec![16];
        cfg
    }

    fn bits(t: &Trainer) -> Vec<(String, Vec<u32>)> {
        t.learner()
            .all_vars()
            .into_iter()
            .map(|(n, v)| {
                let vals: Vec<f32> = v.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                (n, vals.into_iter().map(f32::to_bits).collect())
            })
            .collect()
    }

    #[test]
    fn neighbour_critic_resumes_exactly_and_records_the_observed_neighbours() {
        let mut cfg = tiny();
        cfg.train.learner.shared = true;
        cfg.train.learner.critic_neighbour_actions = true;
        let k = cfg.train.observation.neighbours;
        let mut a = Trainer::new(&cfg, 5, 1).unwrap();
        assert_eq!(a.learner().neighbours(), k);
        let d = cfg.train.observation.obs_dim();
        assert_eq!(
            a.learner().agents()[0].critic.sizes()[0],
            d + ACTION_DIM * (k + 1)
        );
        // The recorded slots are the robots the observation holds, in its order: slot s of
        // robot i present exactly when o_i's neighbour entry s is, and never robot i.
        const NW: usize = 5; // values per neighbour entry (`task` module doc)
        let mut rng = seeded_rng(5, ENV_STREAM);
        let actors = vec![a.learner().actor(0).unwrap(); cfg.hunters];
        let rec = play_episode(&cfg, &a.pool, &actors, 0.3, &mut rng).unwrap();
        let n = cfg.hunters;
        assert_eq!(rec.neighbours.len(), (rec.ticks + 1) * n * k);
        let first = d - k * NW;
        let mut present = 0;
        let rows = rec.obs.chunks_exact(d).zip(rec.neighbours.chunks_exact(k));
        for (r, (row, slots)) in rows.enumerate() {
            for (s, &j) in slots.iter().enumerate() {
                let entry = &row[first + s * NW..];
                assert_eq!(entry[0] == 1.0, j >= 0.0, "slot {s}: {j}");
                assert_ne!(j, (r % n) as f32, "a robot is not its own neighbour");
                present += usize::from(j >= 0.0);
            }
        }
        assert!(present > 0, "no neighbour was ever observed");
        // The same observations as without recording, float for float.
        let mut plain = cfg.clone();
        plain.train.learner.critic_neighbour_actions = false;
        let mut rng = seeded_rng(5, ENV_STREAM);
        let p = Trainer::new(&plain, 5, 1).unwrap();
        let rec2 = play_episode(&plain, &p.pool, &actors, 0.3, &mut rng).unwrap();
        assert_eq!(rec.obs, rec2.obs);
        assert!(rec2.neighbours.is_empty());

        for _ in 0..8 {
            a.round().unwrap();
        }
        assert!(a.updates() > 0, "learning never started");
        let mut b = Trainer::new(&cfg, 5, 2).unwrap();
        for _ in 0..5 {
            b.round().unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        b.checkpoint(dir.path()).unwrap();
        drop(b);
        let (mut b, _) = Trainer::resume(dir.path(), Some(&cfg), Some(5), 2).unwrap();
        assert_eq!(b.learner().neighbours(), k);
        for _ in 0..3 {
            b.round().unwrap();
        }
        assert_eq!(a.updates(), b.updates());
        assert_eq!(bits(&a), bits(&b));
        // The option trains other weights than the plain shared critic.
        let mut c = Trainer::new(&plain, 5, 1).unwrap();
        for _ in 0..8 {
            c.round().unwrap();
        }
        let actor = |t: &Trainer| t.learner().actor(0).unwrap();
        assert_ne!(actor(&a), actor(&c));
        // Without `shared` the option is refused.
        let mut bad = cfg.clone();
        bad.train.learner.shared = false;
        assert!(Trainer::new(&bad, 5, 1).is_err());
    }

    #[test]
    fn resume_continues_exactly_and_threads_do_not_matter() {
        let cfg = tiny();
        let mut a = Trainer::new(&cfg, 5, 1).unwrap();
        for _ in 0..8 {
            a.round().unwrap();
        }
        assert!(a.updates() > 0, "learning never started");
        let mut b = Trainer::new(&cfg, 5, 2).unwrap();
        for _ in 0..5 {
            b.round().unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        b.checkpoint(dir.path()).unwrap();
        drop(b);
        let (mut b, skipped) = Trainer::resume(dir.path(), Some(&cfg), Some(5), 2).unwrap();
        assert!(skipped.is_empty());
        assert_eq!(b.rounds(), 5);
        for _ in 0..3 {
            b.round().unwrap();
        }
        assert_eq!(a.env_steps(), b.env_steps());
        assert_eq!(a.updates(), b.updates());
        assert_eq!(bits(&a), bits(&b));

        let mut other = cfg.clone();
        other.train.reward.contact = 0.7;
        match Trainer::resume(dir.path(), Some(&other), None, 1) {
            Err(TrainError::ResumeMismatch { what, .. }) => {
                assert!(what.contains("train.reward.contact"), "{what}")
            }
            Err(e) => panic!("expected a mismatch, got {e}"),
            Ok(_) => panic!("expected a mismatch"),
        }
        assert!(matches!(
            Trainer::resume(dir.path(), None, Some(6), 1),
            Err(TrainError::ResumeMismatch { .. })
        ));
    }

    #[test]
    fn selection_ships_fewest_contacts_within_the_margin() {
        let c = |updates, success_rate, contacts_per_episode| Candidate {
            updates,
            env_steps: 0,
            agent: 0,
            success_rate,
            contacts_per_episode,
            path_ratio: Some(1.0),
            hunt_collisions: None,
            file: PathBuf::new(),
        };
        let rule = |margin, straight_success| SelectRule {
            margin,
            straight_success,
            ..SelectRule::default()
        };
        let cands = [
            c(1, 0.80, 1.2),
            c(2, 0.79, 0.2),
            c(3, 0.76, 0.1),
            c(4, 0.79, 0.2),
        ];
        // Margin 0: the highest success.
        assert_eq!(choose_candidate(&cands, &rule(0.0, 0.5)), Some(0));
        // Margin 2 points: fewest contacts among 0.78..; the earlier of a tie.
        assert_eq!(choose_candidate(&cands, &rule(0.02, 0.5)), Some(1));
        // A wide margin never goes below straight's success when the best reaches it ...
        assert_eq!(choose_candidate(&cands, &rule(0.5, 0.78)), Some(1));
        assert_eq!(choose_candidate(&cands, &rule(0.5, 0.5)), Some(2));
        // ... and is the only floor when none does.
        assert_eq!(choose_candidate(&cands, &rule(0.05, 0.9)), Some(2));
        assert_eq!(choose_candidate(&[], &rule(0.0, 0.0)), None);
    }

    #[test]
    fn selection_with_hunts_weighs_both_against_apf_and_caps_the_path() {
        let c = |success_rate, contacts_per_episode, path, hunt| Candidate {
            updates: 0,
            env_steps: 0,
            agent: 0,
            success_rate,
            contacts_per_episode,
            path_ratio: Some(path),
            hunt_collisions: Some(hunt),
            file: PathBuf::new(),
        };
        let cands = [
            c(0.80, 0.10, 1.05, 2.0), // 0.5 + 1.0 = 1.5 of APF
            c(0.80, 0.16, 1.05, 0.8), // 0.8 + 0.4 = 1.2 of APF
            c(0.80, 0.02, 1.30, 0.2), // best cost, but a long path
        ];
        let mut rule = SelectRule {
            margin: 0.02,
            straight_success: 0.7,
            max_path_ratio: 0.0,
            apf_contacts: 0.2,
            apf_hunt_collisions: Some(2.0),
        };
        assert_eq!(choose_candidate(&cands, &rule), Some(2));
        rule.max_path_ratio = 1.1;
        assert_eq!(choose_candidate(&cands, &rule), Some(1));
        // No hunts scored: planner contacts alone.
        rule.apf_hunt_collisions = None;
        assert_eq!(choose_candidate(&cands, &rule), Some(0));
        // The cap is ignored when no candidate within it passes the success floor.
        rule.max_path_ratio = 1.01;
        assert_eq!(choose_candidate(&cands, &rule), Some(2));
    }

    #[test]
    fn ship_lateral_radius_bounds_only_the_shipped_file() {
        let mut cfg = tiny();
        cfg.train.ship_lateral_radius = 0.75;
        let mut t = Trainer::new(&cfg, 3, 1).unwrap();
        for _ in 0..3 {
            t.round().unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        let shipped = dir.path().join("shipped.safetensors");
        let sel = t.save_best_policy(dir.path(), &shipped, "test").unwrap();
        let (actor, meta) = load_policy(&shipped, OBS_LAYOUT_VERSION).unwrap();
        let spec = meta.observation.unwrap();
        assert_eq!(spec.lateral_radius, 0.75);
        assert_eq!(
            ObservationSpec {
                lateral_radius: 0.0,
                ..spec
            },
            cfg.train.observation,
            "only the bound is added"
        );
        // The candidate it came from was saved and scored with the training spec, and the
        // weights are the candidate's.
        let (cand, cmeta) =
            load_policy(&dir.path().join(&sel.chosen.file), OBS_LAYOUT_VERSION).unwrap();
        assert_eq!(cmeta.observation.unwrap(), cfg.train.observation);
        let probe = vec![0.3f32; cfg.train.observation.obs_dim()];
        assert_eq!(actor.act(&probe).unwrap(), cand.act(&probe).unwrap());

        let mut both = cfg.train.clone();
        both.observation.lateral_radius = 1.0;
        assert!(matches!(both.validate(),
            Err(ConfigError::Invalid { key, .. }) if key == "train.ship_lateral_radius"));
    }

    #[test]
    fn noise_decays_by_transitions_and_config_is_checked() {
        let t = TrainConfig::default();
        assert_eq!(t.noise(0), 0.5);
        assert!((t.noise(200_000) - 0.275).abs() < 1e-6);
        assert!((t.noise(10_000_000) - 0.05).abs() < 1e-6);
        t.validate().unwrap();
        let mut bad = t.clone();
        bad.learner.gamma = 2.0;
        match bad.validate() {
            Err(ConfigError::Invalid { key, .. }) => assert_eq!(key, "train.learner.gamma"),
            other => panic!("{other:?}"),
        }
        let mut bad = t.clone();
        bad.select_seed = 800;
        bad.select_hunts = 300;
        assert!(matches!(bad.validate(),
            Err(ConfigError::Invalid { key, .. }) if key == "train.select_hunts"));
        let mut bad = t.clone();
        bad.select_max_path_ratio = 0.5;
        assert!(matches!(bad.validate(),
            Err(ConfigError::Invalid { key, .. }) if key == "train.select_max_path_ratio"));
        let mut bad = t;
        bad.envs = 0;
        assert!(
            matches!(bad.validate(), Err(ConfigError::Invalid { key, .. }) if key == "train.envs")
        );
    }
}
