//! The online MADDPG trainer's parts that need no tensor library: what the robots, the
//! launcher and the trainer process (the `hfc-trainer` crate, which adds the candle learner
//! and the trainer's loop) share.
//!
//! - [`joiner`]: per-robot transitions → joint transitions (same tick, every robot, one
//!   generation per robot; incomplete ticks dropped and counted, never padded);
//! - [`weights`]: the actor on the wire, and the robot's versioning rule (swap in only newer
//!   weights, only at an iteration boundary);
//! - [`status`]: the trainer's status file, which the launcher reads for its summary;
//! - [`TrainerError`]: why a trainer stops.
//!
//! Kept out of `hfc-trainer` so that the runtime (robots, world, launcher) compiles while
//! candle does, instead of after it: the first command's build (BENCHMARKS.md § Build).

pub mod joiner;
pub mod status;
pub mod weights;

use std::path::PathBuf;

use crate::ipc::IpcError;
use hfc_core::maddpg::MaddpgError;
use hfc_core::persist::PersistError;

/// Why the trainer stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum TrainerError {
    /// The transport failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The learner, a checkpoint or the policy failed.
    #[error(transparent)]
    Maddpg(#[from] MaddpgError),
    /// A status or version file could not be written or read.
    #[error(transparent)]
    Persist(#[from] PersistError),
    /// Checkpoints exist in the directory but none of them loads: the trainer refuses to
    /// start from scratch over them.
    #[error(
        "checkpoints exist in {dir} but none loads ({failures}); refusing to start from scratch — move them away to train anew"
    )]
    NoUsableCheckpoint { dir: PathBuf, failures: String },
    /// The checkpoint is of another swarm shape (agents or observation size).
    #[error("checkpoint {path}: {reason}")]
    CheckpointMismatch { path: PathBuf, reason: String },
    /// The policy the robots start from cannot seed the learner.
    #[error("policy {path}: {reason}")]
    Policy { path: PathBuf, reason: String },
    /// A weights message does not fit the robot's network.
    #[error("weights: {0}")]
    Weights(String),
    /// The learner thread could not start, failed without an error of its own, or panicked.
    #[error("the learner thread stopped: {0}")]
    LearnerStopped(String),
    /// The planner is not the learned one: there is nothing to train.
    #[error("the trainer needs planner = \"maddpg\" (the robots run {0})")]
    NotMaddpg(String),
}
