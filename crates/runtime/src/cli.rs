//! Command-line arguments shared by the binaries, turned into a validated [`Config`] in one
//! place: the config file (if any) first, then each flag given on the command line; and the
//! exit codes, decided for every error by one trait, [`Failure`].

use hfc_core::config::{
    Config, ConfigError, PlannerKind, ScenarioKind, StrategyKind, TargetBehaviour,
};
use std::path::PathBuf;

pub use hfc_core::failure::{EXIT_BAD_INPUT, EXIT_FAILURE, Failure, exit_code};

impl Failure for crate::view::ViewError {
    fn exit_code(&self) -> i32 {
        exit_code(self.is_bad_input())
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
    /// Number of hunters, 1..=1024 [default: 4].
    #[arg(long)]
    pub hunters: Option<usize>,
    /// The target: walk (the paper's, one step per iteration) or evade (moves every tick,
    /// flees the hunters it sees) [default: walk].
    #[arg(long, value_enum)]
    pub target: Option<TargetBehaviour>,
    /// The evading target's speed as a multiple of the hunters' max_speed, (0, 3] [default: 1].
    #[arg(long, value_name = "R")]
    pub target_speed: Option<f32>,
    /// Number of targets, 1..=16: each is captured by the same rule, a captured one stops,
    /// the hunt ends when all are; robots sense the nearest free one [default: 1].
    #[arg(long, value_name = "K")]
    pub targets: Option<u32>,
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
        if let Some(t) = self.target {
            cfg.target.behaviour = t;
        }
        if let Some(r) = self.target_speed {
            cfg.target.speed = r;
        }
        if let Some(k) = self.targets {
            cfg.target.count = k;
        }
        cfg.scale_world();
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
    /// How processes wait for messages: auto (a spin while every process has a core, else a
    /// spin only while the host has no other work), spin, block, spin-then-block:<µs>, or
    /// spin-while-idle:<µs>.
    #[arg(long, default_value_t = crate::ipc::WaitStrategy::default())]
    pub wait: crate::ipc::WaitStrategy,
    /// Log lines on stderr as text or JSON (one object a line); which ones: RUST_LOG
    /// (e.g. `info`; by default only warnings and errors).
    #[arg(long, value_enum, default_value_t = crate::logging::LogFormat::Text)]
    pub log_format: crate::logging::LogFormat,
}

impl SwarmArgs {
    /// The iceoryx2 scope of the swarm (fails on a bad swarm id).
    pub fn scope(&self) -> Result<crate::ipc::SwarmScope, crate::ipc::IpcError> {
        crate::ipc::SwarmScope::new(&self.swarm_id)
    }

    /// Installs this process's logs ([`crate::logging::init`]) as `role` of this swarm.
    pub fn init_logs(&self, role: &str, generation: u32) -> crate::logging::ProcessLog {
        crate::logging::init(
            self.log_format,
            crate::logging::Process {
                swarm_id: &self.swarm_id,
                role,
                generation,
            },
        )
    }
}
