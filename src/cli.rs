//! Command-line arguments shared by the binaries, turned into a validated [`Config`] in one
//! place: the config file (if any) first, then each flag given on the command line; and the
//! exit codes, decided for every error by one trait, [`Failure`].

use crate::config::{Config, ConfigError, PlannerKind, ScenarioKind, StrategyKind};
use std::path::PathBuf;

/// Exit code for bad input (configuration, arguments, files): the launcher does not restart
/// a process that exits with it.
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code for any other failure.
pub const EXIT_FAILURE: i32 = 1;

/// An error that decides the exit code of the process it ends: [`EXIT_BAD_INPUT`] when the
/// input (configuration, arguments, files) is at fault, so that restarting cannot help,
/// [`EXIT_FAILURE`] otherwise.
///
/// Every error a command-line entry point can return implements it, each in the crate that
/// declares the error. The `swarm` tool's commands return only errors built from a
/// `Failure`, so an error type that has not chosen its exit code does not compile there.
pub trait Failure: std::error::Error {
    /// [`EXIT_BAD_INPUT`] or [`EXIT_FAILURE`].
    fn exit_code(&self) -> i32;
}

/// [`EXIT_BAD_INPUT`] if `bad_input`, else [`EXIT_FAILURE`].
pub fn exit_code(bad_input: bool) -> i32 {
    if bad_input {
        EXIT_BAD_INPUT
    } else {
        EXIT_FAILURE
    }
}

/// Every config error is the input's: an unreadable or unparsable file, a value out of range.
impl Failure for ConfigError {
    fn exit_code(&self) -> i32 {
        match self {
            ConfigError::Read { .. } | ConfigError::Parse { .. } | ConfigError::Invalid { .. } => {
                EXIT_BAD_INPUT
            }
        }
    }
}

/// A hunt fails only on its config or on an impossible world: both are the input's.
impl Failure for crate::sim::SimError {
    fn exit_code(&self) -> i32 {
        match self {
            crate::sim::SimError::Config(_) | crate::sim::SimError::World(_) => EXIT_BAD_INPUT,
        }
    }
}

impl Failure for crate::record::RecordError {
    fn exit_code(&self) -> i32 {
        exit_code(self.is_bad_input())
    }
}

impl Failure for crate::view::ViewError {
    fn exit_code(&self) -> i32 {
        exit_code(self.is_bad_input())
    }
}

impl Failure for crate::maddpg::TrainError {
    fn exit_code(&self) -> i32 {
        exit_code(self.is_bad_input())
    }
}

/// A file that cannot be written (or read back intact) is the system's failure; a path that
/// names no file is bad input.
impl Failure for crate::persist::PersistError {
    fn exit_code(&self) -> i32 {
        match self {
            crate::persist::PersistError::Io { .. }
            | crate::persist::PersistError::Corrupt { .. } => EXIT_FAILURE,
            crate::persist::PersistError::NoFileName { .. } => EXIT_BAD_INPUT,
        }
    }
}

/// The flags that choose a hunt.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct HuntArgs {
    /// The run's seed: every random choice flows from it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// TOML config file (`swarm config --print-default` shows every key).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Start positions: random, or the paper's Table 1 on a seeded random map.
    #[arg(long, value_enum)]
    pub scenario: Option<ScenarioKind>,
    /// Strategy computing each robot's desired position [default: hfc].
    #[arg(long, value_enum)]
    pub strategy: Option<StrategyKind>,
    /// Planner driving each robot toward it [default: maddpg, the shipped policy].
    #[arg(long, value_enum)]
    pub planner: Option<PlannerKind>,
    /// Number of hunters, 1..=64 [default: 4].
    #[arg(long)]
    pub hunters: Option<usize>,
}

impl HuntArgs {
    /// The config file (or the default) with the flags applied, validated.
    pub fn load_config(&self) -> Result<Config, ConfigError> {
        let mut cfg = match &self.config {
            Some(path) => Config::from_file(path)?,
            None => Config::default(),
        };
        if let Some(s) = self.scenario {
            cfg.scenario = s;
        }
        if let Some(s) = self.strategy {
            cfg.strategy = s;
        }
        if let Some(p) = self.planner {
            cfg.planner = p;
        }
        if let Some(h) = self.hunters {
            cfg.hunters = h;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The flags that name a swarm.
#[derive(Debug, Clone, clap::Args)]
pub struct SwarmArgs {
    /// The swarm's id: its services and shared memory are named after it, so swarms with
    /// different ids never see each other. [A-Za-z0-9_-], at most 64 characters.
    #[arg(long, default_value = "default")]
    pub swarm_id: String,
    /// How processes wait for messages: spin, block, or spin-then-block:<µs>.
    #[arg(long, default_value_t = crate::ipc::WaitStrategy::default())]
    pub wait: crate::ipc::WaitStrategy,
}

impl SwarmArgs {
    /// The iceoryx2 scope of the swarm (fails on a bad swarm id).
    pub fn scope(&self) -> Result<crate::ipc::SwarmScope, crate::ipc::IpcError> {
        crate::ipc::SwarmScope::new(&self.swarm_id)
    }
}
