//! hfc-trainer: the trainer process of a running swarm (`swarm-trainer`, or the launcher's
//! trainer child): centralized training of the actors the robot processes execute.
//!
//! - [`learner`]: the joint transitions feed the existing learner ([`hfc_learn::Maddpg`], its
//!   replay buffer and update schedule), checkpoints through
//!   [`hfc_learn::save_checkpoint_with`] (atomic, newest K kept) and resume from the newest
//!   complete one — never a partial one, and never from scratch when a checkpoint exists;
//! - [`learner_thread`]: the learner on a thread of its own, fed through a bounded queue, so
//!   that updates and checkpoints run beside the receive loop;
//! - [`replay_log`]: the replay buffer's rows on disk in segments written once, so a
//!   checkpoint writes only what is new;
//! - [`node`]: the iceoryx2 loop around it (transitions in, joined by
//!   [`hfc_runtime::trainer::joiner`], versioned weights out, one weights service per robot
//!   whose history keeps the newest for a restarted robot).
//!
//! The parts the robots and the launcher share with it (weights wire format, joiner, status
//! file, error) live in [`hfc_runtime::trainer`], which needs no tensor library; this crate is
//! the only part of the runtime that waits for candle to compile.
//!
//! Invariants: weights versions only grow, across restarts too (the newest version published
//! is written to `weights.version` before it is sent, and a restarted trainer continues above
//! it); nothing non-finite reaches the replay buffer; every file is replaced atomically.

pub mod learner;
pub mod learner_thread;
pub mod node;
pub mod replay_log;

pub use node::{TrainerOptions, run_trainer};
