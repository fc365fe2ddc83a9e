//! The swarm as processes: the world process and the robot process loops, which wrap the
//! same state machines as the in-process simulator ([`hfc_core::world::World`],
//! [`hfc_core::robot::Robot`], [`hfc_core::lockstep::Admission`]) in iceoryx2 transport
//! ([`crate::ipc`]). Conversions between the library's types and the shared-memory layouts
//! live in [`convert`]; they copy floats bit for bit, so a lock-step run reproduces the
//! in-process run exactly.

pub mod convert;
pub mod fault;
pub mod refusals;
pub mod robot_node;
pub mod snapshot_writer;
pub mod world_node;

use crate::ipc::IpcError;
use hfc_core::persist::PersistError;
use hfc_core::sim::SimError;
use hfc_core::world::HuntSummary;
use hfc_core::world::WorldError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Why a swarm process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum SwarmError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    World(#[from] WorldError),
    #[error(transparent)]
    Persist(#[from] PersistError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] hfc_record::RecordError),
    /// Something the process needs did not arrive in time.
    #[error("timed out: {0}")]
    Timeout(String),
    /// The robot id is outside the swarm.
    #[error("robot id {id} is outside the swarm of {hunters} hunters")]
    BadRobotId { id: usize, hunters: usize },
    /// Another live process already drives this robot slot.
    #[error("robot {id} of swarm {swarm_id:?} is already running (pid {pid})")]
    AlreadyRunning {
        id: usize,
        swarm_id: String,
        pid: i32,
    },
    /// The world plays another hunt than this robot's flags describe (its map carries the
    /// hunt's identity): joining would silently run a different trajectory.
    #[error(
        "the world of swarm {swarm_id:?} runs {flag} {world}, this robot was started with \
         {flag} {here}: start it with the world's {flag}"
    )]
    HuntMismatch {
        swarm_id: String,
        /// The flag that differs: `--seed`, `--hunters` or `--config`.
        flag: &'static str,
        here: String,
        world: String,
    },
}

/// What the world process writes at the end (and on a stop) for the launcher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldResult {
    pub summary: HuntSummary,
    pub dropped_stale: u64,
    pub deadline_misses: u64,
    /// Per robot slot: sequence numbers its current incarnation skipped (lost messages).
    pub sequence_gaps: Vec<u64>,
    /// Every dropped robot message, by reason.
    pub drops: BTreeMap<String, u64>,
    /// Whether the hunt ran to its end (capture or iteration limit).
    pub finished: bool,
    /// Per-tick round-trip latency percentiles (publish tick → all states in), µs.
    pub tick_latency_us: LatencyStats,
    /// Ticks per second over the run.
    pub ticks_per_s: f64,
    /// The world's own work per tick (start-up tick excluded), mean µs: from holding every
    /// state of a tick to publishing the next (step, observation, snapshot, publishes).
    #[serde(default)]
    pub world_busy_us: f64,
    /// The part of `world_busy_us` spent writing the per-iteration snapshot, mean µs per tick.
    #[serde(default)]
    pub snapshot_us: f64,
}

/// p50/p99 of a latency series.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LatencyStats {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub count: u64,
}

impl LatencyStats {
    /// Percentiles of `samples` (any order).
    pub fn of(samples: &mut [f64]) -> LatencyStats {
        if samples.is_empty() {
            return LatencyStats::default();
        }
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
        LatencyStats {
            p50: at(0.5),
            p99: at(0.99),
            max: samples[samples.len() - 1],
            count: samples.len() as u64,
        }
    }
}

/// A sticky view of iceoryx2's termination request (SIGINT/SIGTERM): iceoryx2 reports a
/// request once, so every check of a process goes through one of these.
pub struct Termination<'a> {
    node: &'a crate::ipc::SwarmNode,
    seen: std::cell::Cell<bool>,
}

impl<'a> Termination<'a> {
    /// Watch `node`'s termination requests.
    pub fn new(node: &'a crate::ipc::SwarmNode) -> Self {
        Termination {
            node,
            seen: std::cell::Cell::new(false),
        }
    }

    /// Whether a termination was ever requested.
    pub fn requested(&self) -> bool {
        if !self.seen.get() && self.node.termination_requested() {
            self.seen.set(true);
        }
        self.seen.get()
    }

    /// Record a termination seen elsewhere (an interrupted wait).
    pub fn set(&self) {
        self.seen.set(true);
    }
}

/// Whether process `pid` exists at all (one `kill(pid, 0)`, about a microsecond): false once
/// it has died and been reaped. A zombie or a stopped process still exists; tell those apart
/// with [`process_running`], which reads `/proc`.
pub fn process_exists(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    // SAFETY: signal 0 sends nothing; it only asks whether the process exists.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Whether process `pid` runs (R, S, D, I states), as opposed to dead, zombie or stopped.
pub fn process_running(pid: u32) -> bool {
    crate::ipc::process_state(pid).is_some_and(|c| matches!(c, 'R' | 'S' | 'D' | 'I' | 'W'))
}
