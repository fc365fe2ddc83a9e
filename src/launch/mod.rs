//! Supervision of a swarm's processes: the restart policy ([`restart`]) and the process
//! table, wrapped by `swarm-launch`.

pub mod restart;
pub mod supervisor;
