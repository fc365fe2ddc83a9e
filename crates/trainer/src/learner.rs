//! The online learner: joint transitions from the swarm into the existing MADDPG learner,
//! checkpoints, resume and weights versions. No transport here.
//!
//! - **Start.** With no checkpoint in the directory, every agent's actor (and target actor)
//!   starts as the policy the robots run (`maddpg.policy`, the shipped one by default), so the
//!   first published weights continue what the swarm already does; critics start fresh from
//!   `--seed`. The actor shape is the policy's; the other hyperparameters are
//!   `[train.learner]`.
//! - **Learning.** Each joint transition is stored in the replay buffer and
//!   [`MaddpgConfig::should_update`](hfc_learn::MaddpgConfig::should_update) decides, as in
//!   `swarm train`, whether an update is due; the learner thread
//!   ([`crate::learner_thread`]) runs it.
//! - **Checkpoints** go through [`save_checkpoint_with`] (weights first, sidecar last, each
//!   atomic; the newest `keep` kept), with the trainer's counters in `extra`.
//! - **Resume.** If the directory holds any checkpoint, [`OnlineLearner::open`] loads the
//!   newest one that loads cleanly (a half-written one has no sidecar and is not listed; a
//!   damaged one is skipped and named); if none loads it fails — it never falls back to a
//!   fresh learner over existing checkpoints. A checkpoint of another swarm shape is refused.
//! - **Versions.** [`OnlineLearner::next_version`] is strictly greater than every version
//!   this directory ever published: the version file is written before a version is sent.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use hfc_core::config::Config;
use hfc_core::persist;
use hfc_learn::task::OBS_LAYOUT_VERSION;
use hfc_learn::{
    Actor, AgentLayout, Maddpg, ReplayBuffer, Transition, list_checkpoints, load_latest,
    save_checkpoint_with,
};
use hfc_runtime::trainer::TrainerError;
use hfc_runtime::trainer::joiner::{JoinStats, JointTransition};
use hfc_runtime::trainer::status::StartInfo;

/// Version of [`TrainerState`].
const STATE_VERSION: u32 = 1;
const VERSION_FILE: &str = "weights.version";
const VERSION_KIND: &str = "trainer-weights-version";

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
}

/// Learner, replay buffer, counters.
pub struct OnlineLearner {
    learner: Maddpg,
    replay: ReplayBuffer,
    state: TrainerState,
    dir: PathBuf,
    keep: usize,
    start: StartInfo,
    checkpoints: u64,
    joints: u64,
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
            let loaded = match load_latest(dir, OBS_LAYOUT_VERSION) {
                Ok(l) => l,
                Err(hfc_learn::MaddpgError::NoCheckpoint { failures, .. }) => {
                    return Err(TrainerError::NoUsableCheckpoint {
                        dir: dir.to_path_buf(),
                        failures: failures.join("; "),
                    });
                }
                Err(e) => return Err(e.into()),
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
            let replay = loaded
                .replay
                .ok_or_else(|| mismatch("it holds no replay buffer".into()))?;
            state.weights_version = state.weights_version.max(file_version);
            let start = StartInfo {
                resumed_from: Some(loaded.path.clone()),
                resumed_updates: loaded.learner.updates(),
                resumed_joints: loaded.step,
                skipped: loaded.skipped,
            };
            return Ok(Self {
                joints: loaded.step,
                learner: loaded.learner,
                replay,
                state,
                dir: dir.to_path_buf(),
                keep,
                start,
                checkpoints: 0,
            });
        }
        let mut learner_cfg = cfg.train.learner.clone();
        let sizes = initial.layer_sizes();
        learner_cfg.actor_hidden = sizes[1..sizes.len() - 1].to_vec();
        let mut learner = Maddpg::new(learner_cfg.clone(), layout.clone(), seed)?;
        for i in 0..cfg.hunters {
            learner.load_actor(i, initial)?;
        }
        let replay = ReplayBuffer::new(layout, learner_cfg.buffer_capacity, seed)?;
        Ok(Self {
            learner,
            replay,
            state: TrainerState {
                version: STATE_VERSION,
                seed,
                join: JoinStats::default(),
                weights_version: file_version,
            },
            dir: dir.to_path_buf(),
            keep,
            start: StartInfo::default(),
            checkpoints: 0,
            joints: 0,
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

    /// Writes a checkpoint (learner, replay buffer, `join` counters); returns its sidecar.
    pub fn checkpoint(&mut self, join: JoinStats) -> Result<PathBuf, TrainerError> {
        self.state.join = join;
        let extra =
            serde_json::to_value(&self.state).map_err(|e| hfc_learn::MaddpgError::Json {
                path: self.dir.clone(),
                source: e,
            })?;
        let path = save_checkpoint_with(
            &self.dir,
            &self.learner,
            Some(&self.replay),
            self.joints,
            OBS_LAYOUT_VERSION,
            self.keep,
            &extra,
        )?;
        self.checkpoints += 1;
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
