//! hfc-runtime: the swarm as processes over iceoryx2 shared memory. [`ipc`] is the transport
//! (nodes, typed topics, bounded waits, the swarm's namespace); [`swarm`] the world and robot
//! processes around the pure core (`hfc-core`); [`trainer`] what the trainer process
//! (`hfc-trainer`) shares with robots and launcher; [`launch`] the supervisor, its control
//! service and the process roles; [`topics`] the swarm's topics for observers (`swarm-ctl
//! list | echo | hz`); [`view`] the live terminal view; [`cli`] the flags every binary shares;
//! [`logging`] the one subscriber a process's `main` installs.

// The core's hunter limit is the tick's slot count.
const _: () = assert!(hfc_core::config::MAX_HUNTERS == shm_layout::MAX_ROBOTS);
const _: () = assert!(hfc_core::config::MAX_TARGETS == shm_layout::MAX_TARGETS);
// Every drop reason has a counter in the world's health report.
const _: () = assert!(hfc_core::lockstep::DropReason::ALL.len() <= shm_layout::MAX_DROP_REASONS);
// A bridged state's pid means the same to both.
const _: () = assert!(hfc_core::lockstep::PID_REMOTE == shm_layout::robot_to_world::PID_REMOTE);

pub mod cli;
pub mod ipc;
pub mod launch;
pub mod logging;
pub mod swarm;
pub mod topics;
pub mod trainer;
pub mod view;
