//! The supervisor behind `swarm-launch`: starts the world, the robots and (with `--train`)
//! the trainer, reaps every child
//! the moment it exits (a zombie looks alive to iceoryx2), cleans a dead child's shared
//! memory through iceoryx2's dead-node cleanup, restarts it by the [`restart`] policy with a
//! new generation, answers `swarm-ctl`, and shuts everything down (SIGTERM, then SIGKILL after
//! the grace period) on Ctrl-C, `swarm-ctl stop`, or the end of the hunt.
//!
//! The trainer is supervised like the others (same restart policy, a new generation per
//! start); it resumes from its checkpoint directory, which outlives the launch.
//!
//! A launch runs the whole swarm on this host ([`LaunchRole::All`], the default), or one
//! host's share of a swarm spread over several ([`LaunchRole::World`]: the world, maybe some
//! robots, and a `swarm-bridge`; [`LaunchRole::Robots`]: some robots and a bridge). The other hosts' robots
//! are then the world's remote members: they are neither started nor restarted here, and the
//! status reports them alive as long as the world counts them in.
//!
//! Every child is this launcher's own executable again, started with the role's name as
//! `argv[0]` ([`super::role`]), so a launcher needs no sibling binaries.
//!
//! Invariants: children live in their own process group and die with the launcher
//! (`PR_SET_PDEATHSIG`), so none outlives it; when `run` returns, no child runs and nothing of
//! the swarm is left in shared memory.
//!
//! [`restart`]: super::restart

use super::restart::{ExitKind, RestartDecision, RestartTracker};
use super::role::Role;
use super::token::ControlToken;
use crate::ipc::{
    Flow, IpcError, NodeLiveness, SignalHandlingMode, SwarmNode, SwarmScope, WaitStrategy,
};
use crate::swarm::WorldResult;
use crate::swarm::refusals::RefusalReport;
use crate::swarm::world_node::RESULT_KIND;
use hfc_core::config::Config;
use hfc_core::lockstep::DropReason;
use hfc_core::persist;
use shm_layout::control::{
    PROCESS_BRIDGE, PROCESS_ROBOT, PROCESS_TRAINER, PROCESS_WORLD, REQUEST_KILL, REQUEST_RESTART,
    REQUEST_STATUS, REQUEST_STOP,
};
use shm_layout::header::{SENDER_LAUNCHER, SENDER_WORLD};
use shm_layout::{ControlReply, ControlRequest, Header, MAX_PROCESSES, ProcessStatus, Service};
use std::io::{IsTerminal, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Why a launch failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A process of this swarm id is already running.
    #[error(
        "swarm {swarm_id:?} is already running ({what}, pid {pid}); pick another --swarm-id or stop it with `swarm-ctl --swarm-id {swarm_id} stop`"
    )]
    AlreadyRunning {
        swarm_id: String,
        what: String,
        pid: i32,
    },
    /// A child could not be started at all.
    #[error("cannot start {what} ({path}): {source}")]
    Spawn {
        what: String,
        path: PathBuf,
        source: std::io::Error,
    },
    /// The run directory could not be prepared.
    #[error("run directory {path}: {message}")]
    RunDir { path: PathBuf, message: String },
    /// A robot of a robots host refused to join with the bad-input code (it says why on
    /// stderr, e.g. the world runs another `--seed`): this host's flags do not fit the swarm.
    #[error("robot {id} refused to join the swarm (exit 2, its message above says why)")]
    RobotRefused { id: usize },
    /// The world exited with the bad-input code (it says why on stderr, e.g. a world no random
    /// map of fits): restarting it could only fail again.
    #[error("the world refused the hunt (exit 2, its message above says why)")]
    WorldRefused,
    /// The world was restarted too often and left down: the hunt cannot go on.
    #[error("the world process kept crashing and was given up after {restarts} restarts")]
    WorldGivenUp { restarts: u32 },
    /// This host's bridge was restarted too often (or exited for good): the host is cut off.
    #[error("swarm-bridge kept failing and was given up after {restarts} restarts")]
    BridgeGivenUp { restarts: u32 },
}

/// Zenoh endpoints of this host's bridge.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BridgeEndpoints {
    /// `tcp/ADDR:PORT` endpoints to listen on.
    pub listen: Vec<String>,
    /// `tcp/ADDR:PORT` endpoints to connect to.
    pub connect: Vec<String>,
}

/// Which part of the swarm this launch runs.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum LaunchRole {
    /// The world and every robot, on this host, over iceoryx2 only.
    #[default]
    All,
    /// The world, these robots (often none) and a bridge; the other robots are on other
    /// hosts.
    World {
        ids: Vec<usize>,
        bridge: BridgeEndpoints,
    },
    /// These robots and a bridge; the world is on another host. The launch ends when all of
    /// them have finished (the world said the hunt is over) or been given up.
    Robots {
        ids: Vec<usize>,
        bridge: BridgeEndpoints,
    },
}

impl LaunchRole {
    fn runs_world(&self) -> bool {
        !matches!(self, LaunchRole::Robots { .. })
    }
    fn runs_robot(&self, id: usize) -> bool {
        match self {
            LaunchRole::All => true,
            LaunchRole::World { ids, .. } | LaunchRole::Robots { ids, .. } => ids.contains(&id),
        }
    }
    fn bridge(&self) -> Option<&BridgeEndpoints> {
        match self {
            LaunchRole::All => None,
            LaunchRole::World { bridge: b, .. } | LaunchRole::Robots { bridge: b, .. } => Some(b),
        }
    }
}

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    pub scope: SwarmScope,
    pub cfg: Config,
    pub seed: u64,
    pub wait: WaitStrategy,
    /// Directory for the config, snapshot and result files (created if missing).
    pub run_dir: PathBuf,
    /// The executable every child is started from, with its role as `argv[0]` (normally
    /// [`super::role::self_exe`]: this launcher's own).
    pub exe: PathBuf,
    /// Tick pacing for the world.
    pub rate_hz: Option<f64>,
    /// Show a live status line on stderr.
    pub status_line: bool,
    /// Have the world record the hunt to this MCAP file (absolute path).
    pub record: Option<PathBuf>,
    /// Append the children's stderr to this file instead of sharing the launcher's (while a
    /// live view owns the terminal).
    pub child_stderr: Option<PathBuf>,
    /// Run a `swarm-trainer` as part of the swarm (robots then publish transitions).
    pub train: Option<TrainOptions>,
    /// Which part of the swarm runs here.
    pub role: LaunchRole,
    /// Robot slots this launcher does not start: robots started by someone else on this
    /// host (e.g. written in Python) take them; like robots of another host, they are
    /// neither started nor restarted here and count as alive while the world counts them in.
    pub external: Vec<usize>,
    /// How long the world waits at most for a robot that never spoke (its start-up), ms;
    /// the world's default when None.
    pub join_timeout_ms: Option<u64>,
}

/// How the launcher runs the trainer.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// The trainer's checkpoint directory (kept after the launch; a later launch resumes).
    pub dir: PathBuf,
    /// Updates between weights publications.
    pub publish_every: u64,
    /// Updates between checkpoints.
    pub checkpoint_every: u64,
    /// Updates between actor snapshots (policy files in `dir/actors/`); 0 = none.
    pub actors_every: u64,
}

/// How a launch ended.
#[derive(Debug, Clone)]
pub struct LaunchOutcome {
    /// The world's result (None if it never wrote one).
    pub result: Option<WorldResult>,
    /// Restarts per robot id.
    pub restarts: Vec<u32>,
    /// Restarts of the world.
    pub world_restarts: u32,
    /// Robots given up on (restart intensity exceeded).
    pub given_up: Vec<usize>,
    /// Ctrl-C (or SIGTERM) ended the run.
    pub interrupted: bool,
    /// `swarm-ctl stop` ended the run.
    pub stopped: bool,
    /// Per robot restart: ms from the launcher reaping the dead robot to the first state its
    /// successor published as a registered member (the world accepts it for that tick).
    pub recovery_ms: Vec<f64>,
    /// Restarts of the trainer (None without `--train`).
    pub trainer_restarts: Option<u32>,
    /// The trainer's last status file (None without `--train` or if it wrote none).
    pub trainer: Option<crate::trainer::status::TrainerStatus>,
    /// Per robot: exits that said "the hunt is over" while it went on; each was restarted
    /// like a crash.
    pub early_exits: Vec<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    World,
    Robot(usize),
    Trainer,
    Bridge,
}

#[derive(Debug)]
struct ChildProc {
    pid: Option<i32>,
    generation: u32,
    tracker: RestartTracker,
    restart_at: Option<Instant>,
    /// Exited for good (finished, or given up).
    down: bool,
    /// Left down because its restart intensity was exceeded (not merely stopped at the end).
    given_up: bool,
    /// Exited with the bad-input code (never restarted).
    refused: bool,
    finished: bool,
    /// A restart was asked for by `swarm-ctl restart`: restart at once when it exits.
    restart_now: bool,
    /// Restarts asked for by `swarm-ctl restart` (not counted against the intensity).
    manual_restarts: u32,
    /// When the last incarnation was found dead (until its successor's first acted state).
    died_at: Option<Instant>,
    last_tick: u64,
    /// Since when the world has marked this incarnation lost (health timeout).
    lost_since: Option<Instant>,
    /// A robot exited saying the hunt is over: when, until the world's final tick confirms
    /// it (else it is restarted, [`EARLY_EXIT_GRACE`]).
    exited_done: Option<Instant>,
    /// Exits that said the hunt is over while it went on.
    early_exits: u32,
}

/// The least time a restarted robot that has not acted yet may stay lost before the health
/// timeout kills it ([`Supervisor`]'s health check): its start under load, not a hang.
const STARTUP_GRACE: Duration = Duration::from_millis(5000);

/// How long a robot's "the hunt is over" exit waits for the world's final tick before it
/// counts as an early exit: the world publishes that tick before it exits, and the robots
/// see it at once, so this only covers the launcher's own polling.
const EARLY_EXIT_GRACE: Duration = Duration::from_millis(1000);

impl ChildProc {
    fn restarts(&self) -> u32 {
        self.tracker.total() + self.manual_restarts
    }
}

impl ChildProc {
    fn new() -> ChildProc {
        ChildProc {
            pid: None,
            generation: 0,
            tracker: RestartTracker::default(),
            restart_at: None,
            down: false,
            given_up: false,
            refused: false,
            finished: false,
            restart_now: false,
            manual_restarts: 0,
            died_at: None,
            last_tick: 0,
            lost_since: None,
            exited_done: None,
            early_exits: 0,
        }
    }
}

/// A running launch.
pub struct Supervisor {
    opts: LaunchOptions,
    config_path: PathBuf,
    snapshot_path: PathBuf,
    result_path: PathBuf,
    world: ChildProc,
    robots: Vec<ChildProc>,
    trainer: Option<ChildProc>,
    bridge: ChildProc,
    started: Instant,
    recovery_ms: Vec<f64>,
    /// The world's final tick (`done`) was seen from this launcher's own world or bridge.
    hunt_over: bool,
    /// What a control request that changes the swarm must carry ([`super::token`]).
    token: ControlToken,
    /// Control requests refused for a missing or wrong token.
    refused_requests: u64,
}

/// A child's role as in its iceoryx2 node name (`world`, `robot-3`, …), for the logs.
fn role_name(kind: Kind) -> String {
    match kind {
        Kind::World => "world".into(),
        Kind::Robot(i) => format!("robot-{i}"),
        Kind::Trainer => "trainer".into(),
        Kind::Bridge => "bridge".into(),
    }
}

fn send_signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) with a pid we spawned and have not yet reaped.
    unsafe {
        libc::kill(pid, sig);
    }
}

/// Reap one exited child, if any: (pid, exit code or None when killed by a signal).
fn reap_one() -> Option<(i32, Option<i32>)> {
    let mut status = 0;
    // SAFETY: plain waitpid on any child, non-blocking.
    let pid = unsafe { libc::waitpid(-1, &mut status, libc::WNOHANG) };
    if pid <= 0 {
        return None;
    }
    let code = if libc::WIFEXITED(status) {
        Some(libc::WEXITSTATUS(status))
    } else {
        None
    };
    Some((pid, code))
}

/// How long a stopping trainer may take for its final checkpoint before it is SIGKILLed.
pub const TRAINER_GRACE: Duration = Duration::from_secs(30);

/// Whether a node name is one of the processes a launcher of the swarm runs (`launcher`,
/// `world`, `trainer`, `robot-N`, `bridge-in`, `bridge-out-N`). Only those make a swarm id
/// taken: observers (`swarm-ctl` is `ctl-PID`, `swarm top` is `top-PID`) and participants
/// written elsewhere (a Python robot waiting for its external slot, a foreign observer) come
/// and go on their own, and may well start before the swarm does.
pub fn is_swarm_process(node_name: &str) -> bool {
    let numbered = |prefix: &str| {
        node_name
            .strip_prefix(prefix)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    matches!(node_name, "launcher" | "world" | "trainer" | "bridge-in")
        || numbered("robot-")
        || numbered("bridge-out-")
}

impl Supervisor {
    /// Whether robot `i` is started (and restarted) by this launcher: its role runs it here
    /// and it is not an external slot.
    fn starts_robot(&self, i: usize) -> bool {
        self.opts.role.runs_robot(i) && !self.opts.external.contains(&i)
    }

    /// Prepare the run directory and refuse when the swarm id is in use.
    pub fn new(opts: LaunchOptions) -> Result<Supervisor, LaunchError> {
        // Remove what dead processes of an earlier run of this swarm id left behind.
        for _ in 0..25 {
            let report = opts.scope.remove_dead_nodes()?;
            if report.skipped == 0 && report.failed == 0 {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        for n in opts.scope.list_nodes()? {
            // An observer asking for the status of a swarm about to start, or an external
            // robot waiting for it, does not make the swarm id taken.
            if n.liveness == NodeLiveness::Alive && is_swarm_process(&n.name) {
                return Err(LaunchError::AlreadyRunning {
                    swarm_id: opts.scope.swarm_id().to_string(),
                    what: if n.name.is_empty() {
                        "a process".into()
                    } else {
                        n.name.clone()
                    },
                    pid: n.pid.unwrap_or(-1),
                });
            }
        }
        let dir = &opts.run_dir;
        std::fs::create_dir_all(dir).map_err(|e| LaunchError::RunDir {
            path: dir.clone(),
            message: e.to_string(),
        })?;
        let config_path = dir.join("config.toml");
        let text = toml::to_string(&opts.cfg).map_err(|e| LaunchError::RunDir {
            path: config_path.clone(),
            message: format!("cannot encode the config: {e}"),
        })?;
        persist::atomic_write(&config_path, text.as_bytes()).map_err(|e| LaunchError::RunDir {
            path: config_path.clone(),
            message: e.to_string(),
        })?;
        let snapshot_path = dir.join("world.snapshot");
        let result_path = dir.join("world.result");
        let snapshots = crate::swarm::snapshot_writer::SnapshotFiles::of(&snapshot_path);
        for stale in snapshots.all().into_iter().chain([result_path.as_path()]) {
            let _ = std::fs::remove_file(stale);
        }
        let n = opts.cfg.hunters;
        let trainer = opts.train.as_ref().map(|t| {
            // A status left by an earlier launch must not pass for this one's.
            let _ = std::fs::remove_file(t.dir.join(crate::trainer::status::STATUS_FILE));
            ChildProc::new()
        });
        let token = ControlToken::generate().map_err(|e| LaunchError::RunDir {
            path: super::token::token_path(&opts.scope),
            message: e.to_string(),
        })?;
        Ok(Supervisor {
            opts,
            config_path,
            snapshot_path,
            result_path,
            world: ChildProc::new(),
            robots: (0..n).map(|_| ChildProc::new()).collect(),
            trainer,
            bridge: ChildProc::new(),
            started: Instant::now(),
            recovery_ms: Vec::new(),
            hunt_over: false,
            token,
            refused_requests: 0,
        })
    }

    fn spawn(&mut self, kind: Kind) -> Result<(), LaunchError> {
        let (name, role) = match kind {
            Kind::World => ("swarm-world".to_string(), Role::World),
            Kind::Robot(i) => (format!("swarm-robot {i}"), Role::Robot),
            Kind::Trainer => ("swarm-trainer".to_string(), Role::Trainer),
            Kind::Bridge => ("swarm-bridge".to_string(), Role::Bridge),
        };
        let path = self.opts.exe.clone();
        let Some(child) = self.child(kind) else {
            return Ok(());
        };
        // The child is this executable again, told its role by argv[0] (`super::role`).
        let mut cmd = Command::new(&path);
        cmd.arg0(role.exe_name())
            .arg("--swarm-id")
            .arg(self.opts.scope.swarm_id())
            .arg("--wait")
            .arg(self.opts.wait.to_string())
            // Its logs as the launcher's (RUST_LOG is inherited with the environment).
            .arg("--log-format")
            .arg(crate::logging::format().as_str())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            // Only this launcher's children may then speak for a robot, the world or the
            // trainer (`ipc::OsProcesses`).
            .env(crate::ipc::LAUNCHER_PID_ENV, std::process::id().to_string());
        if kind != Kind::Bridge {
            cmd.arg("--config")
                .arg(&self.config_path)
                .arg("--seed")
                .arg(self.opts.seed.to_string())
                .arg("--generation")
                .arg(child.generation.to_string());
        }
        if let Some(log) = &self.opts.child_stderr {
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(log)
                .map_err(|e| LaunchError::RunDir {
                    path: log.clone(),
                    message: e.to_string(),
                })?;
            cmd.stderr(file);
        }
        match kind {
            Kind::World => {
                cmd.arg("--snapshot")
                    .arg(&self.snapshot_path)
                    .arg("--result")
                    .arg(&self.result_path);
                if child.generation > 0 {
                    cmd.arg("--resume");
                }
                if let Some(hz) = self.opts.rate_hz {
                    cmd.arg("--rate").arg(hz.to_string());
                }
                if let Some(path) = &self.opts.record {
                    cmd.arg("--record").arg(path);
                }
                if !self.opts.external.is_empty() {
                    let ids: Vec<String> =
                        self.opts.external.iter().map(usize::to_string).collect();
                    cmd.arg("--external-robots").arg(ids.join(","));
                }
                if let Some(ms) = self.opts.join_timeout_ms {
                    cmd.arg("--startup-timeout-ms").arg(ms.to_string());
                }
            }
            Kind::Robot(i) => {
                cmd.arg("--id").arg(i.to_string());
                if self.opts.train.is_some() {
                    cmd.arg("--train");
                }
            }
            Kind::Trainer => {
                if let Some(t) = &self.opts.train {
                    cmd.arg("--dir")
                        .arg(&t.dir)
                        .arg("--publish-every")
                        .arg(t.publish_every.to_string())
                        .arg("--checkpoint-every")
                        .arg(t.checkpoint_every.to_string())
                        .arg("--actors-every")
                        .arg(t.actors_every.to_string());
                }
            }
            Kind::Bridge => {
                if let Some(b) = self.opts.role.bridge() {
                    let host = if self.opts.role.runs_world() {
                        "world"
                    } else {
                        "robots"
                    };
                    cmd.arg("--host").arg(host);
                    let ids: Vec<String> = (0..self.robots.len())
                        .filter(|&i| self.starts_robot(i))
                        .map(|i| i.to_string())
                        .collect();
                    if !ids.is_empty() {
                        cmd.arg("--robot-ids").arg(ids.join(","));
                    }
                    for e in &b.listen {
                        cmd.arg("--listen").arg(e);
                    }
                    for e in &b.connect {
                        cmd.arg("--connect").arg(e);
                    }
                }
            }
        }
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                // Own process group: a terminal's Ctrl-C reaches the launcher only, which
                // then stops the children in order. Die with the launcher.
                libc::setpgid(0, 0);
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
        let spawned = cmd.spawn().map_err(|source| LaunchError::Spawn {
            what: name,
            path: path.clone(),
            source,
        })?;
        let pid = spawned.id() as i32;
        // The std handle is dropped without waiting: children are reaped by `reap_one`.
        drop(spawned);
        let Some(child) = self.child_mut(kind) else {
            return Ok(());
        };
        child.pid = Some(pid);
        child.restart_at = None;
        let (child_name, generation) = (role_name(kind), child.generation);
        tracing::info!(child = %child_name, child_pid = pid, generation, "child started");
        Ok(())
    }

    /// The kind of the running child with `pid`.
    fn kind_of_pid(&self, pid: i32) -> Option<Kind> {
        if self.world.pid == Some(pid) {
            return Some(Kind::World);
        }
        if self.trainer.as_ref().is_some_and(|t| t.pid == Some(pid)) {
            return Some(Kind::Trainer);
        }
        if self.bridge.pid == Some(pid) {
            return Some(Kind::Bridge);
        }
        self.robots
            .iter()
            .position(|c| c.pid == Some(pid))
            .map(Kind::Robot)
    }

    fn child(&self, kind: Kind) -> Option<&ChildProc> {
        match kind {
            Kind::World => Some(&self.world),
            Kind::Robot(i) => self.robots.get(i),
            Kind::Trainer => self.trainer.as_ref(),
            Kind::Bridge => Some(&self.bridge),
        }
    }

    fn child_mut(&mut self, kind: Kind) -> Option<&mut ChildProc> {
        match kind {
            Kind::World => Some(&mut self.world),
            Kind::Robot(i) => self.robots.get_mut(i),
            Kind::Trainer => self.trainer.as_mut(),
            Kind::Bridge => Some(&mut self.bridge),
        }
    }

    fn child_by_pid(&mut self, pid: i32) -> Option<&mut ChildProc> {
        if self.world.pid == Some(pid) {
            return Some(&mut self.world);
        }
        if let Some(t) = &mut self.trainer
            && t.pid == Some(pid)
        {
            return Some(t);
        }
        if self.bridge.pid == Some(pid) {
            return Some(&mut self.bridge);
        }
        self.robots.iter_mut().find(|c| c.pid == Some(pid))
    }

    /// Records a child's exit and decides its restart. Returns whether the child's shared
    /// memory must be freed now: not for a robot whose successor starts, which cleans the
    /// dead nodes itself before it opens its ports (one pass over every node's details less
    /// per kill, RELIABILITY.md "Soak: 256 hunters again").
    fn on_exit(&mut self, pid: i32, code: Option<i32>, shutting_down: bool) -> bool {
        let now = self.started.elapsed().as_secs_f64();
        let cfg = self.opts.cfg.swarm.clone();
        let is_robot = self.robots.iter().any(|r| r.pid == Some(pid));
        let hunt_over = self.hunt_over;
        let child_name = self.kind_of_pid(pid).map(role_name).unwrap_or_default();
        let Some(child) = self.child_by_pid(pid) else {
            return true;
        };
        child.pid = None;
        child.died_at = Some(Instant::now());
        tracing::info!(
            child = %child_name,
            child_pid = pid,
            exit_code = code,
            killed = code.is_none(),
            shutting_down,
            "child exited"
        );
        if shutting_down {
            child.down = true;
            return true;
        }
        let kind = ExitKind::from_code(code);
        child.refused |= kind == ExitKind::BadInput;
        if is_robot && kind == ExitKind::Done && !hunt_over {
            // Decided once the world's final tick is seen, or the grace has passed.
            child.exited_done = Some(Instant::now());
            return true;
        }
        if child.restart_now {
            child.restart_now = false;
            child.manual_restarts += 1;
            child.generation += 1;
            child.restart_at = Some(Instant::now());
            let generation = child.generation;
            tracing::info!(
                child = %child_name,
                generation,
                backoff_ms = 0u64,
                manual = true,
                "restarting child"
            );
            return !is_robot;
        }
        match child.tracker.on_exit(now, kind, &cfg) {
            RestartDecision::RestartAfter(ms) => {
                child.generation += 1;
                child.restart_at = Some(Instant::now() + Duration::from_millis(ms));
                let generation = child.generation;
                tracing::info!(
                    child = %child_name,
                    generation,
                    backoff_ms = ms,
                    "restarting child"
                );
                !is_robot
            }
            RestartDecision::GiveUp => {
                child.down = true;
                child.given_up = true;
                tracing::info!(
                    child = %child_name,
                    "giving up on child: restart intensity exceeded"
                );
                true
            }
            RestartDecision::Finished => {
                child.down = true;
                child.finished = true;
                true
            }
        }
    }

    fn status_entries(&self, world_alive: &[bool]) -> Vec<ProcessStatus> {
        let mut out = Vec::with_capacity(self.robots.len() + 1);
        let entry = |kind: u8, id: u32, c: &ChildProc, alive: bool| ProcessStatus {
            kind,
            alive: alive as u8,
            id,
            pid: c.pid.unwrap_or(0) as u32,
            generation: c.generation,
            restarts: c.restarts(),
            last_tick: c.last_tick,
            ..ProcessStatus::default()
        };
        out.push(entry(
            PROCESS_WORLD,
            0,
            &self.world,
            self.world.pid.is_some(),
        ));
        for (i, r) in self.robots.iter().enumerate() {
            let in_world = world_alive.get(i).copied().unwrap_or(true);
            // A robot of another host is alive as far as the world counts it in.
            let here = self.starts_robot(i);
            out.push(entry(
                PROCESS_ROBOT,
                i as u32,
                r,
                (r.pid.is_some() || !here) && in_world,
            ));
        }
        if let Some(t) = &self.trainer {
            out.push(entry(PROCESS_TRAINER, 0, t, t.pid.is_some()));
        }
        if self.opts.role.bridge().is_some() {
            out.push(entry(
                PROCESS_BRIDGE,
                0,
                &self.bridge,
                self.bridge.pid.is_some(),
            ));
        }
        out
    }

    /// Waits until the world just started has published its map, or has exited (the main
    /// loop then restarts it or ends the launch), or `interrupt`.
    ///
    /// Why: the robots are started only once the world is ready. A world of many robots
    /// takes seconds of CPU to draw its map, and robots started beside it compete for the
    /// cores; at N = 256 on 2 cores they starved the world past their map timeout, exited,
    /// and their restarts starved it further (a soak that never began).
    fn await_world_map(
        &mut self,
        node: &SwarmNode,
        interrupt: &AtomicBool,
    ) -> Result<(), LaunchError> {
        let maps =
            node.slice_subscriber::<shm_layout::Obstacle, shm_layout::MapInfo>(Service::Map)?;
        let announced = Instant::now() + Duration::from_secs(5);
        let mut said = false;
        while self.world.pid.is_some() && !interrupt.load(Ordering::SeqCst) {
            let until = Instant::now() + Duration::from_millis(50);
            match maps.receive_latest_admitted_until(until, self.opts.wait, |h, _, _| {
                h.header.robot_id == SENDER_WORLD
            }) {
                Ok(Some(_)) => return Ok(()),
                Ok(None) => {}
                // A signal (a child's SIGCHLD, Ctrl-C) woke the wait: looked at below.
                Err(IpcError::Interrupted { .. }) => {}
                Err(e) => return Err(e.into()),
            }
            while let Some((pid, code)) = reap_one() {
                self.on_exit(pid, code, false);
            }
            if !said && Instant::now() >= announced {
                said = true;
                eprintln!("swarm-launch: waiting for the world to draw its map …");
            }
        }
        Ok(())
    }

    /// Run the swarm to the end of the hunt, a stop request, or `interrupt`.
    pub fn run(mut self, interrupt: Arc<AtomicBool>) -> Result<LaunchOutcome, LaunchError> {
        let node = SwarmNode::create_with_signal_handling(
            &self.opts.scope,
            "launcher",
            SignalHandlingMode::Disabled,
        )?
        .sized_for(self.robots.len());
        self.token
            .write(&self.opts.scope)
            .map_err(|e| LaunchError::RunDir {
                path: super::token::token_path(&self.opts.scope),
                message: e.to_string(),
            })?;
        let requests = node.subscriber::<ControlRequest>(Service::ControlRequest)?;
        let replies = node.publisher::<ControlReply>(Service::ControlReply)?;
        let ticks = node
            .slice_subscriber::<shm_layout::RobotSlot, shm_layout::WorldTick>(Service::WorldTick)?;
        let states = node.subscriber::<shm_layout::RobotState>(Service::RobotState)?;
        let mut refusals = RefusalReport::open(&node, SENDER_LAUNCHER, 0)?;

        if self.opts.role.bridge().is_some() {
            self.spawn(Kind::Bridge)?;
        }
        if self.opts.role.runs_world() {
            self.spawn(Kind::World)?;
            self.await_world_map(&node, &interrupt)?;
        }
        for i in 0..self.robots.len() {
            if self.starts_robot(i) {
                self.spawn(Kind::Robot(i))?;
            }
        }
        self.spawn(Kind::Trainer)?;
        let mut world_alive: Vec<bool> = vec![true; self.robots.len()];
        let mut roles: Vec<u8> = vec![shm_layout::robot_to_world::role::NONE; self.robots.len()];
        let mut iteration = 0u32;
        let mut stopped = false;
        let mut last_status = Instant::now();
        let mut reply_seq = 0u64;
        // Clients resend a request until answered: act on each sequence number once.
        let mut handled: std::collections::VecDeque<u64> = std::collections::VecDeque::new();
        let outcome_err: Option<LaunchError>;
        loop {
            if interrupt.load(Ordering::SeqCst) {
                outcome_err = None;
                break;
            }
            let mut free_now = false;
            while let Some((pid, code)) = reap_one() {
                free_now |= self.on_exit(pid, code, false);
            }
            if free_now {
                // A child died and no successor of it cleans up: free its shared memory.
                node.cleanup_dead_nodes();
            }
            if self.world.finished {
                outcome_err = None;
                break;
            }
            if !self.opts.role.runs_world() {
                let mine = (0..self.robots.len()).filter(|i| self.starts_robot(*i));
                // A robots host whose robot refused the world's hunt has flags that do not
                // fit the swarm: stop it with the bad-input code instead of idling.
                if let Some(id) = mine.clone().find(|&i| self.robots[i].refused) {
                    outcome_err = Some(LaunchError::RobotRefused { id });
                    break;
                }
                if mine.clone().all(|i| self.robots[i].down) {
                    outcome_err = None;
                    break;
                }
            }
            if self.bridge.down && self.opts.role.bridge().is_some() {
                outcome_err = Some(LaunchError::BridgeGivenUp {
                    restarts: self.bridge.tracker.total(),
                });
                break;
            }
            if self.world.refused {
                outcome_err = Some(LaunchError::WorldRefused);
                break;
            }
            if self.world.down {
                outcome_err = Some(LaunchError::WorldGivenUp {
                    restarts: self.world.tracker.total(),
                });
                break;
            }
            let now = Instant::now();
            if self.world.pid.is_none() && self.world.restart_at.is_some_and(|t| t <= now) {
                self.spawn(Kind::World)?;
            }
            if self.bridge.pid.is_none() && self.bridge.restart_at.is_some_and(|t| t <= now) {
                self.spawn(Kind::Bridge)?;
            }
            for i in 0..self.robots.len() {
                let r = &self.robots[i];
                if r.pid.is_none() && !r.down && r.restart_at.is_some_and(|t| t <= now) {
                    self.spawn(Kind::Robot(i))?;
                }
            }
            if let Some(t) = &self.trainer
                && t.pid.is_none()
                && !t.down
                && t.restart_at.is_some_and(|at| at <= now)
            {
                self.spawn(Kind::Trainer)?;
            }
            // Observe the hunt for status and `swarm-ctl status`.
            // Only from this launcher's own world (or, without one, its bridge), and from each
            // robot's own process: a stranger's tick must not make it kill robots.
            let world_pid = if self.opts.role.runs_world() {
                self.world.pid
            } else {
                self.bridge.pid
            };
            let mut hunt_over = self.hunt_over;
            ticks.drain_from(|t, slots, from| {
                if world_pid.is_none() || from.pid != world_pid.map(|p| p as u32) {
                    return Flow::Continue;
                }
                if t.done != 0 {
                    hunt_over = true;
                }
                iteration = t.iteration;
                self.world.last_tick = t.tick;
                for (a, s) in world_alive.iter_mut().zip(slots) {
                    *a = s.alive != 0;
                }
                Flow::Continue
            })?;
            self.hunt_over = hunt_over;
            self.settle_done_exits();
            self.enforce_health_timeout(&world_alive);
            let mut recoveries: Vec<f64> = Vec::new();
            let bridge_pid = self.bridge.pid.map(|p| p as u32);
            states.drain_from(|s, from| {
                let id = s.header.robot_id as usize;
                if let Some(r) = self.robots.get_mut(id)
                    && s.header.generation == r.generation
                    && from.pid.is_some()
                    && (from.pid == r.pid.map(|p| p as u32) || from.pid == bridge_pid)
                {
                    r.last_tick = r.last_tick.max(s.tick);
                    roles[id] = s.role;
                    let acted = s.flags & shm_layout::robot_to_world::flags::DP_VALID != 0;
                    if acted && let Some(t) = r.died_at.take() {
                        recoveries.push(t.elapsed().as_secs_f64() * 1e3);
                    }
                }
                Flow::Continue
            })?;
            self.recovery_ms.extend(recoveries);
            // Control requests.
            let mut pending: Vec<ControlRequest> = Vec::new();
            match requests.receive_until(
                Instant::now() + Duration::from_millis(5),
                WaitStrategy::Block,
                |r| {
                    pending.push(*r);
                    Flow::Continue
                },
            ) {
                // A signal (Ctrl-C, a child's SIGCHLD) woke the wait: the loop handles it.
                Err(IpcError::Interrupted { .. }) => {}
                other => {
                    other?;
                }
            }
            for req in pending {
                let seq = req.header.sequence;
                let accepted = if handled.contains(&seq) {
                    true
                } else {
                    handled.push_back(seq);
                    if handled.len() > 64 {
                        handled.pop_front();
                    }
                    self.handle_request(&req, &mut stopped)
                };
                reply_seq += 1;
                let entries = self.status_entries(&world_alive);
                replies.send_with(|m| {
                    m.header =
                        Header::new(SENDER_LAUNCHER, 0, reply_seq, crate::ipc::monotonic_ns());
                    m.request_sequence = req.header.sequence;
                    m.kind = req.kind;
                    m.accepted = accepted as u8;
                    m.entry_count = entries.len().min(MAX_PROCESSES) as u32;
                    for (dst, src) in m.entries.iter_mut().zip(&entries) {
                        *dst = *src;
                    }
                })?;
            }
            if self.refused_requests > 0 {
                let drops = [(DropReason::Impostor, self.refused_requests)].into();
                refusals.update(&drops, false)?;
            }
            if stopped {
                outcome_err = None;
                break;
            }
            if self.opts.status_line && last_status.elapsed() >= Duration::from_millis(250) {
                last_status = Instant::now();
                self.print_status(iteration, &roles, &world_alive);
            }
        }
        if self.opts.status_line {
            eprint!("\r\x1b[2K");
        }
        self.shutdown(&node);
        let result = persist::read_json::<WorldResult>(&self.result_path, RESULT_KIND)
            .ok()
            .or_else(|| self.result_from_snapshot());
        drop((requests, replies, ticks, states, refusals));
        drop(node);
        // Nothing of the swarm may stay behind: its dead nodes.
        // A node whose process died while creating it can need a few passes (iceoryx2 lets
        // one cleaner per process work at a time), so retry for a bounded while.
        let scope = &self.opts.scope;
        for _ in 0..50 {
            let _ = scope.remove_dead_nodes();
            if scope.list_nodes().map(|n| n.is_empty()).unwrap_or(true) {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.token.remove(scope);
        // The world's tick clock is this crate's own file, not iceoryx2's: its swarm is over.
        if self.opts.role.runs_world() {
            crate::ipc::TickClock::remove(scope);
        }
        if let Some(e) = outcome_err {
            return Err(e);
        }
        Ok(LaunchOutcome {
            result,
            restarts: self.robots.iter().map(ChildProc::restarts).collect(),
            world_restarts: self.world.restarts(),
            given_up: self
                .robots
                .iter()
                .enumerate()
                .filter(|(_, r)| r.given_up)
                .map(|(i, _)| i)
                .collect(),
            interrupted: interrupt.load(Ordering::SeqCst),
            stopped,
            recovery_ms: self.recovery_ms.clone(),
            early_exits: self.robots.iter().map(|r| r.early_exits).collect(),
            trainer_restarts: self.trainer.as_ref().map(ChildProc::restarts),
            trainer: self
                .opts
                .train
                .as_ref()
                .and_then(|t| crate::trainer::status::read_status(&t.dir).ok()),
        })
    }

    /// Decide the robots that exited saying the hunt is over: finished once the world's final
    /// tick was seen; restarted like a crash (and counted) when the grace passed without it.
    fn settle_done_exits(&mut self) {
        let (hunt_over, cfg) = (self.hunt_over, self.opts.cfg.swarm.clone());
        let now_s = self.started.elapsed().as_secs_f64();
        for (i, r) in self.robots.iter_mut().enumerate() {
            let Some(at) = r.exited_done else {
                continue;
            };
            if hunt_over {
                r.exited_done = None;
                r.down = true;
                r.finished = true;
            } else if at.elapsed() >= EARLY_EXIT_GRACE {
                r.exited_done = None;
                r.early_exits += 1;
                eprintln!(
                    "swarm-launch: robot {i} exited saying the hunt is over while it goes on; \
                     restarting it"
                );
                let child = format!("robot-{i}");
                match r.tracker.on_exit(now_s, ExitKind::Crashed, &cfg) {
                    RestartDecision::RestartAfter(ms) => {
                        r.generation += 1;
                        r.restart_at = Some(Instant::now() + Duration::from_millis(ms));
                        let generation = r.generation;
                        tracing::info!(
                            %child,
                            generation,
                            backoff_ms = ms,
                            early_exit = true,
                            "restarting child"
                        );
                    }
                    _ => {
                        r.down = true;
                        r.given_up = true;
                        tracing::info!(
                            %child,
                            "giving up on child: restart intensity exceeded"
                        );
                    }
                }
            }
        }
    }

    /// Kill a robot the world has had marked lost for longer than the health timeout while
    /// its process is still there (hung or stopped); the restart path then replaces it. A
    /// restarted robot that has not acted yet is starting (exec, policy, ports), not hung:
    /// it gets at least [`STARTUP_GRACE`], so a loaded host does not kill each successor
    /// before its first state.
    fn enforce_health_timeout(&mut self, world_alive: &[bool]) {
        let timeout = self.opts.cfg.swarm.health_timeout_ms;
        for (r, &alive) in self.robots.iter_mut().zip(world_alive) {
            let limit = if r.died_at.is_some() && timeout > 0 {
                timeout.max(STARTUP_GRACE.as_millis() as u64)
            } else {
                timeout
            };
            let Some(pid) = r.pid else {
                r.lost_since = None;
                continue;
            };
            if alive {
                r.lost_since = None;
                continue;
            }
            let since = *r.lost_since.get_or_insert_with(Instant::now);
            if limit > 0 && since.elapsed() >= Duration::from_millis(limit) {
                eprintln!(
                    "swarm-launch: robot pid {pid} lost for {} ms (health timeout): killing it for a restart",
                    since.elapsed().as_millis()
                );
                send_signal(pid, libc::SIGKILL);
                r.lost_since = None;
            }
        }
    }

    /// The hunt so far from the world's newest snapshot, when the world could not write its
    /// result (it was killed at the end of the grace period, or crashed during the stop).
    fn result_from_snapshot(&self) -> Option<WorldResult> {
        let snap =
            crate::swarm::world_node::load_snapshot(&self.snapshot_path, self.opts.seed).ok()?;
        let world =
            hfc_core::world::World::restore(&self.opts.cfg, self.opts.seed, &snap.world).ok()?;
        Some(WorldResult {
            summary: world.summary(),
            dropped_stale: 0,
            deadline_misses: 0,
            sequence_gaps: vec![0; self.robots.len()],
            drops: Default::default(),
            finished: false,
            tick_latency_us: Default::default(),
            ticks_per_s: 0.0,
            world_busy_us: 0.0,
            snapshot_us: 0.0,
        })
    }

    fn handle_request(&mut self, req: &ControlRequest, stopped: &mut bool) -> bool {
        // Changing the swarm takes the token only this launcher's user can read.
        if req.kind != REQUEST_STATUS && req.token != self.token.value {
            self.refused_requests += 1;
            if self.refused_requests == 1 {
                eprintln!(
                    "swarm-launch: refused a control request without this launcher's token \
                     (kind {}, robot {})",
                    req.kind, req.robot_id
                );
            }
            return false;
        }
        match req.kind {
            REQUEST_STATUS => true,
            REQUEST_STOP => {
                *stopped = true;
                true
            }
            REQUEST_KILL | REQUEST_RESTART => {
                let Some(r) = self.robots.get_mut(req.robot_id as usize) else {
                    return false;
                };
                let Some(pid) = r.pid else {
                    return false;
                };
                if req.kind == REQUEST_RESTART {
                    r.restart_now = true;
                }
                send_signal(pid, libc::SIGKILL);
                true
            }
            _ => false,
        }
    }

    fn print_status(&self, iteration: u32, roles: &[u8], world_alive: &[bool]) {
        let role_str: String = roles
            .iter()
            .zip(&self.robots)
            .zip(world_alive)
            .map(|((r, c), alive)| {
                if c.pid.is_none() || !alive {
                    '·'
                } else {
                    match *r {
                        0 => 'L',
                        1 => 'F',
                        2 => 'A',
                        _ => '-',
                    }
                }
            })
            .collect();
        let alive = self
            .robots
            .iter()
            .zip(world_alive)
            .filter(|(c, a)| c.pid.is_some() && **a)
            .count();
        let restarts: u32 =
            self.robots.iter().map(ChildProc::restarts).sum::<u32>() + self.world.restarts();
        let mut err = std::io::stderr();
        let _ = write!(
            err,
            "\r\x1b[2Kiteration {iteration} · tick {} · roles {role_str} · alive {alive}/{} · restarts {restarts}",
            self.world.last_tick,
            self.robots.len()
        );
        let _ = err.flush();
    }

    /// SIGTERM the world first (it writes the hunt's result), then the robots and the trainer
    /// (which gets at least [`TRAINER_GRACE`] for its final checkpoint); each group
    /// gets the grace period; whatever still runs then is SIGKILLed. Everything is reaped.
    fn shutdown(&mut self, node: &SwarmNode) {
        let grace = Duration::from_millis(self.opts.cfg.swarm.grace_ms);
        if let Some(p) = self.world.pid {
            send_signal(p, libc::SIGTERM);
            self.reap_for(grace, |s| s.world.pid.is_none());
        }
        for r in self.robots.iter().chain(&self.trainer) {
            if let Some(p) = r.pid {
                send_signal(p, libc::SIGTERM);
            }
        }
        // Everything but the bridge: the trainer too, which writes its final checkpoint.
        self.reap_for(grace, |s| {
            s.world.pid.is_none() && s.robots.iter().chain(&s.trainer).all(|r| r.pid.is_none())
        });
        // The trainer's final checkpoint writes the replay rows since its last full segment
        // (up to about 20 MB with 4 robots) besides the networks, which can take longer than
        // the grace period on a busy disk: SIGKILL would lose the training since the last
        // periodic checkpoint. It gets TRAINER_GRACE.
        if self.trainer.iter().any(|t| t.pid.is_some()) {
            self.reap_for(grace.max(TRAINER_GRACE), |s| {
                s.trainer.iter().all(|t| t.pid.is_none())
            });
        }
        // The bridge goes last, after its resend period, so that the hunt's last tick reaches
        // the other hosts.
        if let Some(p) = self.bridge.pid {
            std::thread::sleep(crate::launch::BRIDGE_LINGER);
            send_signal(p, libc::SIGTERM);
            self.reap_for(grace, |s| s.bridge.pid.is_none());
        }
        let left: Vec<i32> = self
            .robots
            .iter()
            .chain(&self.trainer)
            .chain([&self.world, &self.bridge])
            .filter_map(|c| c.pid)
            .collect();
        for p in &left {
            send_signal(*p, libc::SIGKILL);
        }
        while self.any_running() {
            match reap_one() {
                Some((pid, code)) => {
                    self.on_exit(pid, code, true);
                }
                None => std::thread::sleep(Duration::from_millis(2)),
            }
        }
        node.cleanup_dead_nodes();
    }

    /// Reap exits for at most `limit`, until `done` holds.
    fn reap_for(&mut self, limit: Duration, done: impl Fn(&Self) -> bool) {
        let start = Instant::now();
        while !done(self) && start.elapsed() < limit {
            while let Some((pid, code)) = reap_one() {
                self.on_exit(pid, code, true);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn any_running(&self) -> bool {
        self.world.pid.is_some()
            || self.bridge.pid.is_some()
            || self
                .robots
                .iter()
                .chain(&self.trainer)
                .any(|r| r.pid.is_some())
    }
}

/// Whether stderr is a terminal (the status line is shown only there).
pub fn stderr_is_terminal() -> bool {
    std::io::stderr().is_terminal()
}

/// A fresh run directory under the system's temp dir for `swarm_id`: `hfc-swarm-<id>-<pid>`.
pub fn default_run_dir(swarm_id: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "{}{}",
        run_dir_prefix(swarm_id),
        std::process::id()
    ))
}

/// The name of a default run directory of `swarm_id`, up to the launcher's pid.
fn run_dir_prefix(swarm_id: &str) -> String {
    format!("hfc-swarm-{swarm_id}-")
}

/// Remove the run directories under `base` that [`default_run_dir`] made for `swarm_id` in a
/// launcher that is gone (killed with SIGKILL, so it could not remove its own): names
/// `hfc-swarm-<swarm_id>-<pid>` whose pid no longer exists. Returns how many were removed. A
/// directory of a live launcher, of another swarm id or with any other name is left alone.
pub fn remove_stale_run_dirs(base: &Path, swarm_id: &str) -> usize {
    let prefix = run_dir_prefix(swarm_id);
    let Ok(entries) = std::fs::read_dir(base) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            // Digits only (`parse` alone would take a leading `+`).
            .filter(|rest| rest.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|rest| rest.parse::<libc::pid_t>().ok())
        else {
            continue;
        };
        if pid > 0
            && !process_exists(pid)
            && entry.file_type().is_ok_and(|t| t.is_dir())
            && std::fs::remove_dir_all(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Whether a process `pid` exists (a zombie counts; only "no such process" is false).
fn process_exists(pid: libc::pid_t) -> bool {
    // SAFETY: signal 0 only checks that the process exists; nothing is sent.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_swarms_own_processes_make_its_id_taken() {
        for own in [
            "launcher",
            "world",
            "trainer",
            "robot-0",
            "robot-1023",
            "bridge-in",
            "bridge-out-2",
        ] {
            assert!(is_swarm_process(own), "{own}");
        }
        for other in [
            "ctl-4242",
            "top-17",
            "py-robot-3",
            "py-observer-99",
            "robot-",
            "robot-x",
            "bridge-out-",
            "",
        ] {
            assert!(!is_swarm_process(other), "{other}");
        }
    }

    #[test]
    fn only_the_run_dirs_of_gone_launchers_of_this_swarm_are_removed() {
        let base = tempfile::tempdir().unwrap();
        // A pid that existed and is gone: a child that has been waited for.
        let mut child = Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let me = std::process::id();
        let dir = |name: String| {
            let p = base.path().join(name);
            std::fs::create_dir(&p).unwrap();
            std::fs::write(p.join("world.snapshot"), b"x").unwrap();
            p
        };
        let stale = dir(format!("hfc-swarm-s1-{dead}"));
        let live = dir(format!("hfc-swarm-s1-{me}"));
        let other_id = dir(format!("hfc-swarm-s1-x-{dead}"));
        let not_a_pid = dir("hfc-swarm-s1-abc".to_string());
        std::fs::write(
            base.path().join(format!("hfc-swarm-s1-{}", dead + 1)),
            b"file",
        )
        .unwrap();
        assert_eq!(remove_stale_run_dirs(base.path(), "s1"), 1);
        assert!(!stale.exists());
        assert!(live.exists() && other_id.exists() && not_a_pid.exists());
        assert_eq!(remove_stale_run_dirs(base.path(), "s1"), 0);
        assert_eq!(remove_stale_run_dirs(&base.path().join("missing"), "s1"), 0);
    }
}
