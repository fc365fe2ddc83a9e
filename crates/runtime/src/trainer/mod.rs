//! The online MADDPG trainer of a running swarm (`swarm-trainer`): centralized training of
//! the actors the robot processes execute.
//!
//! Parts, from pure to transport:
//! - [`joiner`]: per-robot transitions → joint transitions (same tick, every robot, one
//!   generation per robot; incomplete ticks dropped and counted, never padded);
//! - [`weights`]: the actor on the wire, and the robot's versioning rule (swap in only newer
//!   weights, only at an iteration boundary);
//! - [`learner`]: the joint transitions feed the existing learner ([`hfc_learn::Maddpg`],
//!   its replay buffer and update schedule), checkpoints through
//!   [`hfc_learn::save_checkpoint_with`] (atomic, newest K kept) and resume from the newest
//!   complete one — never a partial one, and never from scratch when a checkpoint exists;
//! - [`node`]: the iceoryx2 loop around them (transitions in, versioned weights out, one
//!   weights service per robot whose history keeps the newest for a restarted robot).
//!
//! Invariants: weights versions only grow, across restarts too (the newest version published
//! is written to `weights.version` before it is sent, and a restarted trainer continues above
//! it); nothing non-finite reaches the replay buffer; every file is replaced atomically.

pub mod joiner;
pub mod learner;
pub mod node;
pub mod weights;

use std::path::PathBuf;

use crate::ipc::IpcError;
use hfc_core::persist::PersistError;
use hfc_learn::MaddpgError;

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
    /// The planner is not the learned one: there is nothing to train.
    #[error("the trainer needs planner = \"maddpg\" (the robots run {0})")]
    NotMaddpg(String),
}
