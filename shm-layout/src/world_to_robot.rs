//! What the world tells the robots: the lock-step tick and the map.
//!
//! The world tick (a `[RobotSlot]` slice with a [`WorldTick`] user header) is the only message
//! that makes a robot act; it carries, per robot slot, what a real robot could know (accepted
//! pose, sensed fitness) and never the target. The slice has exactly one slot per robot of the
//! swarm, so a tick costs what the swarm's size costs and the layout has no fixed team size
//! below [`MAX_ROBOTS`](crate::MAX_ROBOTS). The map
//! ([`MapInfo`] as the user header of an `[Obstacle]` slice) is published once and kept in the
//! service's history for late joiners.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// One robot's slot of a world tick: the tick is sent as a `[RobotSlot]` slice, one element
/// per robot (indexed by robot id), with a [`WorldTick`] user header.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.RobotSlot.v5")]
pub struct RobotSlot {
    /// Accepted pose after the world applied the previous tick's moves, metres.
    pub pose: [f32; 2],
    /// Fitness the world sensed at `pose` (higher is closer to the target).
    pub fitness: f32,
    /// Generation the world has registered for this slot; a state of another generation is
    /// ignored.
    pub generation: u32,
    /// 1 if a robot occupies the slot (registered and not lost), else 0.
    pub alive: u8,
    /// 1 if the robot missed `lost_after` deadlines in a row; its body stays as an obstacle.
    pub lost: u8,
    /// Always 0.
    pub _pad: [u8; 2],
}

const _: () = assert!(size_of::<RobotSlot>() == 20);
const _: () = assert!(align_of::<RobotSlot>() == 4);

/// User header of the world's tick `tick` (a `[RobotSlot]` slice of exactly `robot_count`
/// elements): with the slots, everything a robot needs to compute its action for the tick.
///
/// The slice is as long as the swarm (`--hunters`, at most [`MAX_ROBOTS`](crate::MAX_ROBOTS)); a sample whose
/// slice length differs from `robot_count` is malformed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.WorldTick.v5")]
pub struct WorldTick {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// Global tick counter, strictly increasing by 1.
    pub tick: u64,
    /// Current iteration (the target moves once at the start of each).
    pub iteration: u32,
    /// Tick within the iteration; 0 means the iteration just began (strategies re-run).
    pub tick_in_iteration: u32,
    /// Number of slots in the sample's `[RobotSlot]` slice (the swarm's size), at most
    /// [`MAX_ROBOTS`](crate::MAX_ROBOTS).
    pub robot_count: u32,
    /// 1 once the target is captured.
    pub captured: u8,
    /// 1 if the run is over; robots stop after this tick.
    pub done: u8,
    /// Always 0.
    pub _pad: [u8; 2],
}

const _: () = assert!(size_of::<WorldTick>() == 56);
const _: () = assert!(align_of::<WorldTick>() == 8);

/// [`Obstacle::kind`] of a disc: `size = [radius, 0]`.
pub const OBSTACLE_DISC: u8 = 0;
/// [`Obstacle::kind`] of an axis-aligned box: `size = [half_width, half_height]`.
pub const OBSTACLE_BOX: u8 = 1;

/// One static obstacle; the map is sent as a `[Obstacle]` slice.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.Obstacle.v5")]
pub struct Obstacle {
    /// [`OBSTACLE_DISC`] or [`OBSTACLE_BOX`].
    pub kind: u8,
    /// Always 0.
    pub _pad: [u8; 3],
    /// Centre, metres.
    pub center: [f32; 2],
    /// `[radius, 0]` for a disc, `[half_width, half_height]` for a box, metres.
    pub size: [f32; 2],
}

const _: () = assert!(size_of::<Obstacle>() == 20);
const _: () = assert!(align_of::<Obstacle>() == 4);

/// User header of the map sample (`[Obstacle]` slice): the world's bounds and the hunt's
/// identity. A robot compares the identity with its own flags before it takes part: a robot
/// started with another seed, team size or config would play a different hunt, so it refuses
/// to start (exit 2) naming the flag that differs.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.MapInfo.v5")]
pub struct MapInfo {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// World width, metres; the world spans `x in [0, width]`.
    pub width: f32,
    /// World height, metres; the world spans `y in [0, height]`.
    pub height: f32,
    /// Number of obstacles in the slice (equals the slice length).
    pub obstacle_count: u32,
    /// The hunt's team size (`--hunters`).
    pub hunters: u32,
    /// The hunt's seed (`--seed`).
    pub seed: u64,
    /// Digest of the hunt's config (`hfc_core::config::Config::digest`: everything but the
    /// host-local `[swarm]` supervision section).
    pub config_digest: u64,
}

const _: () = assert!(size_of::<MapInfo>() == 64);
const _: () = assert!(align_of::<MapInfo>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn robot_slot_field_offsets_are_pinned() {
        assert_eq!(offset_of!(RobotSlot, pose), 0);
        assert_eq!(offset_of!(RobotSlot, fitness), 8);
        assert_eq!(offset_of!(RobotSlot, generation), 12);
        assert_eq!(offset_of!(RobotSlot, alive), 16);
        assert_eq!(offset_of!(RobotSlot, lost), 17);
        assert_eq!(offset_of!(RobotSlot, _pad), 18);
    }

    #[test]
    fn world_tick_field_offsets_are_pinned() {
        assert_eq!(offset_of!(WorldTick, header), 0);
        assert_eq!(offset_of!(WorldTick, tick), 32);
        assert_eq!(offset_of!(WorldTick, iteration), 40);
        assert_eq!(offset_of!(WorldTick, tick_in_iteration), 44);
        assert_eq!(offset_of!(WorldTick, robot_count), 48);
        assert_eq!(offset_of!(WorldTick, captured), 52);
        assert_eq!(offset_of!(WorldTick, done), 53);
        assert_eq!(offset_of!(WorldTick, _pad), 54);
    }

    #[test]
    fn obstacle_and_map_info_field_offsets_are_pinned() {
        assert_eq!(offset_of!(Obstacle, kind), 0);
        assert_eq!(offset_of!(Obstacle, _pad), 1);
        assert_eq!(offset_of!(Obstacle, center), 4);
        assert_eq!(offset_of!(Obstacle, size), 12);
        assert_eq!(offset_of!(MapInfo, header), 0);
        assert_eq!(offset_of!(MapInfo, width), 32);
        assert_eq!(offset_of!(MapInfo, height), 36);
        assert_eq!(offset_of!(MapInfo, obstacle_count), 40);
        assert_eq!(offset_of!(MapInfo, hunters), 44);
        assert_eq!(offset_of!(MapInfo, seed), 48);
        assert_eq!(offset_of!(MapInfo, config_digest), 56);
    }
}
