//! Benchmarks of hfc-swarm against what a user would use instead, measured in one invocation
//! on one machine: `swarm bench ipc` ([`ipc`]: the world → N robots → world round over
//! iceoryx2, iceoryx2 busy-polling, Unix domain sockets and TCP loopback), `swarm bench
//! payload` ([`payload`]: one-way latency from 64 B to 4 MiB), `swarm bench swarm`
//! ([`swarm`]: the real lock-step swarm against the in-process loop on the same hunt) and
//! `swarm bench sim` ([`sim`]: in-process environment steps per second), `swarm bench floor`
//! ([`floor`]: the bare tick clock round trip of N processes, the least any tick with one
//! process per robot costs here). [`report`] merges the
//! JSON of several runs (medians), renders the tables of `BENCHMARKS.md` and the plots.
//!
//! Guarantees:
//! - **Real processes, real messages.** Every transport carries the swarm's own
//!   [`WorldTick`](shm_layout::WorldTick) and [`RobotState`](shm_layout::RobotState) bytes
//!   between separate OS processes; the robot side runs in a child started by the caller's
//!   [`Spawner`] (the `swarm` binary re-executes itself with the hidden `bench child` mode and
//!   a [`ChildSpec`]).
//! - **One clock.** Every timestamp is `CLOCK_MONOTONIC` ([`hfc_runtime::ipc::monotonic_ns`]),
//!   comparable between the processes of one host, so one-way latencies are measured, not
//!   halved round trips.
//! - **No orphan.** Children are always reaped before a benchmark returns (killed after a
//!   grace period if they did not finish), also on error; a child also exits by itself when
//!   the parent goes silent or dies.
//! - **Nothing asserted about speed.** The numbers are reported, never judged; the smoke test
//!   checks only that the report is complete and its numbers finite and positive.

pub mod bridge;
pub mod bridge_floor;
pub mod child;
pub mod fanout;
pub mod floor;
pub mod ipc;
pub mod learner;
pub mod payload;
pub mod plot;
pub mod record;
pub mod report;
pub mod scale;
pub mod sim;
pub mod swarm;
mod transport;
mod wire;

pub use child::{ChildSpec, Spawner, run_child, self_spawner};
pub use transport::Transport;

use hfc_core::config::ConfigError;
use hfc_core::sim::SimError;
use hfc_runtime::ipc::IpcError;
use serde::{Deserialize, Serialize};

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The iceoryx2 transport failed (service, port, send, receive).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// A socket, file or process operation failed.
    #[error("{what}: {source}")]
    Io {
        /// What was being done, e.g. "connect to /tmp/x.sock".
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// An option is out of range or malformed (the binary exits with code 2).
    #[error("bad benchmark input: {0}")]
    BadInput(String),
    /// A child process misbehaved: exited early, sent a malformed or unexpected message, or
    /// did not answer in time.
    #[error("benchmark child: {0}")]
    Child(String),
    /// The hunt's configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The in-process hunt could not be set up.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The multi-process swarm run failed or printed no result.
    #[error("swarm run: {0}")]
    Swarm(String),
    /// A measuring thread panicked (a bug, reported instead of propagated).
    #[error("a benchmark thread panicked")]
    ThreadPanicked,
    /// A report input could not be read or an output not written.
    #[error("report: {0}")]
    Report(String),
    /// Two runs of the same seeded hunt differed (a bug: every hunt is deterministic).
    #[error("nondeterministic hunt: {0}")]
    Nondeterministic(String),
}

impl BenchError {
    pub(crate) fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> BenchError {
        let what = what.into();
        move |source| BenchError::Io { what, source }
    }

    /// Whether the error is the user's input (exit code 2) rather than a failure.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, BenchError::BadInput(_) | BenchError::Config(_))
    }
}

impl hfc_core::failure::Failure for BenchError {
    fn exit_code(&self) -> i32 {
        hfc_core::failure::exit_code(self.is_bad_input())
    }
}

/// Percentiles of a latency series in microseconds (nearest rank).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl Percentiles {
    /// Percentiles of `samples` in nanoseconds (any order; sorted in place). All zero if
    /// empty.
    pub fn of_ns(samples: &mut [u64]) -> Percentiles {
        samples.sort_unstable();
        let n = samples.len();
        let pick = |p: f64| {
            if n == 0 {
                0.0
            } else {
                let rank = ((p * n as f64).ceil() as usize).clamp(1, n);
                samples[rank - 1] as f64 / 1e3
            }
        };
        Percentiles {
            p50_us: pick(0.50),
            p90_us: pick(0.90),
            p99_us: pick(0.99),
            p999_us: pick(0.999),
            max_us: samples.last().map_or(0.0, |v| *v as f64 / 1e3),
        }
    }

    /// The five values, in key order.
    pub fn values(&self) -> [f64; 5] {
        [
            self.p50_us,
            self.p90_us,
            self.p99_us,
            self.p999_us,
            self.max_us,
        ]
    }
}

/// The machine a benchmark ran on, recorded with every report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MachineInfo {
    /// CPU model name (`/proc/cpuinfo`).
    pub cpu_model: String,
    /// Logical CPUs available to this process.
    pub cpus: usize,
    /// Kernel release (`/proc/sys/kernel/osrelease`).
    pub kernel: String,
    /// 1, 5 and 15 minute load averages when the benchmark started: other work on the
    /// machine shows up here.
    pub load_average: [f64; 3],
}

impl MachineInfo {
    /// Reads the current machine's description (unknown fields stay empty or zero).
    pub fn current() -> MachineInfo {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_default();
        let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| s.trim().to_string())
            .unwrap_or_default();
        let mut load_average = [0.0; 3];
        if let Ok(text) = std::fs::read_to_string("/proc/loadavg") {
            for (slot, v) in load_average.iter_mut().zip(text.split_whitespace()) {
                *slot = v.parse().unwrap_or(0.0);
            }
        }
        MachineInfo {
            cpu_model,
            cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
            kernel,
            load_average,
        }
    }
}

impl std::fmt::Display for MachineInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} · {} CPUs · Linux {} · load {:.2} {:.2} {:.2}",
            self.cpu_model,
            self.cpus,
            self.kernel,
            self.load_average[0],
            self.load_average[1],
            self.load_average[2]
        )
    }
}

/// Parses a comma-separated list (`1,4,16,64`), naming `flag` in the error.
pub fn parse_list<T: std::str::FromStr>(flag: &str, text: &str) -> Result<Vec<T>, BenchError> {
    let items: Result<Vec<T>, _> = text
        .split(',')
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<T>())
        .collect();
    match items {
        Ok(v) if !v.is_empty() => Ok(v),
        _ => Err(BenchError::BadInput(format!(
            "{flag} wants a comma-separated list, not {text:?}"
        ))),
    }
}

/// A swarm id for one benchmark invocation that no other process uses.
pub fn unique_swarm_id(kind: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "bench-{kind}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank_in_microseconds() {
        let mut ns: Vec<u64> = (1..=1000).rev().map(|i| i * 1000).collect();
        let p = Percentiles::of_ns(&mut ns);
        assert_eq!(p.p50_us, 500.0);
        assert_eq!(p.p90_us, 900.0);
        assert_eq!(p.p99_us, 990.0);
        assert_eq!(p.p999_us, 999.0);
        assert_eq!(p.max_us, 1000.0);
        assert_eq!(Percentiles::of_ns(&mut []).max_us, 0.0);
    }

    #[test]
    fn lists_parse_and_bad_lists_name_the_flag() {
        assert_eq!(
            parse_list::<u32>("--hunters", "1, 4,16").ok(),
            Some(vec![1, 4, 16])
        );
        let e = parse_list::<u32>("--hunters", "1,x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--hunters"), "{e}");
        assert!(parse_list::<u32>("--hunters", "").is_err());
    }
}
