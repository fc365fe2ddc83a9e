//! The far side of a benchmark, in child processes: what a child is told ([`ChildSpec`]), how
//! the parent starts one ([`Spawner`], [`self_spawner`]), and the guard that reaps them.
//!
//! Invariants: a spec travels as one JSON argument, so a child needs nothing else from its
//! parent; a child started by [`self_spawner`] gets `SIGKILL` when its parent dies; every
//! child a benchmark started is reaped before the benchmark returns (`Children`).

use super::{BenchError, Transport};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// What a benchmark child does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "role", rename_all = "kebab-case")]
pub enum ChildSpec {
    /// A robot of the fan-out round: answer every world tick with a robot state carrying the
    /// tick's receive time ([`super::ipc`]).
    FanoutRobot {
        transport: Transport,
        /// iceoryx2 wait strategy (`WaitStrategy` text; empty for the socket transports).
        wait: String,
        robot_id: u32,
        /// iceoryx2 swarm id (iceoryx2 transports).
        swarm_id: String,
        /// Socket path or `127.0.0.1:port` (socket transports).
        address: String,
    },
    /// A robot of the floor round trip: wait for the tick clock's tick, answer on it, nothing
    /// else ([`super::floor`]).
    ClockRobot {
        swarm_id: String,
        robot_id: u32,
        /// Resolved `WaitStrategy` text.
        wait: String,
        /// Ticks to answer before exiting.
        rounds: u64,
        /// Busy wait per tick before answering, ns.
        work_ns: u64,
        /// Instead of the busy wait, this robot's real decisions on the bench hunt's ticks
        /// ([`super::floor::Replay`]).
        #[serde(default)]
        replay: Option<super::floor::Replay>,
    },
    /// The receiver of the payload sweep: take each payload, touch it in place, acknowledge
    /// with its receive time ([`super::payload`]).
    PayloadReceiver {
        transport: Transport,
        swarm_id: String,
        address: String,
    },
}

/// How a benchmark starts a child with a spec (the `swarm` binary re-executes itself).
pub type Spawner<'a> = &'a dyn Fn(&ChildSpec) -> std::io::Result<Child>;

/// A spawner that runs `exe` with `args` followed by the spec as one JSON argument, stdin and
/// stdout closed, stderr inherited, and `SIGKILL` on the parent's death.
pub fn self_spawner(
    exe: PathBuf,
    args: Vec<String>,
) -> impl Fn(&ChildSpec) -> std::io::Result<Child> {
    move |spec| {
        use std::os::unix::process::CommandExt;
        let json = serde_json::to_string(spec).map_err(std::io::Error::other)?;
        let mut cmd = Command::new(&exe);
        cmd.args(&args)
            .arg(json)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit());
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
        cmd.spawn()
    }
}

/// Runs the child a JSON spec describes until its parent says done or goes silent.
pub fn run_child(spec_json: &str) -> Result<(), BenchError> {
    let spec: ChildSpec = serde_json::from_str(spec_json)
        .map_err(|e| BenchError::BadInput(format!("malformed child spec: {e}")))?;
    match spec {
        ChildSpec::FanoutRobot {
            transport,
            wait,
            robot_id,
            swarm_id,
            address,
        } => {
            let wait = if wait.is_empty() {
                None
            } else {
                Some(wait.parse::<hfc_runtime::ipc::WaitStrategy>()?)
            };
            super::ipc::run_robot(transport, wait, robot_id, &swarm_id, &address)
        }
        ChildSpec::ClockRobot {
            swarm_id,
            robot_id,
            wait,
            rounds,
            work_ns,
            replay,
        } => super::floor::run_robot(
            &swarm_id,
            robot_id,
            wait.parse::<hfc_runtime::ipc::WaitStrategy>()?,
            rounds,
            work_ns,
            replay.as_ref(),
        ),
        ChildSpec::PayloadReceiver {
            transport,
            swarm_id,
            address,
        } => super::payload::run_receiver(transport, &swarm_id, &address),
    }
}

/// The children of one measurement; dropping it reaps them all.
pub(crate) struct Children {
    children: Vec<Child>,
    grace: Duration,
}

impl Children {
    pub(crate) fn new(grace: Duration) -> Children {
        Children {
            children: Vec::new(),
            grace,
        }
    }

    /// Starts one child.
    pub(crate) fn spawn(
        &mut self,
        spawner: Spawner<'_>,
        spec: &ChildSpec,
    ) -> Result<(), BenchError> {
        let child = spawner(spec).map_err(BenchError::io("start a benchmark child"))?;
        self.children.push(child);
        Ok(())
    }

    /// An error if a child has already exited (it can no longer take part).
    pub(crate) fn check_running(&mut self) -> Result<(), BenchError> {
        for (i, c) in self.children.iter_mut().enumerate() {
            if let Ok(Some(status)) = c.try_wait() {
                return Err(BenchError::Child(format!(
                    "child {i} exited early ({status})"
                )));
            }
        }
        Ok(())
    }

    /// Waits for every child to exit (killing those still running after the grace period)
    /// and returns how many did not exit cleanly on their own.
    pub(crate) fn reap(&mut self) -> usize {
        let until = Instant::now() + self.grace;
        let mut unclean = 0;
        for child in self.children.iter_mut() {
            loop {
                match child.try_wait() {
                    Ok(Some(status)) => {
                        if !status.success() {
                            unclean += 1;
                        }
                        break;
                    }
                    Ok(None) if Instant::now() < until => {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        unclean += 1;
                        break;
                    }
                }
            }
        }
        self.children.clear();
        unclean
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.reap();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_travel_as_json() {
        let spec = ChildSpec::FanoutRobot {
            transport: Transport::Tcp,
            wait: String::new(),
            robot_id: 3,
            swarm_id: "b".into(),
            address: "127.0.0.1:9".into(),
        };
        let json = serde_json::to_string(&spec).expect("encode");
        assert!(json.contains("\"role\":\"fanout-robot\""), "{json}");
        assert_eq!(serde_json::from_str::<ChildSpec>(&json).ok(), Some(spec));
        assert!(matches!(run_child("{}"), Err(BenchError::BadInput(_))));
    }
}
