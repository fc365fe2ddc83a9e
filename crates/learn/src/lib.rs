//! hfc-learn: MADDPG (Lowe et al. 2017; paper §3.2), the learner that trains the hunters' path
//! planners, on candle. The planning task, the actor's batch-1 forward and the policy file are
//! the pure part of it in `hfc-core` (`hfc_core::maddpg`), re-exported here under the same
//! names, so `hfc_learn::task` is `hfc_core::maddpg::task`.
//!
//! Pure and CPU-only: per agent an actor μ_i(o_i) → 2-D tanh-bounded action and a centralized
//! critic Q_i(x, a_1..a_N), target copies with soft updates, our own Adam (so its state can be
//! checkpointed), a ring replay buffer, atomic checkpoints and a shippable actor policy file
//! with an allocation-free batch-1 forward pass for the robot processes.
//!
//! Guarantees: every random number comes from ChaCha generators seeded by the caller's `u64`
//! (init on stream 0, replay sampling on stream 1); parameters are always matched and iterated
//! by name in sorted order; so a run of N + M updates equals N updates, a checkpoint with the
//! replay buffer, a resume and M updates, bit for bit. No I/O happens outside `checkpoint` and
//! `policy_file`, and every file is replaced atomically.
//!
//! Files: `config` (hyperparameters), `layout` (agents and observation sizes), `network`
//! (trainable MLP), `backprop` (hand-written forward/backward passes), `adam`, `replay`,
//! `agent_step` (one agent's TD target and loss gradients), `update` (the learner), `policy`
//! (batch-1 actor), `checkpoint`, `policy_file`, `rng_state`, `allocator`
//! (glibc tuning for training), `tensor` (candle's errors as `MaddpgError::Tensor`); the hunters' planning task on top of it: `task` (observation, action, reward —
//! the task is documented there), `env` (episodes and the scenario pool from real hunts),
//! `train` (`swarm train`: many environments, checkpoints, exact resume, the shipped policy),
//! `planner_eval` (`swarm eval planner`); tests: `autodiff_check` (hand-written gradients
//! against candle's autodiff), `training_tests` (learning and bit-exact resume).

mod adam;
mod agent_step;
mod allocator;
#[cfg(test)]
mod autodiff_check;
mod backprop;
mod checkpoint;
mod network;
pub mod planner_eval;
mod replay;
mod tensor;
pub mod train;
mod update;

#[cfg(test)]
mod training_tests;

// The pure part, under the names it had when both lived in one module.
pub use hfc_core::maddpg::{
    config, env, error, layout, policy, policy_file, rng_state, task, train_config,
};

pub use adam::{Adam, AdamParams, Moments, StepInfo, grads_from_store};
pub use agent_step::td_target;
pub use allocator::tune_allocator_for_training;
pub use checkpoint::{
    CHECKPOINT_FORMAT_VERSION, LoadedCheckpoint, list_checkpoints, load_checkpoint, load_latest,
    save_checkpoint, save_checkpoint_with,
};
pub use config::{MAX_ACTOR_WIDTH, MaddpgConfig, Minibatch};
pub use error::{MaddpgError, Result};
pub use layout::{ACTION_DIM, AgentLayout};
pub use network::{Forward, Mlp, OutputActivation};
pub use policy::{Actor, HostLayer};
pub use policy_file::{
    POLICY_FORMAT_VERSION, PolicyMeta, load_policy, load_policy_bytes, policy_sidecar_path,
    save_policy,
};
pub use replay::{Batch, NeighbourBatch, ReplayBuffer, ReplayContents, Transition};
pub use rng_state::{MaddpgRng, RngState, seeded_rng};
pub use task::{OBS_LAYOUT_VERSION, ObservationSpec, RewardConfig};
pub use tensor::TensorResult;
pub use train::{
    Candidate, Progress, SelectRule, Selection, TrainError, TrainReport, TrainRun, Trainer,
    choose_candidate,
};
pub use train_config::TrainConfig;
pub use update::{AgentNets, Maddpg, UpdateStats};
