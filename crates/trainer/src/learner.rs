//! The online learner: joint transitions from the swarm into the existing MADDPG learner,
//! checkpoints, resume and weights versions. No transport here.
//!
//! - **Start.** With no checkpoint in the directory, every agent's actor (and target actor)
//!   starts as the policy the robots run (`maddpg.policy`, the shipped one by default), so the
//!   first published weights continue what the swarm already does; critics start fresh from
//!   `--seed`. The actor shape is the policy's; the other hyperparameters are
//!   `[train.learner]`. Because the critics start untrained beside trained actors, the first
//!   `critic_warmup` updates step the critics only ([`CRITIC_WARMUP`] unless the config sets
//!   it): an actor step on an untrained critic's gradient undoes the policy (BENCHMARKS.md,
//!   "Online training").
//! - **Learning.** Each joint transition is stored in the replay buffer and
//!   [`MaddpgConfig::should_update`](hfc_learn::MaddpgConfig::should_update) decides, as in
//!   `swarm train`, whether an update is due; the learner thread
//!   ([`crate::learner_thread`]) runs it.
//! - **Checkpoints** go through [`save_checkpoint_with`] (weights first, sidecar last, each
//!   atomic; the newest `keep` kept), with the trainer's counters in `extra`. The replay
//!   buffer is not in them: its rows go to the replay log ([`crate::replay_log`]) as they
//!   arrive, and a checkpoint writes only the rows since the last full segment and records
//!   which files hold the rest, so a checkpoint's cost does not grow with the buffer.
//! - **Resume.** If the directory holds any checkpoint, [`OnlineLearner::open`] loads the
//!   newest one that loads cleanly with its replay files (a half-written one has no sidecar
//!   and is not listed; a damaged one, or one whose replay files are missing or altered, is
//!   skipped and named); if none loads it fails — it never falls back to a fresh learner over
//!   existing checkpoints. A checkpoint of another swarm shape is refused.
//! - **Versions.** [`OnlineLearner::next_version`] is strictly greater than every version
//!   this directory ever published: the version file is written before a version is sent.
//! - **Actor snapshots.** [`OnlineLearner::save_actors`] writes every agent's current actor
//!   as a policy file (`DIR/actors/uUUUUUUUU-agentI.safetensors` and its sidecar, the format
//!   `swarm eval planner --policy` and `maddpg.policy` read), with the observation spec of
//!   the robots' policy: the learning curve of a run is read from these. A snapshot is never
//!   pruned; a resumed run that repeats an update count replaces that snapshot atomically.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::replay_log::{ReplayLog, ReplayManifest};
use hfc_core::config::Config;
use hfc_core::persist;
use hfc_learn::task::OBS_LAYOUT_VERSION;
use hfc_learn::{
    Actor, AgentLayout, Maddpg, ObservationSpec, PolicyMeta, ReplayBuffer, Transition,
    list_checkpoints, load_checkpoint, load_latest, save_checkpoint_with, save_policy,
};
use hfc_runtime::trainer::TrainerError;
use hfc_runtime::trainer::joiner::{JoinStats, JointTransition};
use hfc_runtime::trainer::status::StartInfo;

/// Version of [`TrainerState`].
const STATE_VERSION: u32 = 1;
const VERSION_FILE: &str = "weights.version";
const VERSION_KIND: &str = "trainer-weights-version";
/// Critic-only updates at the start of a fresh online run when `[train.learner]
/// critic_warmup` is unset: the critics fit the task before the actors, which start trained,
/// follow them. Chosen with `scripts/online_curve.sh` (BENCHMARKS.md, "Online training").
pub const CRITIC_WARMUP: u64 = 300;
/// Subdirectory of the actor snapshots ([`OnlineLearner::save_actors`]).
pub const ACTORS_DIR: &str = "actors";

/// The trainer's own counters, stored in every checkpoint's `extra`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TrainerState {
    /// `STATE_VERSION`.
    pub version: u32,
    /// Seed of the learner.
    pub seed: u64,
    /// The joiner's counters.
    pub join: JoinStats,
    /// Newest weights version published before the checkpoint.
    pub weights_version: u64,
    /// Where the replay buffer's rows are ([`crate::replay_log`]); absent in checkpoints
    /// that stored the buffer whole in their weights file.
    #[serde(default)]
    pub replay: Option<ReplayManifest>,
}

/// Learner, replay buffer, counters.
pub struct OnlineLearner {
    learner: Maddpg,
    replay: ReplayBuffer,
    /// The replay buffer's rows on disk, written as they come.
    log: ReplayLog,
    state: TrainerState,
    dir: PathBuf,
    keep: usize,
    start: StartInfo,
    checkpoints: u64,
    joints: u64,
    /// The observation spec written into actor snapshots (the robots' policy's).
    observation: Option<ObservationSpec>,
}

impl OnlineLearner {
    /// Resumes from the newest loadable checkpoint in `dir`, or (only if `dir` holds none)
    /// starts fresh from `initial` (the robots' actor) for `cfg.hunters` agents.
    pub fn open(
        dir: &Path,
        cfg: &Config,
        seed: u64,
        initial: &Actor,
    ) -> Result<Self, TrainerError> {
        std::fs::create_dir_all(dir).map_err(|e| persist::PersistError::Io {
            path: dir.to_path_buf(),
            source: e,
        })?;
        let layout = AgentLayout::uniform(cfg.hunters, initial.obs_dim())?;
        let keep = cfg.train.keep_checkpoints.max(1);
        let existing = list_checkpoints(dir)?;
        let file_version = read_version_file(dir);
        if !existing.is_empty() {
            let mut failures = Vec::new();
            for (_, sidecar) in existing {
                let loaded = match load_checkpoint(&sidecar, OBS_LAYOUT_VERSION) {
                    Ok(l) => l,
                    Err(e) => {
                        failures.push(e.to_string());
                        continue;
                    }
                };
                let mismatch = |reason: String| TrainerError::CheckpointMismatch {
                    path: loaded.path.clone(),
                    reason,
                };
                if *loaded.learner.layout() != layout {
                    return Err(mismatch(format!(
                        "it has observation sizes {:?}, this swarm {:?}",
                        loaded.learner.layout().obs_dims(),
                        layout.obs_dims()
                    )));
                }
                let mut state: TrainerState = serde_json::from_value(loaded.extra.clone())
                    .map_err(|e| mismatch(format!("no trainer state ({e})")))?;
                if state.version != STATE_VERSION {
                    return Err(mismatch(format!("trainer state version {}", state.version)));
                }
                // The replay buffer: stored whole in the weights file (checkpoints before the
                // replay log), or in the replay log's files.
                let restored = match (loaded.replay, &state.replay) {
                    (Some(r), _) => ReplayLog::from_buffer(dir, &r, loaded.step).map(|l| (r, l)),
                    (None, Some(m)) => ReplayLog::restore(dir, &layout, m),
                    (None, None) => return Err(mismatch("it holds no replay buffer".into())),
                };
                let (replay, log) = match restored {
                    Ok(r) => r,
                    Err(e) => {
                        failures.push(format!("{}: {e}", loaded.path.display()));
                        continue;
                    }
                };
                state.weights_version = state.weights_version.max(file_version);
                let start = StartInfo {
                    resumed_from: Some(loaded.path.clone()),
                    resumed_updates: loaded.learner.updates(),
                    resumed_joints: loaded.step,
                    skipped: failures,
                };
                return Ok(Self {
                    joints: loaded.step,
                    learner: loaded.learner,
                    replay,
                    log,
                    state,
                    dir: dir.to_path_buf(),
                    keep,
                    start,
                    checkpoints: 0,
                    observation: None,
                });
            }
            return Err(TrainerError::NoUsableCheckpoint {
                dir: dir.to_path_buf(),
                failures: failures.join("; "),
            });
        }
        let mut learner_cfg = cfg.train.learner.clone();
        let sizes = initial.layer_sizes();
        learner_cfg.actor_hidden = sizes[1..sizes.len() - 1].to_vec();
        learner_cfg.critic_warmup.get_or_insert(CRITIC_WARMUP);
        let mut learner = Maddpg::new(learner_cfg.clone(), layout.clone(), seed)?;
        for i in 0..cfg.hunters {
            learner.load_actor(i, initial)?;
        }
        let log = ReplayLog::new(dir, &layout, 0);
        let replay = ReplayBuffer::new(layout, learner_cfg.buffer_capacity, seed)?;
        Ok(Self {
            learner,
            replay,
            log,
            state: TrainerState {
                version: STATE_VERSION,
                seed,
                join: JoinStats::default(),
                weights_version: file_version,
                replay: None,
            },
            dir: dir.to_path_buf(),
            keep,
            start: StartInfo::default(),
            checkpoints: 0,
            joints: 0,
            observation: None,
        })
    }

    /// Where this run began.
    pub fn start_info(&self) -> &StartInfo {
        &self.start
    }

    /// The joiner counters stored with the checkpoint this run resumed from.
    pub fn resumed_join_stats(&self) -> JoinStats {
        self.state.join
    }

    /// Updates done (all runs).
    pub fn updates(&self) -> u64 {
        self.learner.updates()
    }

    /// Joint transitions pushed (all runs).
    pub fn joints(&self) -> u64 {
        self.joints
    }

    /// Rows in the replay buffer.
    pub fn replay_len(&self) -> usize {
        self.replay.len()
    }

    /// Checkpoints written by this run.
    pub fn checkpoints(&self) -> u64 {
        self.checkpoints
    }

    /// Newest weights version published (all runs).
    pub fn weights_version(&self) -> u64 {
        self.state.weights_version
    }

    /// Stores one joint transition; returns whether the schedule calls for an update now
    /// ([`Self::update`]). Storing never waits for an update.
    pub fn store(&mut self, j: &JointTransition) -> Result<bool, TrainerError> {
        self.replay.push(&Transition {
            obs: &j.obs,
            actions: &j.actions,
            rewards: &j.rewards,
            next_obs: &j.next_obs,
            done: &j.done,
        })?;
        self.log.push(j)?;
        self.joints += 1;
        Ok(self
            .learner
            .config()
            .should_update(self.joints, self.replay.len()))
    }

    /// Runs one update on the replay buffer.
    pub fn update(&mut self) -> Result<(), TrainerError> {
        self.learner.update(&mut self.replay)?;
        Ok(())
    }

    /// Stores one joint transition and runs an update if the schedule says so; returns
    /// whether it did (the synchronous order of [`Self::store`] and [`Self::update`]).
    pub fn push(&mut self, j: &JointTransition) -> Result<bool, TrainerError> {
        let due = self.store(j)?;
        if due {
            self.update()?;
        }
        Ok(due)
    }

    /// Agents (robots) the learner trains.
    pub fn agents(&self) -> usize {
        self.learner.layout().n_agents()
    }

    /// Actor i's current weights.
    pub fn actor(&self, i: usize) -> Result<Actor, TrainerError> {
        Ok(self.learner.actor(i)?)
    }

    /// Claims the next weights version: records it in the version file (atomically) before
    /// the caller sends it, so no later run can reuse it.
    pub fn next_version(&mut self) -> Result<u64, TrainerError> {
        let v = self.state.weights_version + 1;
        persist::write_json(&self.dir.join(VERSION_FILE), VERSION_KIND, &v)?;
        self.state.weights_version = v;
        Ok(v)
    }

    /// Sets the observation spec stored with actor snapshots: that of the policy the robots
    /// run, so a snapshot drives a planner exactly as the robots' actor does.
    pub fn set_observation(&mut self, spec: ObservationSpec) {
        self.observation = Some(spec);
    }

    /// Writes every agent's current actor as a policy file in `DIR/actors/` (see the module
    /// doc); returns their paths, agent 0 first.
    pub fn save_actors(&self) -> Result<Vec<PathBuf>, TrainerError> {
        let dir = self.dir.join(ACTORS_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| persist::PersistError::Io {
            path: dir.clone(),
            source: e,
        })?;
        let updates = self.learner.updates();
        (0..self.agents())
            .map(|i| {
                let path = dir.join(format!("u{updates:08}-agent{i}.safetensors"));
                let meta = PolicyMeta {
                    agent: i,
                    step: self.joints,
                    layout_version: OBS_LAYOUT_VERSION,
                    observation: self.observation.clone(),
                    source: Some(format!(
                        "swarm-trainer (online), {updates} updates, {} joint transitions, \
                         weights version {}, seed {}",
                        self.joints, self.state.weights_version, self.state.seed
                    )),
                };
                save_policy(&path, &self.learner.actor(i)?, &meta)?;
                Ok(path)
            })
            .collect()
    }

    /// Writes a checkpoint (learner, the replay rows not yet on disk, `join` counters);
    /// returns its sidecar. Replay files no kept checkpoint needs are deleted after it.
    pub fn checkpoint(&mut self, join: JoinStats) -> Result<PathBuf, TrainerError> {
        self.state.join = join;
        self.state.replay = Some(self.log.save_tail(&self.replay)?);
        let extra =
            serde_json::to_value(&self.state).map_err(|e| hfc_learn::MaddpgError::Json {
                path: self.dir.clone(),
                source: e,
            })?;
        let path = save_checkpoint_with(
            &self.dir,
            &self.learner,
            None,
            self.joints,
            OBS_LAYOUT_VERSION,
            self.keep,
            &extra,
        )?;
        self.checkpoints += 1;
        self.log.prune(&kept_manifests(&self.dir)?)?;
        Ok(path)
    }

    /// Fault fixture: what a kill in the middle of writing the next checkpoint leaves — the
    /// weights file complete under its final name but cut short, and half a sidecar in its
    /// temp file, with no sidecar committed.
    pub fn write_partial_checkpoint(&self) -> Result<(), TrainerError> {
        let stem = format!("maddpg-{:016}", self.joints);
        let io =
            |path: PathBuf| move |e: std::io::Error| persist::PersistError::Io { path, source: e };
        let w = self.dir.join(format!("{stem}.safetensors"));
        std::fs::write(&w, vec![0u8; 4096]).map_err(io(w.clone()))?;
        let s = self.dir.join(format!(".{stem}.json.tmp"));
        std::fs::write(&s, b"{\"format_version\": 1, \"kind\": \"maddpg_chec")
            .map_err(io(s.clone()))?;
        Ok(())
    }
}

/// The replay buffer of the newest checkpoint in `dir` that loads, whether it holds the buffer
/// whole or names its replay files (for tests and tools that inspect a trainer's directory).
pub fn newest_replay(dir: &Path) -> Result<ReplayBuffer, TrainerError> {
    let loaded = load_latest(dir, OBS_LAYOUT_VERSION)?;
    if let Some(r) = loaded.replay {
        return Ok(r);
    }
    let mismatch = |reason: String| TrainerError::CheckpointMismatch {
        path: loaded.path.clone(),
        reason,
    };
    let state: TrainerState = serde_json::from_value(loaded.extra.clone())
        .map_err(|e| mismatch(format!("no trainer state ({e})")))?;
    let manifest = state
        .replay
        .ok_or_else(|| mismatch("it holds no replay buffer".into()))?;
    Ok(ReplayLog::restore(dir, loaded.learner.layout(), &manifest)?.0)
}

/// The replay manifests of the checkpoints still listed in `dir` (a sidecar that cannot be
/// read names no files, so pruning keeps nothing for it).
fn kept_manifests(dir: &Path) -> Result<Vec<ReplayManifest>, TrainerError> {
    Ok(list_checkpoints(dir)?
        .into_iter()
        .filter_map(|(_, sidecar)| {
            let bytes = std::fs::read(&sidecar).ok()?;
            let v: serde_json::Value = serde_json::from_slice(&bytes).ok()?;
            serde_json::from_value(v.get("extra")?.get("replay")?.clone()).ok()
        })
        .collect())
}

fn read_version_file(dir: &Path) -> u64 {
    persist::read_json::<u64>(&dir.join(VERSION_FILE), VERSION_KIND).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_learn::{Mlp, OutputActivation, seeded_rng};

    fn actor(obs: usize) -> Actor {
        let net = Mlp::new(
            "a",
            &[obs, 8, 2],
            OutputActivation::Tanh,
            &mut seeded_rng(3, 0),
            &candle_core::Device::Cpu,
        )
        .unwrap();
        net.to_actor().unwrap()
    }

    fn cfg(hunters: usize) -> Config {
        let mut c = Config {
            hunters,
            ..Config::default()
        };
        c.train.learner.batch_size = 4;
        c.train.learner.learning_starts = 4;
        c.train.learner.update_every = 1;
        c.train.learner.buffer_capacity = 64;
        c.train.learner.critic_hidden = vec![8];
        c.train.learner.critic_warmup = Some(0);
        c
    }

    fn joint(n: usize, obs: usize, k: f32) -> JointTransition {
        JointTransition {
            tick: k as u64,
            obs: vec![k * 0.01; n * obs],
            actions: vec![0.1; 2 * n],
            rewards: vec![k; n],
            next_obs: vec![k * 0.02; n * obs],
            done: vec![false; n],
        }
    }

    #[test]
    fn starts_from_the_robots_actor_then_resumes_exactly_where_it_checkpointed() {
        let dir = tempfile::tempdir().unwrap();
        let a = actor(3);
        let mut l = OnlineLearner::open(dir.path(), &cfg(2), 1, &a).unwrap();
        assert_eq!(l.actor(1).unwrap(), a, "actors start as the robots' policy");
        assert!(l.start_info().resumed_from.is_none());
        let mut updated = 0;
        for k in 0..6 {
            updated += l.push(&joint(2, 3, k as f32)).unwrap() as u32;
        }
        assert_eq!(updated, 3, "updates from learning_starts on");
        assert_eq!(l.next_version().unwrap(), 1);
        let path = l.checkpoint(JoinStats::default()).unwrap();
        assert_eq!(
            l.next_version().unwrap(),
            2,
            "published after the checkpoint"
        );
        let r = OnlineLearner::open(dir.path(), &cfg(2), 1, &a).unwrap();
        assert_eq!(r.start_info().resumed_from.as_deref(), Some(path.as_path()));
        assert_eq!((r.updates(), r.joints(), r.replay_len()), (3, 6, 6));
        assert_eq!(r.actor(0).unwrap(), l.actor(0).unwrap());
        assert_eq!(r.weights_version(), 2, "versions never repeat across runs");
    }

    #[test]
    fn a_fresh_run_warms_its_critics_up_before_the_actors_move() {
        let dir = tempfile::tempdir().unwrap();
        let a = actor(3);
        let mut c = cfg(2);
        c.train.learner.critic_warmup = None;
        let l = OnlineLearner::open(dir.path(), &c, 1, &a).unwrap();
        assert_eq!(l.learner.config().critic_warmup, Some(CRITIC_WARMUP));
        c.train.learner.critic_warmup = Some(2);
        let dir2 = tempfile::tempdir().unwrap();
        let mut l = OnlineLearner::open(dir2.path(), &c, 1, &a).unwrap();
        let mut updates = 0;
        while updates < 2 {
            updates += l.push(&joint(2, 3, updates as f32)).unwrap() as u32;
        }
        assert_eq!(l.updates(), 2);
        assert_eq!(l.actor(0).unwrap(), a, "the actors hold during the warm-up");
        while !l.push(&joint(2, 3, 5.0)).unwrap() {}
        assert_ne!(l.actor(0).unwrap(), a, "then they learn");
    }

    #[test]
    fn actor_snapshots_are_policy_files_the_planner_loads() {
        let dir = tempfile::tempdir().unwrap();
        let a = actor(3);
        let mut l = OnlineLearner::open(dir.path(), &cfg(2), 1, &a).unwrap();
        let spec = ObservationSpec {
            rays: 5,
            ..ObservationSpec::default()
        };
        l.set_observation(spec.clone());
        for k in 0..6 {
            l.push(&joint(2, 3, k as f32)).unwrap();
        }
        let paths = l.save_actors().unwrap();
        assert_eq!(paths.len(), 2);
        assert!(
            paths[1].ends_with("actors/u00000003-agent1.safetensors"),
            "{paths:?}"
        );
        for (i, p) in paths.iter().enumerate() {
            let (loaded, meta) = hfc_learn::load_policy(p, OBS_LAYOUT_VERSION).unwrap();
            assert_eq!(loaded, l.actor(i).unwrap());
            assert_ne!(
                loaded, a,
                "the snapshot is the trained actor, not the initial one"
            );
            assert_eq!((meta.agent, meta.step), (i, 6));
            assert_eq!(meta.observation.as_ref(), Some(&spec));
        }
    }

    /// What a checkpoint of a large replay buffer costs, whole against the replay log;
    /// `cargo test --release -p hfc-trainer --lib checkpoint_cost -- --ignored --nocapture`
    /// (BENCHMARKS.md, "The trainer's receive loop").
    #[test]
    #[ignore]
    fn checkpoint_cost_of_a_large_buffer() {
        let rows: usize = std::env::var("CHECKPOINT_BENCH_ROWS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(370_000);
        let (n, obs) = (4, 36);
        let mut c = cfg(n);
        c.train.learner.buffer_capacity = 1_000_000;
        c.train.learner.learning_starts = 1_000_000;
        c.train.learner.critic_hidden = vec![128, 128];
        let a = Actor::random(&[obs, 64, 64, 2], 1).unwrap();
        let dir = tempfile::tempdir_in(std::env::current_dir().unwrap()).unwrap();
        let mut l = OnlineLearner::open(dir.path(), &c, 1, &a).unwrap();
        for k in 0..rows {
            l.store(&joint(n, obs, (k % 1000) as f32)).unwrap();
        }
        let t0 = std::time::Instant::now();
        l.checkpoint(JoinStats::default()).unwrap();
        let log = t0.elapsed();
        let t0 = std::time::Instant::now();
        save_checkpoint_with(
            &dir.path().join("whole"),
            &l.learner,
            Some(&l.replay),
            l.joints,
            OBS_LAYOUT_VERSION,
            1,
            &serde_json::Value::Null,
        )
        .unwrap();
        let whole = t0.elapsed();
        println!(
            "checkpoint of {rows} rows ({n} agents, obs {obs}): replay log {:.2} s, whole buffer {:.2} s",
            log.as_secs_f64(),
            whole.as_secs_f64()
        );
    }

    #[test]
    fn refuses_to_start_from_scratch_over_checkpoints_that_do_not_load() {
        let dir = tempfile::tempdir().unwrap();
        let a = actor(3);
        let mut l = OnlineLearner::open(dir.path(), &cfg(2), 1, &a).unwrap();
        l.push(&joint(2, 3, 1.0)).unwrap();
        l.checkpoint(JoinStats::default()).unwrap();
        let weights = dir.path().join("maddpg-0000000000000001.safetensors");
        let bytes = std::fs::read(&weights).unwrap();
        std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();
        let e = OnlineLearner::open(dir.path(), &cfg(2), 1, &a)
            .err()
            .expect("refused");
        assert!(matches!(e, TrainerError::NoUsableCheckpoint { .. }), "{e}");
        assert!(e.to_string().contains("truncated"), "{e}");
    }

    #[test]
    fn a_checkpoint_of_another_swarm_shape_is_refused_and_a_partial_one_ignored() {
        let dir = tempfile::tempdir().unwrap();
        let a = actor(3);
        let mut l = OnlineLearner::open(dir.path(), &cfg(2), 1, &a).unwrap();
        l.checkpoint(JoinStats::default()).unwrap();
        l.push(&joint(2, 3, 1.0)).unwrap();
        l.write_partial_checkpoint().unwrap();
        let r = OnlineLearner::open(dir.path(), &cfg(2), 1, &a).unwrap();
        assert_eq!(
            r.joints(),
            0,
            "the complete checkpoint, not the partial one"
        );
        assert!(r.start_info().skipped.is_empty());
        let e = OnlineLearner::open(dir.path(), &cfg(3), 1, &a)
            .err()
            .expect("refused");
        assert!(matches!(e, TrainerError::CheckpointMismatch { .. }), "{e}");
    }
}
