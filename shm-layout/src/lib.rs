//! Shared-memory message layouts of hfc-swarm.
//!
//! This crate holds only what two processes must agree on byte for byte: the `#[repr(C)]`
//! payload types, their constants, and the one function that builds every service name. It has
//! no logic. Every payload
//! - is `#[repr(C)]`, `Copy`, [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend), made of
//!   fixed-size fields only, with every padding byte an explicit `_pad` field (so a message's
//!   bytes are fully defined and can be hashed or recorded);
//! - pins its iceoryx2 type name to `hfc.<Name>.v<LAYOUT_VERSION>`, so a binary built with
//!   another layout fails to connect with `IncompatibleTypes` instead of misreading bytes;
//! - has `const` size and alignment asserts beside its definition and a field-offset test.
//!
//! Files are named by direction (`robot_to_world.rs` holds what a robot sends to the world).
//! The layout version also appears in every service name ([`services::service_name`]), so
//! binaries of different layouts do not even open the same services.

pub mod control;
pub mod header;
pub mod process_to_observers;
pub mod robot_to_trainer;
pub mod robot_to_world;
pub mod services;
pub mod trainer_to_robot;
pub mod world_to_observers;
pub mod world_to_robot;
pub mod world_to_trainer;

pub use control::{ControlReply, ControlRequest, MAX_PROCESSES, ProcessStatus};
pub use header::Header;
pub use process_to_observers::Refusals;
pub use robot_to_trainer::{OBS_MAX, Transition};
pub use robot_to_world::RobotState;
pub use services::{Service, ServiceNameError, service_name, validate_swarm_id};
pub use trainer_to_robot::PolicyWeights;
pub use world_to_observers::{MAX_DROP_REASONS, WorldHealth};
pub use world_to_robot::{MapInfo, Obstacle, RobotSlot, WorldTick};
pub use world_to_trainer::{MAX_TARGETS, OracleTarget, TargetState};

/// Version of every layout in this crate. Bump it whenever any payload's bytes change (field
/// added, removed, reordered, resized, or a constant such as [`MAX_ROBOTS`] changed), and update
/// the `.v<N>` suffix of every `#[type_name]` with it (a test checks they agree).
pub const LAYOUT_VERSION: u32 = 5;

/// Largest number of robots a swarm can have: the longest `[RobotSlot]` slice of a world tick,
/// the number of rows a [`ControlReply`] holds, the number every per-robot transport capacity
/// is sized for, and the bound of a robot id in a service name. A swarm's tick carries only
/// its own robots' slots, so a small swarm pays nothing for this bound; what stops a large
/// swarm on a given host first is usually the host (open files, `/dev/shm`), checked when a
/// swarm starts.
pub const MAX_ROBOTS: usize = 1024;

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    fn type_name_of<T: ZeroCopySend>() -> &'static str {
        // SAFETY: reading the pinned name has no precondition; `unsafe` guards implementing
        // the trait, not calling this.
        unsafe { <T as ZeroCopySend>::type_name() }
    }

    #[test]
    fn type_names_are_pinned_and_carry_the_layout_version() {
        let names = [
            (type_name_of::<Header>(), "Header"),
            (type_name_of::<RobotState>(), "RobotState"),
            (type_name_of::<RobotSlot>(), "RobotSlot"),
            (type_name_of::<WorldTick>(), "WorldTick"),
            (type_name_of::<Obstacle>(), "Obstacle"),
            (type_name_of::<MapInfo>(), "MapInfo"),
            (type_name_of::<TargetState>(), "TargetState"),
            (type_name_of::<OracleTarget>(), "OracleTarget"),
            (type_name_of::<Transition>(), "Transition"),
            (type_name_of::<PolicyWeights>(), "PolicyWeights"),
            (type_name_of::<ControlRequest>(), "ControlRequest"),
            (type_name_of::<ProcessStatus>(), "ProcessStatus"),
            (type_name_of::<ControlReply>(), "ControlReply"),
            (type_name_of::<WorldHealth>(), "WorldHealth"),
            (type_name_of::<Refusals>(), "Refusals"),
        ];
        for (name, ty) in names {
            assert_eq!(name, format!("hfc.{ty}.v{LAYOUT_VERSION}"));
        }
    }

    #[test]
    fn sizes_are_multiples_of_alignment_so_slices_have_no_gaps() {
        assert_eq!(size_of::<Obstacle>() % align_of::<Obstacle>(), 0);
        assert_eq!(size_of::<RobotSlot>() % align_of::<RobotSlot>(), 0);
        assert_eq!(size_of::<WorldTick>() % align_of::<WorldTick>(), 0);
        assert_eq!(size_of::<ControlReply>() % align_of::<ControlReply>(), 0);
    }
}
