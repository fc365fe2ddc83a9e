//! hfc-core: the hunt of Hybrid Formation Control (HFC) multi-robot hunters, pure — every
//! concept of the paper as a state machine that takes inputs and returns outputs, with no I/O
//! beyond config, map and policy files, no transport and no tensor library.
//!
//! [`world`] (obstacles, target, sensing, capture, the trajectory hash), [`hfc`] (roles and one
//! function per equation), [`strategy`] (desired positions), [`planner`] (straight, APF, the
//! learned MADDPG actor), [`robot`] (one robot's decision from one tick), [`lockstep`] (the
//! rules the world process applies to messages), [`sender`] (which process may speak for a
//! sender), [`tick_gate`] (which world ticks a robot acts on), [`sim`] (the in-process hunt, evaluation and
//! comparison), [`maddpg`] (the planning task and the batch-1 actor), [`config`], [`seeding`]
//! (one generator per owner) and [`persist`] (atomic files, checksums). The multi-process
//! swarm (`hfc-runtime`) and the in-process hunt drive this same code.

pub mod config;
pub mod failure;
pub mod hfc;
pub mod lockstep;
pub mod maddpg;
pub mod persist;
pub mod planner;
pub mod robot;
pub mod seeding;
pub mod sender;
pub mod sim;
pub mod strategy;
pub mod tick_gate;
pub mod world;
