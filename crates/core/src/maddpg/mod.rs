//! MADDPG (Lowe et al. 2017; paper §3.2) as far as a robot needs it, pure and without a tensor
//! library: the hunters' planning task (`task`: observation, action, reward — documented
//! there), its episodes and scenario pool from real hunts (`env`), the agents' layout, the
//! learner's hyperparameters and the `[train]` table (plain data, part of `Config`), seeded
//! generators, and the shipped actor: an allocation-free batch-1 forward (`policy`) and its
//! policy file (`policy_file`). The learner that trains it is the `hfc-learn` crate.
//!
//! Guarantees: every random number comes from ChaCha generators seeded by the caller's `u64`;
//! the actor's forward pass has a fixed summation order, so every process computes bit-identical
//! actions; every file is replaced atomically and checked on load.

pub mod config;
pub mod env;
pub mod error;
pub mod exploration;
pub mod layout;
pub mod policy;
pub mod policy_file;
pub mod rng_state;
pub mod task;
pub mod train_config;

pub use config::{MAX_ACTOR_WIDTH, MaddpgConfig, Minibatch};
pub use error::{MaddpgError, Result};
pub use layout::{ACTION_DIM, AgentLayout};
pub use policy::{Actor, HostLayer};
pub use policy_file::{
    POLICY_FORMAT_VERSION, PolicyMeta, load_policy, load_policy_bytes, policy_sidecar_path,
    save_policy,
};
pub use rng_state::{MaddpgRng, RngState, seeded_rng};
pub use task::{ActionMode, OBS_LAYOUT_VERSION, ObservationSpec, RewardConfig};
pub use train_config::TrainConfig;
