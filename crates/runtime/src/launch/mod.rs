//! Supervision of a swarm's processes: the restart policy ([`restart`]) and the process
//! table, wrapped by `swarm-launch`; [`control`] is the other end of its control service
//! (`swarm-ctl`).

pub mod control;
pub mod host_limits;
pub mod restart;
pub mod role;
pub mod supervisor;
pub mod token;

/// How long a launcher waits, once its part of the hunt is over, before it stops its
/// `swarm-bridge`: longer than the bridge's resend period, so the hunt's last tick reaches the
/// other hosts.
pub const BRIDGE_LINGER: std::time::Duration = std::time::Duration::from_millis(400);
