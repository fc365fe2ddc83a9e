//! iceoryx2 transport of hfc-swarm: nodes, typed topics, waiting with deadlines, and the
//! swarm's namespace. It knows the message layouts of [`shm_layout`] but nothing of the
//! algorithm.
//!
//! Guarantees:
//! - **Isolation.** Every swarm lives in iceoryx2's default configuration (so iceoryx2's own
//!   tools see it); every node is named `hfc/<swarm-id>/<role>` and every service
//!   `hfc/<swarm-id>/v<LAYOUT_VERSION>/…`: two swarms on one machine never see or clean each
//!   other's resources, and binaries of different message layouts never connect (a type mismatch on a
//!   shared name is [`IpcError::IncompatibleLayout`]).
//! - **No blocking backpressure.** A full subscriber buffer drops its oldest sample; a sender
//!   never waits for a receiver, dead or alive.
//! - **Bounded waits.** Every receive takes a deadline; nothing here waits forever.
//! - **Wake-ups beside the data.** The lock-step's fan-out and fan-in wake through the tick
//!   clock ([`TickClock`]: one futex broadcast per tick, one wake-up of the world per tick)
//!   where every party can; the messages themselves always go through iceoryx2.
//! - **Clean exit.** Dropping a process's ports and its [`SwarmNode`] removes everything it
//!   created; a process that died without dropping is cleaned up through iceoryx2's dead-node
//!   detection (on node creation, [`SwarmNode::cleanup_dead_nodes`],
//!   [`SwarmScope::remove_dead_nodes`]), never by deleting files.
//!
//! Wait strategy: [`WaitStrategy::default`] is [`WaitStrategy::Auto`], which each swarm
//! process resolves for the swarm's size: a 50 µs spin before blocking while the world and
//! its robots are at most [`AUTO_SPIN_PROCESSES_PER_CORE`] per core; beyond,
//! [`WaitStrategy::SpinWhileIdle`]: the same spin while the world sees no other work on the
//! host ([`HostLoad`], published in the tick clock), blocking otherwise (figures in
//! BENCHMARKS.md, "A tick's cost: the floor of one process per robot" and "A tick's cost:
//! the messages").

mod clock;
mod error;
mod host_load;
mod node;
mod scope;
mod sender;
pub mod testing;
mod topic;
pub(crate) mod wait;

#[cfg(test)]
mod tests;

pub use clock::{CLOCK_BYTES, CLOCK_MAGIC, CLOCK_VERSION, ClockWord, Interrupted, TickClock};
pub use error::IpcError;
pub use host_load::{
    CpuTimes, FIRST_WINDOW as HOST_LOAD_FIRST_WINDOW, HostLoad, NICE_SHARE_MAX,
    WINDOW as HOST_LOAD_WINDOW, idle_between,
};
pub use node::SwarmNode;
pub use scope::{
    CleanupReport, NodeInfo, NodeLiveness, ServiceInfo, Survey, SwarmScope, node_name_prefix,
    quiet_iceoryx2_logs,
};
pub use sender::{LAUNCHER_PID_ENV, OsProcesses, Sender, process_state};
pub use topic::{
    PortOrigin, SPARE_PORTS, SlicePublisher, SliceSubscriber, TopicPublisher, TopicQos,
    TopicSubscriber,
};
pub use wait::{
    AUTO_SPIN_PROCESSES_PER_CORE, DEFAULT_SPIN_MICROS, Flow, WaitOutcome, WaitStrategy, Wake,
    blocking_waits, wait_loop, wait_loop_on,
};

pub use iceoryx2::prelude::SignalHandlingMode;

/// Now on `CLOCK_MONOTONIC`, in nanoseconds: the clock of
/// [`Header::timestamp_ns`](shm_layout::Header::timestamp_ns), comparable between the
/// processes of one host.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC exists on every Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}
