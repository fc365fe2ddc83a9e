//! The trainer's status file (`trainer.status` in its directory): what the trainer process
//! writes about twice a second and at the end, and what the launcher's summary and the tests
//! read. Framed JSON, replaced atomically ([`hfc_core::persist`]), so a reader sees the old
//! status or the new one, never a torn one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::TrainerError;
use super::joiner::JoinStats;
use hfc_core::persist;

/// Name of the status file in the trainer's directory.
pub const STATUS_FILE: &str = "trainer.status";
/// Kind tag of the status file.
pub const STATUS_KIND: &str = "trainer-status";

/// Where a trainer began.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct StartInfo {
    /// The checkpoint resumed from (its sidecar), if any.
    pub resumed_from: Option<PathBuf>,
    /// Updates done when the run began.
    pub resumed_updates: u64,
    /// Joint transitions stored when the run began.
    pub resumed_joints: u64,
    /// Newer checkpoints that did not load, with the reason.
    pub skipped: Vec<String>,
}

/// What the status file holds.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct TrainerStatus {
    pub generation: u32,
    pub pid: u32,
    /// Where this run began (resumed checkpoint, skipped ones).
    pub start: StartInfo,
    /// Joiner counters over all runs of this directory.
    pub join: JoinStats,
    /// Updates over all runs.
    pub updates: u64,
    /// Joint transitions stored over all runs.
    pub joints: u64,
    pub updates_this_run: u64,
    pub joints_this_run: u64,
    /// Seconds since the first transition of this run arrived.
    pub elapsed_s: f64,
    /// `joints_this_run / elapsed_s`.
    pub joints_per_s: f64,
    /// `updates_this_run / elapsed_s`.
    pub updates_per_s: f64,
    /// Updates per second since the first update of this run (excludes the wait for
    /// `learning_starts` transitions).
    pub updates_per_s_learning: f64,
    /// Newest weights version published (all runs).
    pub weights_version: u64,
    pub published_this_run: u64,
    /// Per robot: the weights version of its latest transition (0 = its start policy).
    pub robot_versions: Vec<u32>,
    /// Transitions lost on the way (gaps in a robot's sequence numbers within one
    /// generation: the subscriber buffer overflowed because the receive loop did not drain it
    /// in time). Ticks all of whose parts were lost never reach the joiner, so they are
    /// counted here, not as dropped.
    pub lost_parts: u64,
    /// Transitions this run admitted from the subscriber (what `lost_parts` is a fraction
    /// of, together with itself).
    #[serde(default)]
    pub received_parts: u64,
    /// Joint transitions dropped because the learner thread's queue was full (the learner
    /// had fallen that far behind the receive loop, e.g. during a long checkpoint).
    #[serde(default)]
    pub learner_overflow: u64,
    /// Most joint transitions that ever waited in the learner thread's queue.
    #[serde(default)]
    pub learner_queue_peak: usize,
    /// Updates the schedule called for that the learner left out because it was behind:
    /// the transitions are all stored, only the updates-per-transition ratio fell.
    #[serde(default)]
    pub updates_skipped: u64,
    /// Per robot: the generation of its latest transition (None: none yet).
    pub robot_generations: Vec<Option<u32>>,
    pub checkpoints_this_run: u64,
    pub replay_len: usize,
    /// The run ended on a termination request, with a final checkpoint.
    pub finished: bool,
    /// Transitions refused, by reason (another process than the robot's, bad fields).
    #[serde(default)]
    pub drops: BTreeMap<String, u64>,
}

/// Reads a trainer's status file from `dir`.
pub fn read_status(dir: &Path) -> Result<TrainerStatus, TrainerError> {
    Ok(persist::read_json(&dir.join(STATUS_FILE), STATUS_KIND)?)
}
