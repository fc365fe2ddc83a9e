//! The one configuration tree of a hunt, and its semantic check.
//!
//! Every tunable of the world, the target, sensing, capture, the paper's HFC parameters, the
//! strategies and the planners lives here, one `struct` per table, each with
//! `#[serde(deny_unknown_fields)]` so a misspelt key is an error rather than a silent default.
//! Parsing checks syntax and types; [`Config::validate`] checks meaning (finite, in range,
//! consistent) and names the offending key and its allowed range in the error.
//!
//! Invariant: a `Config` that passed `validate()` never makes the simulation panic or divide
//! by zero; every random choice it implies flows from the run's seed, never from here.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Largest swarm the system supports (the shared-memory layouts are sized for it).
pub const MAX_HUNTERS: usize = 1024;
/// Most obstacles a world may have (`world.obstacle_count`, also after `world.area_per_hunter`).
pub const MAX_OBSTACLES: usize = 20_000;

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The TOML did not parse, had an unknown key, or a value of the wrong type.
    #[error("invalid config{}: {message}", origin.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    Parse {
        origin: Option<PathBuf>,
        message: String,
    },
    /// A value parsed but is outside its allowed range, or values contradict each other.
    #[error("invalid config: `{key}` = {value}: {rule}")]
    Invalid {
        key: String,
        value: String,
        rule: String,
    },
}

fn invalid(key: &str, value: impl std::fmt::Display, rule: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        rule: rule.into(),
    }
}

/// Which strategy turns what a robot knows into its desired position Dp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum StrategyKind {
    /// The paper as read: probe leader, followers by eqs (5)–(8), antagonists by eqs (1)–(4).
    Hfc,
    /// HFC, but followers take evenly spaced slots on a ring around the leader.
    HfcRing,
    /// Trilaterate the target from three or more robots' distances, ring around the estimate.
    HfcTrilaterate,
    /// Trilaterate every tick, track the target's velocity, and close a ring whose slots
    /// face its escape directions ([`crate::strategy::encircle`]).
    HfcEncircle,
    /// Reference: knows the target (the only strategy allowed to) and rings around it.
    GreedyOracle,
    /// Reference: random search.
    Random,
}

impl StrategyKind {
    /// Every strategy, in the order tables list them.
    pub const ALL: [StrategyKind; 6] = [
        StrategyKind::Hfc,
        StrategyKind::HfcRing,
        StrategyKind::HfcTrilaterate,
        StrategyKind::HfcEncircle,
        StrategyKind::GreedyOracle,
        StrategyKind::Random,
    ];
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            StrategyKind::Hfc => "hfc",
            StrategyKind::HfcRing => "hfc-ring",
            StrategyKind::HfcTrilaterate => "hfc-trilaterate",
            StrategyKind::HfcEncircle => "hfc-encircle",
            StrategyKind::GreedyOracle => "greedy-oracle",
            StrategyKind::Random => "random",
        }
    }
}

/// Which planner drives a robot from its pose toward Dp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// Head for Dp; on contact slide along the surface.
    Straight,
    /// Artificial potential field with a local-minimum escape.
    Apf,
    /// The learned MADDPG actor (`maddpg.policy`, trained by `swarm train`).
    Maddpg,
}

impl PlannerKind {
    /// Every planner, in the order tables list them.
    pub const ALL: [PlannerKind; 3] =
        [PlannerKind::Straight, PlannerKind::Apf, PlannerKind::Maddpg];
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Straight => "straight",
            PlannerKind::Apf => "apf",
            PlannerKind::Maddpg => "maddpg",
        }
    }
}

/// Where the hunters and the target start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ScenarioKind {
    /// Hunters and target at random free positions drawn from the seed.
    Random,
    /// The paper's Table 1 start positions on a seeded random obstacle map.
    Paper,
}

impl ScenarioKind {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::Random => "random",
            ScenarioKind::Paper => "paper",
        }
    }
}

/// How the target moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetMode {
    /// The paper's random walk: T(i+1) = T(i) + ξ.
    Random,
    /// With probability `evasive_probability` the step is drawn to move away from the nearest
    /// hunter; otherwise the random walk.
    Evasive,
}

/// What kind of target the hunters chase (`target.behaviour`, `--target`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TargetBehaviour {
    /// The paper's walk: one step per iteration, by `target.mode` (random or evasive).
    Walk,
    /// Moves every tick at `target.speed` × `world.max_speed`, fleeing the hunters it sees
    /// within `target.sensing_range` ([`crate::world::evade`]).
    Evade,
}

impl TargetBehaviour {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            TargetBehaviour::Walk => "walk",
            TargetBehaviour::Evade => "evade",
        }
    }
}

/// The fitness function φ(R, T) the world senses for each robot (larger when closer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FitnessKind {
    /// φ = −‖R − T‖ (the paper's cost is the distance).
    NegativeDistance,
    /// φ = 1 / (1 + ‖R − T‖): bounded, not a distance (trilateration falls back to hfc).
    Inverse,
}

/// The whole configuration of a hunt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Number of hunters N (1..=1024, [`MAX_HUNTERS`]). Default 4, as in the paper's experiment.
    pub hunters: usize,
    /// Strategy that computes each robot's desired position. Default `hfc`.
    pub strategy: StrategyKind,
    /// Planner that drives each robot toward its desired position. Default `maddpg` (the
    /// shipped policy; its hunts capture at least as often as `straight`'s, see README).
    pub planner: PlannerKind,
    /// Start positions: `random` or `paper` (Table 1). Default `random`.
    pub scenario: ScenarioKind,
    pub world: WorldConfig,
    pub target: TargetConfig,
    pub sensing: SensingConfig,
    pub capture: CaptureConfig,
    pub hfc: HfcConfig,
    pub ring: RingConfig,
    pub trilaterate: TrilaterateConfig,
    pub apf: ApfConfig,
    pub swarm: SwarmConfig,
    pub maddpg: MaddpgPlannerConfig,
    pub train: crate::maddpg::TrainConfig,
}

impl Config {
    /// The digest of everything that shapes the hunt: the whole config except `[swarm]`
    /// (supervision, deadlines and restarts, which each host may set for itself). Two hosts
    /// of one swarm must agree on it; the world publishes it with the map (64-bit FNV-1a of
    /// the config's JSON form, [`crate::persist::checksum`]).
    pub fn digest(&self) -> u64 {
        let shaping = Config {
            swarm: SwarmConfig::default(),
            ..self.clone()
        };
        let json = serde_json::to_vec(&shaping).expect("a config always serializes");
        crate::persist::checksum(&json)
    }
}

impl Default for Config {
    fn default() -> Self {
        Config {
            hunters: 4,
            strategy: StrategyKind::Hfc,
            planner: PlannerKind::Maddpg,
            scenario: ScenarioKind::Random,
            world: WorldConfig::default(),
            target: TargetConfig::default(),
            sensing: SensingConfig::default(),
            capture: CaptureConfig::default(),
            hfc: HfcConfig::default(),
            ring: RingConfig::default(),
            trilaterate: TrilaterateConfig::default(),
            apf: ApfConfig::default(),
            swarm: SwarmConfig::default(),
            maddpg: MaddpgPlannerConfig::default(),
            train: crate::maddpg::TrainConfig::default(),
        }
    }
}

/// The world: its size, obstacles, robot bodies and the clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// World width W in metres (x from 0 to W). Range (2, 1000]. Default 20.
    pub width: f32,
    /// World height H in metres (y from 0 to H). Range (2, 1000]. Default 20.
    pub height: f32,
    /// Number of random static obstacles (ignored with `map_file`). Range 0..=200. Default 10.
    pub obstacle_count: usize,
    /// Range [min, max] of an obstacle's size in metres: a disc's radius or a box's half
    /// extent per axis. 0 < min ≤ max. Default [0.4, 1.6].
    pub obstacle_size: [f32; 2],
    /// Fraction of random obstacles that are boxes (the rest are discs). Range [0, 1].
    /// Default 0.5.
    pub box_fraction: f32,
    /// Optional TOML map file with the obstacles (`[[obstacle]]` tables, see README);
    /// replaces the random obstacles. Default none.
    pub map_file: Option<PathBuf>,
    /// Hunter start positions [[x, y], …] overriding the scenario's (one per hunter). Default none.
    pub starts: Option<Vec<[f32; 2]>>,
    /// Target start position [x, y] overriding the scenario's. Default none.
    pub target_start: Option<[f32; 2]>,
    /// Robot body radius in metres (robots are discs). Range (0, 2]. Default 0.25.
    pub robot_radius: f32,
    /// Maximum robot speed in m/s. Range (0, 100]. Default 4.
    pub max_speed: f32,
    /// Control tick length in seconds. Range (0, 1]. Default 0.1.
    pub tick_dt: f32,
    /// Control ticks per HFC iteration (the target moves once per iteration). Range 1..=1000.
    /// Default 10.
    pub ticks_per_iteration: u32,
    /// Iteration limit of a hunt ("max iterations" of eq (7)). Range 1..=100000. Default 200.
    pub max_iterations: u32,
    /// Draws of a random map before giving up when maps keep walling regions off. Default 200.
    pub map_attempts: u32,
    /// Scale the world with the team: when set, `width` and `height` are scaled (keeping
    /// their ratio) so that each hunter has this many square metres, and `obstacle_count`
    /// with the area, so that a large team hunts at the density of a small one (the default
    /// 20 × 20 m, 10 obstacles, 4 hunters is 100). Applied once by [`Config::scale_world`].
    /// Range (0, 100000]. Default none (the world's size is as given).
    pub area_per_hunter: Option<f32>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            width: 20.0,
            height: 20.0,
            obstacle_count: 10,
            obstacle_size: [0.4, 1.6],
            box_fraction: 0.5,
            map_file: None,
            starts: None,
            target_start: None,
            robot_radius: 0.25,
            max_speed: 4.0,
            tick_dt: 0.1,
            ticks_per_iteration: 10,
            max_iterations: 200,
            map_attempts: 200,
            area_per_hunter: None,
        }
    }
}

/// The target's motion: T(i+1) = T(i) + ξ, ξ uniform in [−step, step] per axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetConfig {
    /// Largest step per axis ξ_max in metres (the paper: 1.5). Range [0, 10]. Default 1.5.
    pub step: f32,
    /// Redraws of a step that would leave the world or enter an obstacle before the target
    /// stays put this iteration. Range 1..=10000. Default 20.
    pub max_redraws: u32,
    /// `random` (the paper) or `evasive`. Default `random`.
    pub mode: TargetMode,
    /// Probability p that an evasive target moves away from the nearest hunter. Range [0, 1].
    /// Default 0.5.
    pub evasive_probability: f32,
    /// The target's body radius in metres, kept clear of obstacles. Range [0, 2]. Default 0.25.
    pub radius: f32,
    /// `walk` (one step per iteration, by `mode`; the paper) or `evade` (moves every tick,
    /// flees the hunters it sees). Default `walk`.
    pub behaviour: TargetBehaviour,
    /// `evade`: the target's speed as a multiple of the hunters' `world.max_speed`.
    /// Range (0, 3]. Default 1.
    pub speed: f32,
    /// `evade`: the target sees the hunters within this distance, metres. Range (0, 1000].
    /// Default 6.
    pub sensing_range: f32,
    /// `evade`: candidate headings scored each tick. Range 4..=360. Default 24.
    pub headings: u32,
    /// `evade`: how far ahead each heading is scored (free distance and who gets there
    /// first), metres. Range (0, 100]. Default 4.
    pub lookahead: f32,
    /// How many targets the hunt has (K): each moves and is captured by the rules above, a
    /// captured one stops, and the hunt ends when all are captured; a robot senses the
    /// nearest free one. Range 1..=16. Default 1.
    pub count: u32,
}

impl Default for TargetConfig {
    fn default() -> Self {
        TargetConfig {
            step: 1.5,
            max_redraws: 20,
            mode: TargetMode::Random,
            evasive_probability: 0.5,
            radius: 0.25,
            behaviour: TargetBehaviour::Walk,
            speed: 1.0,
            sensing_range: 6.0,
            headings: 24,
            lookahead: 4.0,
            count: 1,
        }
    }
}

/// What the world tells each robot about the target: its fitness φ(R, T), nothing else.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    /// Fitness function φ: `negative-distance` (−‖R − T‖) or `inverse` (1/(1+‖R − T‖)).
    /// Default `negative-distance`.
    pub fitness: FitnessKind,
    /// Standard deviation of Gaussian noise added to the sensed distance, metres. Range
    /// [0, 10]. Default 0 (off).
    pub noise_std: f32,
    /// Probability that one reading (one robot, one tick) is missing: the robot gets no
    /// fitness ([`crate::world::sensing::NO_READING`]). Range [0, 1). Default 0 (off).
    pub dropout: f32,
    /// Robots whose sensor fails for the rest of the hunt (drawn from the seed). Range
    /// 0..=hunters. Default 0.
    pub failures: usize,
    /// Each failing sensor fails at an iteration drawn uniformly from
    /// 1..=failure_iteration (one drawn past the hunt's last iteration never happens).
    /// Range 1..=100000. Default 20.
    pub failure_iteration: u32,
}

impl Default for SensingConfig {
    fn default() -> Self {
        SensingConfig {
            fitness: FitnessKind::NegativeDistance,
            noise_std: 0.0,
            dropout: 0.0,
            failures: 0,
            failure_iteration: 20,
        }
    }
}

/// When the hunt ends in capture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaptureConfig {
    /// Hunters needed ("at least three hunters"). Range 1..=hunters. Default 3.
    pub min_hunters: usize,
    /// A hunter counts when within this distance of the target, metres. Range (0, 100].
    /// Default 1.5 (the target's largest step per axis).
    pub radius: f32,
    /// Also require the target inside the convex hull of the counted hunters. Default true.
    pub require_hull: bool,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        CaptureConfig {
            min_hunters: 3,
            radius: 1.5,
            require_hull: true,
        }
    }
}

/// The paper's Hybrid Formation Control parameters (section 3.1, eqs (1)–(8)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HfcConfig {
    /// λ, the antagonism proportion factor: the antagonist count N_A is an integer in
    /// [(N−1)/(λ+1), (N−1)/λ]. Range [1, 32] (the paper's N/2 bound is not enforced, so a
    /// config serves any swarm size). Default 2 (N_A = 1 for N = 4).
    pub lambda: f32,
    /// Explicit antagonist count overriding λ. Range 0..=N−1. Default none (use λ).
    pub antagonists: Option<usize>,
    /// ψ, the number of global search directions of eq (3). Range 3..=360. Default 8.
    pub psi: u32,
    /// l1, directions searched clockwise of the leader's bearing, eq (4). Range 0..ψ. Default 1.
    pub l1: u32,
    /// l2, directions searched anticlockwise of the leader's bearing, eq (4). Range 0..ψ.
    /// Default 1.
    pub l2: u32,
    /// σ, the convergence factor of eq (5): Dconv = σ (1/W + 1/H)⁻¹. Range (0, 1]. Default 0.5.
    pub sigma: f32,
    /// S, the step factor of eq (8): β = range·S, γ = ¾·range·S, α = 2·range·S. Range (0, 1).
    /// Default 0.08.
    pub step_factor: f32,
    /// Range (lo, hi] of the deviation factors ε of eq (6). 0 ≤ lo < hi ≤ 1. Default [0, 1].
    pub epsilon_range: [f32; 2],
    /// τ_max of eq (7): τ uniform in [0, τ_max − i/max_iter]. Range (0, 4]. Default 2.
    pub tau_max: f32,
    /// Clearance of a corrected desired position from obstacles and walls, metres (≥ the
    /// robot radius). Default 0.3.
    pub clearance: f32,
    /// Positions an antagonist remembers for stuck detection (Algorithm 2). Range 1..=100.
    /// Default 8.
    pub stuck_memory: usize,
    /// Visits to (nearly) the same remembered position that mark an antagonist stuck.
    /// Range 2..=stuck_memory. Default 3.
    pub stuck_visits: usize,
    /// Trial-step length of the probing leader, as a multiple of β. Range (0, 10]. Default 1.
    pub probe_step: f32,
}

impl Default for HfcConfig {
    fn default() -> Self {
        HfcConfig {
            lambda: 2.0,
            antagonists: None,
            psi: 8,
            l1: 1,
            l2: 1,
            sigma: 0.5,
            step_factor: 0.08,
            epsilon_range: [0.0, 1.0],
            tau_max: 2.0,
            clearance: 0.3,
            stuck_memory: 8,
            stuck_visits: 3,
            probe_step: 1.0,
        }
    }
}

/// `hfc-ring`: followers take evenly spaced slots on a ring around the leader.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RingConfig {
    /// Ring radius in metres. Range (0, 10]. Default 1.
    pub radius: f32,
    /// Antagonist count for `hfc-ring`. Range 0..=N−1. Default 0.
    pub antagonists: usize,
}

impl Default for RingConfig {
    fn default() -> Self {
        RingConfig {
            radius: 1.0,
            antagonists: 0,
        }
    }
}

/// `hfc-trilaterate` (and the oracle's ring): estimate the target, ring around it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrilaterateConfig {
    /// Ring radius around the (estimated) target in metres. Range (0, 10]. Default 0.9.
    pub radius: f32,
    /// Smallest acceptable ratio of the least-squares matrix's eigenvalues (min/max): below
    /// it the robots are too nearly collinear and the strategy falls back to `hfc`.
    /// Range (0, 1). Default 0.02.
    pub min_conditioning: f32,
}

impl Default for TrilaterateConfig {
    fn default() -> Self {
        TrilaterateConfig {
            radius: 0.9,
            min_conditioning: 0.02,
        }
    }
}

/// The artificial potential field planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ApfConfig {
    /// Attraction gain toward Dp (1/s). Range (0, 1000]. Default 4.
    pub attraction: f32,
    /// Repulsion gain from obstacles and robots. Range [0, 1000]. Default 1.5.
    pub repulsion: f32,
    /// Distance within which obstacles and robots repel, metres (surface to surface).
    /// Range (0, 10]. Default 0.6.
    pub influence: f32,
    /// Ticks without progress toward Dp after which the local-minimum escape (follow the
    /// obstacle boundary) switches on. Range 1..=1000. Default 3.
    pub stall_ticks: u32,
}

impl Default for ApfConfig {
    fn default() -> Self {
        ApfConfig {
            attraction: 4.0,
            repulsion: 1.5,
            influence: 0.6,
            stall_ticks: 3,
        }
    }
}

/// The learned planner (`planner = "maddpg"`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaddpgPlannerConfig {
    /// The policy's weights file (`.safetensors`, its `.json` sidecar beside it), as given
    /// (a relative path is relative to the working directory). Default none: the shipped
    /// policy (`policies/planner-lateral.safetensors` of the source tree), embedded in the
    /// executable.
    pub policy: Option<PathBuf>,
}

/// The multi-process swarm: lock-step deadlines, the lost rule, and supervision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwarmConfig {
    /// Soft deadline of a tick, ms: after it, the world checks whether each silent robot's
    /// process still runs; a dead, stopped or zombie robot misses the tick at once, a running
    /// one is waited for (a slow tick on a busy machine is not a fault). Range 1..=60000.
    /// Default 50.
    pub deadline_ms: u64,
    /// Hard deadline for a robot whose process runs but does not answer, ms. Range
    /// deadline_ms..=600000. Default 5000.
    pub stall_timeout_ms: u64,
    /// Missed deadlines in a row after which a robot is marked lost (its body stays as an
    /// obstacle, it takes no role). Range 1..=1000. Default 3.
    pub lost_after: u32,
    /// Restart intensity: a child restarted more than `max_restarts` times within
    /// `restart_window_s` seconds is left down and reported. Range 0..=1000. Default 5.
    pub max_restarts: u32,
    /// The restart intensity window, seconds. Range (0, 86400]. Default 30.
    pub restart_window_s: f64,
    /// First restart backoff, ms; doubles with each restart inside the window. Range
    /// 0..=60000. Default 100.
    pub backoff_initial_ms: u64,
    /// Largest restart backoff, ms. Range backoff_initial_ms..=600000. Default 2000.
    pub backoff_max_ms: u64,
    /// Grace period between SIGTERM and SIGKILL at shutdown, ms. Range 0..=60000. Default 2000.
    pub grace_ms: u64,
    /// Health timeout, ms: a robot the world has marked lost for this long while its process
    /// still exists (hung, stopped) is killed by the launcher and restarted like a crashed
    /// one. 0 = never (a lost robot may rejoin whenever it speaks again). Range 0 or
    /// 100..=3600000. Default 10000.
    pub health_timeout_ms: u64,
}

impl Default for SwarmConfig {
    fn default() -> Self {
        SwarmConfig {
            deadline_ms: 50,
            stall_timeout_ms: 5000,
            lost_after: 3,
            max_restarts: 5,
            restart_window_s: 30.0,
            backoff_initial_ms: 100,
            backoff_max_ms: 2000,
            grace_ms: 2000,
            health_timeout_ms: 10_000,
        }
    }
}

impl SwarmConfig {
    /// The backoff before restart number `k` (0-based) inside one window.
    pub fn backoff_ms(&self, k: u32) -> u64 {
        let shift = k.min(30);
        self.backoff_initial_ms
            .saturating_mul(1u64 << shift)
            .min(self.backoff_max_ms)
    }

    /// The shortest time in which `max_restarts + 1` restarts can happen (the sum of their
    /// backoffs), ms: the intensity limit can trigger only if this fits in the window.
    pub fn fastest_storm_ms(&self) -> u64 {
        (0..=self.max_restarts).map(|k| self.backoff_ms(k)).sum()
    }
}

fn check_finite(key: &str, v: f32) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(key, v, "must be a finite number"))
    }
}

fn check_range(key: &str, v: f32, lo: f32, hi: f32, lo_open: bool) -> Result<(), ConfigError> {
    check_finite(key, v)?;
    let ok_lo = if lo_open { v > lo } else { v >= lo };
    if ok_lo && v <= hi {
        Ok(())
    } else {
        let open = if lo_open { "(" } else { "[" };
        Err(invalid(
            key,
            v,
            format!("allowed range is {open}{lo}, {hi}]"),
        ))
    }
}

/// The most targets a hunt may have (`target.count`).
pub const MAX_TARGETS: usize = 16;

fn check_count(key: &str, v: usize, lo: usize, hi: usize) -> Result<(), ConfigError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(key, v, format!("allowed range is {lo}..={hi}")))
    }
}

impl Config {
    /// Parse a TOML text (unknown keys and wrong types are errors). Does not validate.
    pub fn from_toml_str(text: &str, origin: Option<&Path>) -> Result<Config, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.map(Path::to_path_buf),
            message: e.to_string(),
        })
    }

    /// Read and parse a TOML file. Does not validate.
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Config::from_toml_str(&text, Some(path))
    }

    /// The antagonist count N_A for `n` alive robots: `hfc.antagonists` if set, else the
    /// interval of λ ([`crate::hfc::roles::antagonist_count`]); never more than n − 1.
    pub fn antagonist_count(&self, n: usize) -> usize {
        match self.hfc.antagonists {
            Some(a) => a.min(n.saturating_sub(1)),
            None => crate::hfc::roles::antagonist_count(n, self.hfc.lambda),
        }
    }

    /// Applies `world.area_per_hunter` (then clears it, so applying twice changes nothing and a
    /// config written after it, as the launcher writes one for its children, is final): the
    /// world's sides are scaled by s = √(area · hunters / (width · height)) and the obstacle
    /// count by s². Without `area_per_hunter` the config is unchanged.
    pub fn scale_world(&mut self) {
        let w = &mut self.world;
        let Some(area) = w.area_per_hunter.take() else {
            return;
        };
        let s = (area * self.hunters as f32 / (w.width * w.height)).sqrt();
        if !s.is_finite() || s <= 0.0 {
            return;
        }
        w.width *= s;
        w.height *= s;
        w.obstacle_count = (w.obstacle_count as f32 * s * s).round() as usize;
    }

    /// Check every value's range and the consistency of the whole; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_count("hunters", self.hunters, 1, MAX_HUNTERS)?;
        let w = &self.world;
        check_range("world.width", w.width, 2.0, 1000.0, true)?;
        check_range("world.height", w.height, 2.0, 1000.0, true)?;
        check_count("world.obstacle_count", w.obstacle_count, 0, MAX_OBSTACLES)?;
        if let Some(a) = w.area_per_hunter {
            check_range("world.area_per_hunter", a, 0.0, 100_000.0, true)?;
        }
        check_range(
            "world.obstacle_size[0]",
            w.obstacle_size[0],
            0.0,
            100.0,
            true,
        )?;
        check_range(
            "world.obstacle_size[1]",
            w.obstacle_size[1],
            0.0,
            100.0,
            true,
        )?;
        if w.obstacle_size[0] > w.obstacle_size[1] {
            return Err(invalid(
                "world.obstacle_size",
                format!("{:?}", w.obstacle_size),
                "min must not exceed max",
            ));
        }
        let half_min = 0.5 * w.width.min(w.height);
        if w.obstacle_size[1] >= half_min {
            return Err(invalid(
                "world.obstacle_size[1]",
                w.obstacle_size[1],
                format!("must be below half the world's smaller side ({half_min})"),
            ));
        }
        check_range("world.box_fraction", w.box_fraction, 0.0, 1.0, false)?;
        check_range("world.robot_radius", w.robot_radius, 0.0, 2.0, true)?;
        check_range("world.max_speed", w.max_speed, 0.0, 100.0, true)?;
        check_range("world.tick_dt", w.tick_dt, 0.0, 1.0, true)?;
        check_count(
            "world.ticks_per_iteration",
            w.ticks_per_iteration as usize,
            1,
            1000,
        )?;
        check_count(
            "world.max_iterations",
            w.max_iterations as usize,
            1,
            100_000,
        )?;
        check_count("world.map_attempts", w.map_attempts as usize, 1, 100_000)?;
        if let Some(starts) = &w.starts {
            if starts.len() != self.hunters {
                return Err(invalid(
                    "world.starts",
                    format!("{} positions", starts.len()),
                    format!("needs exactly one position per hunter ({})", self.hunters),
                ));
            }
            for (i, s) in starts.iter().enumerate() {
                self.check_point(&format!("world.starts[{i}]"), *s, w.robot_radius)?;
            }
            for i in 0..starts.len() {
                for j in 0..i {
                    let d = ((starts[i][0] - starts[j][0]).powi(2)
                        + (starts[i][1] - starts[j][1]).powi(2))
                    .sqrt();
                    if d < 2.0 * w.robot_radius {
                        return Err(invalid(
                            &format!("world.starts[{i}]"),
                            format!("{:?}", starts[i]),
                            format!(
                                "overlaps hunter {j}'s start (robots are discs of radius {})",
                                w.robot_radius
                            ),
                        ));
                    }
                }
            }
        }
        if let Some(t) = w.target_start {
            self.check_point("world.target_start", t, self.target.radius)?;
        }
        let t = &self.target;
        check_range("target.step", t.step, 0.0, 10.0, false)?;
        check_count("target.max_redraws", t.max_redraws as usize, 1, 10_000)?;
        check_range(
            "target.evasive_probability",
            t.evasive_probability,
            0.0,
            1.0,
            false,
        )?;
        check_range("target.radius", t.radius, 0.0, 2.0, false)?;
        check_range("target.speed", t.speed, 0.0, 3.0, true)?;
        check_range("target.sensing_range", t.sensing_range, 0.0, 1000.0, true)?;
        check_count("target.headings", t.headings as usize, 4, 360)?;
        check_range("target.lookahead", t.lookahead, 0.0, 100.0, true)?;
        check_count("target.count", t.count as usize, 1, MAX_TARGETS)?;
        let se = &self.sensing;
        check_range("sensing.noise_std", se.noise_std, 0.0, 10.0, false)?;
        check_range("sensing.dropout", se.dropout, 0.0, 1.0, false)?;
        if se.dropout >= 1.0 {
            return Err(invalid(
                "sensing.dropout",
                se.dropout,
                "allowed range is [0, 1)",
            ));
        }
        check_count("sensing.failures", se.failures, 0, self.hunters)?;
        check_count(
            "sensing.failure_iteration",
            se.failure_iteration as usize,
            1,
            100_000,
        )?;
        let c = &self.capture;
        check_count("capture.min_hunters", c.min_hunters, 1, self.hunters)?;
        check_range("capture.radius", c.radius, 0.0, 100.0, true)?;
        let h = &self.hfc;
        // The paper bounds λ by N/2; that bound is not enforced so one config serves every
        // swarm size (the interval of N_A still applies, see `antagonist_count`).
        check_range("hfc.lambda", h.lambda, 1.0, (MAX_HUNTERS / 2) as f32, false)?;
        if let Some(a) = h.antagonists {
            check_count("hfc.antagonists", a, 0, self.hunters - 1)?;
        }
        check_count("hfc.psi", h.psi as usize, 3, 360)?;
        check_count("hfc.l1", h.l1 as usize, 0, h.psi as usize - 1)?;
        check_count("hfc.l2", h.l2 as usize, 0, h.psi as usize - 1)?;
        check_range("hfc.sigma", h.sigma, 0.0, 1.0, true)?;
        check_range("hfc.step_factor", h.step_factor, 0.0, 1.0, true)?;
        if h.step_factor >= 1.0 {
            return Err(invalid(
                "hfc.step_factor",
                h.step_factor,
                "allowed range is (0, 1)",
            ));
        }
        check_range("hfc.epsilon_range[0]", h.epsilon_range[0], 0.0, 1.0, false)?;
        check_range("hfc.epsilon_range[1]", h.epsilon_range[1], 0.0, 1.0, true)?;
        if h.epsilon_range[0] >= h.epsilon_range[1] {
            return Err(invalid(
                "hfc.epsilon_range",
                format!("{:?}", h.epsilon_range),
                "needs 0 <= lo < hi <= 1",
            ));
        }
        check_range("hfc.tau_max", h.tau_max, 0.0, 4.0, true)?;
        check_range("hfc.clearance", h.clearance, w.robot_radius, 10.0, false)?;
        check_count("hfc.stuck_memory", h.stuck_memory, 1, 100)?;
        check_count("hfc.stuck_visits", h.stuck_visits, 2, h.stuck_memory.max(2))?;
        check_range("hfc.probe_step", h.probe_step, 0.0, 10.0, true)?;
        check_range("ring.radius", self.ring.radius, 0.0, 10.0, true)?;
        check_count(
            "ring.antagonists",
            self.ring.antagonists,
            0,
            self.hunters - 1,
        )?;
        let tr = &self.trilaterate;
        check_range("trilaterate.radius", tr.radius, 0.0, 10.0, true)?;
        check_range(
            "trilaterate.min_conditioning",
            tr.min_conditioning,
            0.0,
            1.0,
            true,
        )?;
        let a = &self.apf;
        check_range("apf.attraction", a.attraction, 0.0, 1000.0, true)?;
        check_range("apf.repulsion", a.repulsion, 0.0, 1000.0, false)?;
        check_range("apf.influence", a.influence, 0.0, 10.0, true)?;
        check_count("apf.stall_ticks", a.stall_ticks as usize, 1, 1000)?;
        let sw = &self.swarm;
        check_count("swarm.deadline_ms", sw.deadline_ms as usize, 1, 60_000)?;
        check_count(
            "swarm.stall_timeout_ms",
            sw.stall_timeout_ms as usize,
            sw.deadline_ms as usize,
            600_000,
        )?;
        check_count("swarm.lost_after", sw.lost_after as usize, 1, 1000)?;
        check_count("swarm.max_restarts", sw.max_restarts as usize, 0, 1000)?;
        if !(sw.restart_window_s.is_finite()
            && sw.restart_window_s > 0.0
            && sw.restart_window_s <= 86_400.0)
        {
            return Err(invalid(
                "swarm.restart_window_s",
                sw.restart_window_s,
                "allowed range is (0, 86400]",
            ));
        }
        check_count(
            "swarm.backoff_initial_ms",
            sw.backoff_initial_ms as usize,
            0,
            60_000,
        )?;
        check_count(
            "swarm.backoff_max_ms",
            sw.backoff_max_ms as usize,
            sw.backoff_initial_ms as usize,
            600_000,
        )?;
        check_count("swarm.grace_ms", sw.grace_ms as usize, 0, 60_000)?;
        if sw.health_timeout_ms != 0 {
            check_count(
                "swarm.health_timeout_ms",
                sw.health_timeout_ms as usize,
                100,
                3_600_000,
            )?;
        }
        let storm = sw.fastest_storm_ms() as f64;
        if storm >= sw.restart_window_s * 1000.0 {
            return Err(invalid(
                "swarm.restart_window_s",
                sw.restart_window_s,
                format!(
                    "the window can never trigger: {} restarts take at least {storm} ms of backoff",
                    sw.max_restarts + 1
                ),
            ));
        }
        self.train.validate()?;
        if self.planner == PlannerKind::Maddpg {
            // A policy file is input too: refuse a missing or damaged one here, before any
            // hunt starts (loaded once per process, then shared by every robot).
            crate::planner::maddpg::shared_policy(self).map_err(|e| {
                invalid(
                    "maddpg.policy",
                    crate::planner::maddpg::policy_path(self).display(),
                    e.to_string(),
                )
            })?;
        }
        // A world must leave room for the hunters: their bodies may cover at most half of it.
        let area = w.width * w.height;
        let bodies = self.hunters as f32 * std::f32::consts::PI * (w.robot_radius * 2.0).powi(2);
        if bodies > 0.5 * area {
            return Err(invalid(
                "hunters",
                self.hunters,
                format!(
                    "{} robots of radius {} do not fit a {}x{} world; give the world more room \
                     (in a --config file: `[world] area_per_hunter = 100.0`, which grows the \
                     world and its obstacles with N at the default density, or a larger \
                     `width` and `height`)",
                    self.hunters, w.robot_radius, w.width, w.height
                ),
            ));
        }
        Ok(())
    }

    fn check_point(&self, key: &str, p: [f32; 2], margin: f32) -> Result<(), ConfigError> {
        check_finite(key, p[0])?;
        check_finite(key, p[1])?;
        let w = &self.world;
        if p[0] < margin || p[0] > w.width - margin || p[1] < margin || p[1] > w.height - margin {
            return Err(invalid(
                key,
                format!("{p:?}"),
                format!(
                    "must lie inside the world, at least {margin} from its edges ([0, {}] x [0, {}])",
                    w.width, w.height
                ),
            ));
        }
        Ok(())
    }
}

/// The full default configuration as commented TOML (`swarm config --print-default`).
/// A unit test keeps it equal to `Config::default()`.
pub const DEFAULT_CONFIG_TOML: &str = r#"# hfc-swarm configuration: every key with its default. Unknown keys are errors.
# Ranges are checked by `swarm config --check FILE`; a bad value exits with code 2.

# Number of hunters N, 1..=1024.
hunters = 4
# Strategy for desired positions: hfc | hfc-ring | hfc-trilaterate | hfc-encircle |
# greedy-oracle | random.
strategy = "hfc"
# Planner toward the desired position: straight | apf | maddpg (the learned policy, maddpg.policy).
planner = "maddpg"
# Start positions: random | paper (Table 1 on a seeded random map).
scenario = "random"

[world]
# World width W in metres, (2, 1000].
width = 20.0
# World height H in metres, (2, 1000].
height = 20.0
# Number of random static obstacles, 0..=200 (ignored with map_file).
obstacle_count = 10
# [min, max] obstacle size in metres: disc radius or box half extent per axis.
obstacle_size = [0.4, 1.6]
# Fraction of random obstacles that are boxes, [0, 1].
box_fraction = 0.5
# Optional TOML map file of [[obstacle]] tables, replacing random obstacles.
# map_file = "maps/example.toml"
# Optional hunter start positions, one [x, y] per hunter.
# starts = [[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [4.0, 1.0]]
# Optional target start position [x, y].
# target_start = [10.0, 10.0]
# Robot body radius in metres, (0, 2].
robot_radius = 0.25
# Maximum robot speed in m/s, (0, 100].
max_speed = 4.0
# Control tick length in seconds, (0, 1].
tick_dt = 0.1
# Control ticks per HFC iteration (the target moves once per iteration), 1..=1000.
ticks_per_iteration = 10
# Iteration limit of a hunt, 1..=100000.
max_iterations = 200
# Random map draws before giving up when maps keep walling regions off, 1..=100000.
map_attempts = 200

[target]
# Largest step per axis ξ in metres (T(i+1) = T(i) + ξ, ξ uniform in [-step, step]), [0, 10].
step = 1.5
# Redraws of a step that would leave the world or enter an obstacle, 1..=10000.
max_redraws = 20
# random (the paper) | evasive (moves away from the nearest hunter with probability p).
mode = "random"
# Probability p of an evasive step, [0, 1].
evasive_probability = 0.5
# Target body radius in metres, kept clear of obstacles, [0, 2].
radius = 0.25
# walk (one step per iteration by `mode`, the paper) | evade (moves every tick, flees the
# hunters it sees: the best of `headings` candidate headings by free distance and by how much
# sooner than any hunter it reaches the point `lookahead` ahead).
behaviour = "walk"
# evade: speed as a multiple of the hunters' world.max_speed, (0, 3].
speed = 1.0
# evade: the target sees hunters within this distance, metres, (0, 1000].
sensing_range = 6.0
# evade: candidate headings scored every tick, 4..=360.
headings = 24
# evade: how far ahead a heading is scored, metres, (0, 100].
lookahead = 4.0

[sensing]
# Fitness φ(R, T): negative-distance (-|R-T|) | inverse (1/(1+|R-T|)).
fitness = "negative-distance"
# Standard deviation of Gaussian noise on the sensed distance in metres, [0, 10]; 0 = off.
noise_std = 0.0
# Probability that a reading (one robot, one tick) is missing, [0, 1); 0 = off.
dropout = 0.0
# Robots whose sensor fails for the rest of the hunt (chosen from the seed), 0..=hunters.
failures = 0
# A failing sensor fails at an iteration drawn uniformly from 1..=failure_iteration
# (one past the hunt's end never happens), 1..=100000.
failure_iteration = 20

[capture]
# Hunters needed for a capture, 1..=hunters.
min_hunters = 3
# A hunter counts within this distance of the target, metres, (0, 100].
radius = 1.5
# Also require the target inside the convex hull of the counted hunters.
require_hull = true

[hfc]
# λ, antagonism proportion factor: N_A in [(N-1)/(λ+1), (N-1)/λ], λ in [1, 32].
lambda = 2.0
# Optional explicit antagonist count overriding λ, 0..=N-1.
# antagonists = 1
# ψ, number of global search directions of eq (3), 3..=360.
psi = 8
# l1, directions searched on one side of the leader's bearing, eq (4), 0..ψ.
l1 = 1
# l2, directions searched on the other side, eq (4), 0..ψ.
l2 = 1
# σ, convergence factor of eq (5): Dconv = σ (1/W + 1/H)^-1, (0, 1].
sigma = 0.5
# S, step factor of eq (8): β = range·S, γ = ¾β, α = 2β, (0, 1).
step_factor = 0.08
# Range (lo, hi] of the deviation factors ε of eq (6), 0 <= lo < hi <= 1.
epsilon_range = [0.0, 1.0]
# τ_max of eq (7): τ uniform in [0, τ_max - i/max_iter], (0, 4].
tau_max = 2.0
# Clearance of a corrected desired position from obstacles and walls, metres (>= robot_radius).
clearance = 0.3
# Positions an antagonist remembers for stuck detection, 1..=100.
stuck_memory = 8
# Visits to the same remembered position that mark an antagonist stuck, 2..=stuck_memory.
stuck_visits = 3
# Trial-step length of the probing leader, as a multiple of β, (0, 10].
probe_step = 1.0

[ring]
# hfc-ring: radius of the followers' ring around the leader, metres, (0, 10].
radius = 1.0
# hfc-ring: antagonist count, 0..=N-1.
antagonists = 0

[trilaterate]
# hfc-trilaterate and greedy-oracle: ring radius around the (estimated) target, metres, (0, 10].
radius = 0.9
# Smallest eigenvalue ratio of the least-squares matrix before falling back to hfc, (0, 1].
min_conditioning = 0.02

[apf]
# Attraction gain toward the desired position, 1/s, (0, 1000].
attraction = 4.0
# Repulsion gain from obstacles, walls and robots, [0, 1000].
repulsion = 1.5
# Distance (surface to surface) within which bodies repel, metres, (0, 10].
influence = 0.6
# Ticks without progress before the local-minimum escape (boundary following), 1..=1000.
stall_ticks = 3

[swarm]
# Soft tick deadline, ms: then a silent robot whose process is dead or stopped misses the
# tick; a running one is waited for. 1..=60000.
deadline_ms = 50
# Hard deadline for a running robot that does not answer, ms, deadline_ms..=600000.
stall_timeout_ms = 5000
# Missed deadlines in a row before a robot is marked lost, 1..=1000.
lost_after = 3
# Restart intensity: more than max_restarts restarts within restart_window_s leaves a child down.
max_restarts = 5
# Restart intensity window, seconds, (0, 86400].
restart_window_s = 30.0
# First restart backoff, ms (doubles per restart in the window), 0..=60000.
backoff_initial_ms = 100
# Largest restart backoff, ms, backoff_initial_ms..=600000.
backoff_max_ms = 2000
# Grace period between SIGTERM and SIGKILL at shutdown, ms, 0..=60000.
grace_ms = 2000
# A robot lost this long while its process exists (hung) is killed and restarted, ms;
# 0 = never, else 100..=3600000.
health_timeout_ms = 10000

[maddpg]
# The learned planner's policy file (.safetensors with its .json sidecar beside it); relative
# paths are relative to the working directory. Unset: the shipped policy, embedded in the
# executable (policies/planner-lateral.safetensors of the source tree).
# policy = "policies/planner-lateral.safetensors"

[train]
# `swarm train`: environments played at once, one episode (one iteration) each per round, 1..=4096.
envs = 32
# Hunts (configured strategy, straight planner) whose iteration starts make the scenario pool, 1..=100000.
hunts = 200
# Probability that a robot's Dp is replaced by a random accessible point within reach, [0, 1].
random_dp_fraction = 0.3
# Exploration noise (std of Gaussian noise per action component) at the start, [0, 2].
noise_start = 0.5
# Exploration noise after noise_decay_steps transitions, [0, 2].
noise_end = 0.05
# Transitions over which the noise decays linearly, >= 1.
noise_decay_steps = 400000
# Rounds between checkpoints (one is always written at the end), >= 1.
checkpoint_every = 1000
# Checkpoints kept, 1..=100.
keep_checkpoints = 2
# Episodes each agent's actor plays when the shipped one is picked, 1..=100000.
select_episodes = 100
# Seed of the selection episodes (those of `swarm eval planner --seed select_seed`), 0..=999.
select_seed = 500
# Updates between scorings of every agent as a candidate policy (OUT/candidates/); 0 = at the end only.
select_every = 0
# Shipped: fewest contacts among candidates within this success margin of the best (and at
# least straight's success when the best reaches it), [0, 1].
select_margin = 0.0
# Whole hunts (seeds select_seed..) each candidate also plays; its collisions per hunt then
# count in the rule, 0..=500 (select_seed + select_hunts <= 1000); 0 = none.
select_hunts = 0
# Candidates above this path ratio are not shipped while one within it passes; 0 = no limit, else [1, 10].
select_max_path_ratio = 0.0
# Lateral bound (metres) written into the shipped policy's spec after the selection; training
# and the candidates' scores run without it; [0, 100], 0 = none (see [train.observation]).
ship_lateral_radius = 0.0

[train.observation]
# Range readings in the ring around the robot, 1..=64.
rays = 16
# Largest free distance a ray reports, metres, (0, 100].
ray_range = 3.0
# Nearest other robots observed, 0..=16.
neighbours = 3
# Robots farther than this count as absent, metres, (0, 100].
neighbour_range = 4.0
# Dp relative to the robot is clipped to this length, metres, (0, 100].
goal_clip = 5.0
# Also check each move against the other robots one tick ahead at their observed velocity.
safety_filter = false
# How an action a in [-1, 1]^2 becomes a velocity: "absolute" = a * max_speed, "residual" =
# max_speed * (unit(Dp - pose) + a), a deviation from driving straight at Dp.
action = "absolute"
# Largest angle between a move and the direction to Dp, degrees, [0, 90]; a command beyond it
# keeps its part toward Dp, its sideways part cut (pointing away: stop); 0 = no limit.
max_turn = 0.0
# With max_turn: a command pointing away from Dp backs off (its sideways part cut to max_turn
# from the line through Dp) instead of stopping the robot.
turn_back = false
# Within this distance of Dp, metres, a command's sideways part (across the direction to Dp)
# is scaled by distance / lateral_radius, [0, 100]; 0 = no scaling.
lateral_radius = 0.0

[train.reward]
# Reward per metre of progress toward Dp, [0, 100].
progress = 1.0
# Penalty for a move that stopped at a contact, [0, 100].
contact = 0.5
# Penalty per metre moved (charges detours that progress pays back), [0, 100].
path = 0.0
# Penalty per tick before arrival, [0, 10].
time = 0.01
# Bonus on the tick the robot first arrives, [0, 100].
arrival = 1.0
# Distance to Dp that counts as arrived, metres, (0, 10].
arrive_radius = 0.1

[train.learner]
# MADDPG hyperparameters; defaults are the reference implementation's (Lowe et al. 2017).
# Adam learning rate of every actor, (0, 1].
actor_lr = 0.01
# Adam learning rate of every critic, (0, 1].
critic_lr = 0.01
# Adam first-moment decay, [0, 1).
adam_beta1 = 0.9
# Adam second-moment decay, [0, 1).
adam_beta2 = 0.999
# Adam epsilon, (0, 1).
adam_eps = 1e-8
# Discount factor γ of the TD target, [0, 1].
gamma = 0.95
# Soft-update rate τ of the target networks, (0, 1].
tau = 0.01
# Transitions per minibatch, >= 1.
batch_size = 1024
# Hidden layer widths of every actor (ReLU), each 1..=256.
actor_hidden = [64, 64]
# Hidden layer widths of every critic (ReLU), each >= 1.
critic_hidden = [64, 64]
# Largest global gradient L2 norm per network, > 0.
grad_clip = 0.5
# Weight of the actor's pre-tanh action regulariser, >= 0.
actor_reg = 0.001
# Replay buffer capacity in transitions, >= batch_size.
buffer_capacity = 1000000
# Transitions collected before the first update, batch_size..=buffer_capacity.
learning_starts = 25600
# Transitions between updates, >= 1.
update_every = 100
# per_agent (each agent draws its own minibatch, as the paper) | shared.
minibatch = "per_agent"
# One actor and one critic Q(o_i, a_i) shared by all agents, trained on every agent's rows.
shared = false
# Updates at the start that step the critics only (the actors held). Unset: 0 in `swarm train`
# (actors and critics start together from the seed), 300 in the online trainer, whose actors
# start as a trained policy and whose critics do not.
# critic_warmup = 300
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_printed_default_is_the_default() {
        let parsed = Config::from_toml_str(DEFAULT_CONFIG_TOML, None).expect("parses");
        assert_eq!(parsed, Config::default());
        parsed.validate().expect("default is valid");
    }
}
