//! hfc-swarm: Hybrid Formation Control (HFC) multi-robot hunting with MADDPG path planning.
//!
//! The library holds every concept of the paper as a pure state machine — [`world`], [`hfc`],
//! [`strategy`], [`planner`], [`robot`] — driven in one process by [`sim`] and across
//! processes by [`ipc`]; the binaries (crates `swarm-launch`, `swarm-cli`) are thin wrappers.

pub mod cli;
pub mod config;
pub mod hfc;
pub mod ipc;
pub mod launch;
pub mod lockstep;
pub mod maddpg;
pub mod persist;
pub mod planner;
pub mod record;
pub mod robot;
pub mod seeding;
pub mod sim;
pub mod strategy;
pub mod swarm;
pub mod trainer;
pub mod view;
pub mod world;
