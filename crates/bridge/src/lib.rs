//! The multi-host bridge: forwards a swarm's services between the local iceoryx2 bus and
//! Zenoh, so robots on other hosts take part in one lock-step hunt (`swarm-bridge`, started by
//! `swarm-launch --role world|robots`).
//!
//! A bridge forwards the services of [`wire::FORWARDED`] that cross hosts: the world's host
//! sends the world's tick, map and oracle and takes the remote robots' states; a robots' host
//! sends its robots' states and takes the world's services. What a local process publishes goes
//! out on the Zenoh key named like its iceoryx2 service (`hfc/<swarm-id>/v<LAYOUT_VERSION>/…`),
//! and what another bridge put on such a key is injected on the local bus. Guarantees:
//! - **No loops.** A sample the bridge injected itself is recognised by its publisher port and
//!   never exported; a Zenoh message carrying this bridge's origin marker (or none) is never
//!   injected; and the bridge's Zenoh subscriber takes remote publications only.
//! - **Checked on arrival.** Key, length and header layout version must be this build's; a
//!   host takes from the network only what it does not run itself, and each remote sender
//!   only from the one bridge bound to it ([`inbound`]). What was refused is counted by
//!   reason and reported like every process's refusals (`swarm-ctl status`).
//! - **The lock-step is untouched.** The bridge adds no logic to the world or the robots:
//!   deadlines, lost/rejoin and generations work as on one host. A robot state injected on a
//!   host carries [`PID_REMOTE`](shm_layout::robot_to_world::PID_REMOTE), since the sender's
//!   pid means nothing there.
//! - **Late joiners.** For the services with history (tick, map, oracle) the bridge puts the
//!   newest sample again when nothing new came for [`RESEND_AFTER`], so a host that connects
//!   (or reconnects after a cut link) gets the current tick and the map.
//! - **Clean exit.** On a stop request every thread drops its ports and node; nothing is left
//!   in shared memory.
//! - **Woken by the tick clock.** On the world's host the tick export sleeps on the world's
//!   tick clock; on a robots' host the bridge ticks a clock of its own for its robots, as a
//!   world does (`WakeBy`). Only the wake-ups change: every message still goes through
//!   iceoryx2 and every check above.
//! - **One write per message.** Zenoh runs its low-latency transport (the putting thread
//!   writes to the socket) on one runtime thread per bridge (`role::ZENOH_RUNTIME`); a
//!   message over a frame ([`MAX_MESSAGE`]) goes in ordered parts and is injected only when
//!   whole ([`parts`]). The bridge's threads run at [`sched::Priority::DEFAULT`] where the
//!   host allows it, so a tick or a state is not left waiting for a core behind robots.
//! - **Robots first.** On a robots' host an injected tick wakes the robots on the bridge's
//!   clock before iceoryx2's listeners are notified.
//! - **A spin for the next tick, on request.** On the world's host [`TickSpin`] can have the
//!   thread that injected a tick's last remote answer ([`follow`]), or the tick export
//!   thread shortly before the tick is due, spin for it where the wait strategy allows a
//!   spin; off by default, the tick export thread's wake-up takes it.
//! - **Peer-to-peer.** No router is needed: one side listens, the others connect (multicast
//!   scouting is off, so traffic goes only to the endpoints given).

pub mod follow;
pub mod hops;
pub mod inbound;
pub mod netns;
pub mod parts;
pub mod probe;
pub mod role;
mod run;
pub mod sched;
pub mod wire;

pub use run::{
    AHEAD_LEAD, AHEAD_MAX_INTERVAL, BridgeOptions, BridgeStats, FOLLOW_MAX, InjectIn, MAX_MESSAGE,
    RESEND_AFTER, TickSpin, WakeBy, run_bridge,
};

use hfc_runtime::ipc::IpcError;

/// Why a bridge stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The Zenoh configuration (an endpoint) was refused.
    #[error("zenoh configuration {key} = {value}: {reason}")]
    Config {
        key: String,
        value: String,
        reason: String,
    },
    /// The Zenoh session, a publisher or the subscriber could not be made.
    #[error("zenoh: {what}: {reason}")]
    Zenoh { what: String, reason: String },
    /// A forwarding thread panicked or could not be started.
    #[error("bridge thread {name}: {reason}")]
    Thread { name: String, reason: String },
    /// The swarm id cannot name Zenoh keys.
    #[error(transparent)]
    ServiceName(#[from] shm_layout::ServiceNameError),
}
