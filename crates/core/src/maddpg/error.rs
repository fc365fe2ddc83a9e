//! The one error type of the MADDPG module.
//!
//! Every fallible function of `maddpg` returns [`MaddpgError`]; each variant says when it
//! happens. Errors about files always carry the path, so a log line names the file to look at.

use std::path::PathBuf;

/// Everything that can go wrong while building, training, saving or loading MADDPG networks.
#[derive(Debug, thiserror::Error)]
pub enum MaddpgError {
    /// A tensor operation of the learner failed (shape bug, out of memory, ...): candle's
    /// error, boxed by `hfc-learn` so that this crate compiles without candle.
    #[error("tensor operation failed: {0}")]
    Tensor(#[source] Box<dyn std::error::Error + Send + Sync>),

    /// A configuration value is out of range; `key` is the field name in `MaddpgConfig`.
    #[error("invalid MADDPG config `{key}`: {reason}")]
    InvalidConfig {
        /// Name of the offending configuration field.
        key: &'static str,
        /// Why the value was rejected.
        reason: String,
    },

    /// The agent layout (number of agents, observation sizes) is unusable.
    #[error("invalid agent layout: {0}")]
    InvalidLayout(String),

    /// An input slice (observation, action, reward, done flags) has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    InputLength {
        /// Which input was wrong, e.g. "observation of agent 2".
        what: String,
        /// Length the layout requires.
        expected: usize,
        /// Length that was given.
        got: usize,
    },

    /// An input value is NaN or infinite; stored in the replay buffer it would poison training.
    #[error("{what} contains a non-finite value at index {index}")]
    NonFinite {
        /// Which input was wrong.
        what: String,
        /// Position of the first non-finite value.
        index: usize,
    },

    /// An agent index is not below the number of agents.
    #[error("agent index {index} out of range (there are {n_agents} agents)")]
    NoSuchAgent {
        /// The requested index.
        index: usize,
        /// How many agents there are.
        n_agents: usize,
    },

    /// The replay buffer holds no transition yet, so nothing can be sampled.
    #[error("replay buffer is empty; push transitions before updating")]
    EmptyReplay,

    /// A backward pass produced no gradient for a parameter that must have one (a graph bug).
    #[error("no gradient reached parameter `{0}`")]
    MissingGradient(String),

    /// Reading, writing, syncing or renaming a file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file or directory involved.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },

    /// A JSON sidecar could not be parsed or written.
    #[error("JSON error in {path}: {source}")]
    Json {
        /// The sidecar file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },

    /// A checkpoint or policy file is damaged: truncated, wrong checksum, unreadable tensors.
    #[error("corrupt checkpoint {path}: {reason}")]
    Corrupt {
        /// The damaged file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },

    /// A tensor that the layout requires is absent from a weights file.
    #[error("{path}: missing tensor `{name}`")]
    MissingTensor {
        /// The weights file.
        path: PathBuf,
        /// The absent tensor's name.
        name: String,
    },

    /// A tensor in a weights file has a shape other than the layout requires.
    #[error("{path}: tensor `{name}` has shape {got:?}, expected {expected:?}")]
    TensorShape {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name.
        name: String,
        /// Shape the layout requires.
        expected: Vec<usize>,
        /// Shape found in the file.
        got: Vec<usize>,
    },

    /// The observation-layout version stored in a file differs from the caller's.
    #[error("{path}: observation layout version {found}, expected {expected}")]
    LayoutVersion {
        /// The sidecar file.
        path: PathBuf,
        /// Version the caller runs.
        expected: u32,
        /// Version stored in the file.
        found: u32,
    },

    /// The file was written by an incompatible version of this module's file format.
    #[error("{path}: file format version {found}, this build reads {expected}")]
    FormatVersion {
        /// The sidecar file.
        path: PathBuf,
        /// Format this build reads.
        expected: u32,
        /// Format stored in the file.
        found: u32,
    },

    /// No loadable checkpoint exists in a directory.
    #[error("no loadable checkpoint in {dir}{}", describe_failures(.failures))]
    NoCheckpoint {
        /// The directory searched.
        dir: PathBuf,
        /// Why each candidate was rejected, newest first.
        failures: Vec<String>,
    },
}

fn describe_failures(failures: &[String]) -> String {
    if failures.is_empty() {
        String::new()
    } else {
        format!(" (rejected: {})", failures.join("; "))
    }
}

/// A file primitive's error, as the MADDPG files have always reported it: the same variant and
/// the same path.
impl From<crate::persist::PersistError> for MaddpgError {
    fn from(e: crate::persist::PersistError) -> Self {
        use crate::persist::PersistError;
        match e {
            PersistError::Io { path, source } => Self::Io { path, source },
            PersistError::Corrupt { path, reason } => Self::Corrupt { path, reason },
            PersistError::NoFileName { path } => {
                Self::corrupt(path, "destination has no file name")
            }
        }
    }
}

/// Result alias of the MADDPG module.
pub type Result<T> = std::result::Result<T, MaddpgError>;

impl MaddpgError {
    /// Wraps an I/O error with the path it happened on.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A corruption error naming `path`.
    pub fn corrupt(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Corrupt {
            path: path.into(),
            reason: reason.into(),
        }
    }
}
