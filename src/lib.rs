//! hfc-swarm: Hybrid Formation Control (HFC) multi-robot hunting with MADDPG path planning.
//!
//! The library holds every concept of the paper as a pure state machine; the binaries in
//! `src/bin/` (and the iceoryx2 transport in [`ipc`]) wrap them without changing them.

pub mod ipc;
pub mod maddpg;
