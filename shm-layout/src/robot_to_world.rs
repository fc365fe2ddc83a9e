//! What a robot tells the world (and its peers) once per tick.
//!
//! A robot publishes exactly one [`RobotState`] per world tick it answers, computed from that
//! tick's contents alone. The world applies it only if `header.generation` is the generation it
//! registered for the robot's slot and `tick` is the tick it is waiting for.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// Role of a robot in the HFC strategy ([`RobotState::role`]).
pub mod role {
    /// The robot with the best sensed fitness of the iteration.
    pub const LEADER: u8 = 0;
    /// A robot that follows the leader's formation.
    pub const FOLLOWER: u8 = 1;
    /// A robot that explores against the swarm's direction.
    pub const ANTAGONIST: u8 = 2;
    /// No role: not yet assigned, lost, or a strategy without roles.
    pub const NONE: u8 = 3;
}

/// Bits of [`RobotState::flags`].
pub mod flags {
    /// The robot has (re)started and asks to be registered with `header.generation`; the
    /// state's motion fields are not an action and must not be applied.
    pub const ANNOUNCE: u16 = 1 << 0;
    /// [`RobotState::dp`](super::RobotState::dp) holds a desired position.
    pub const DP_VALID: u16 = 1 << 1;
    /// The robot is leaving cleanly (stop request); it will send nothing after this state.
    pub const LEAVING: u16 = 1 << 2;
}

/// [`RobotState::pid`] of a state that reached this host through a bridge: the sender runs
/// on another host, so its liveness cannot be probed here (no real process has pid 0).
pub const PID_REMOTE: u32 = 0;

/// A robot's state for one tick: its commanded move and what it decided.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.RobotState.v5")]
pub struct RobotState {
    /// `robot_id` is the robot's id; `generation` its process generation.
    pub header: Header,
    /// World tick this state answers.
    pub tick: u64,
    /// Iteration of that tick.
    pub iteration: u32,
    /// One of the [`role`] constants.
    pub role: u8,
    /// Always 0.
    pub _pad0: u8,
    /// Bits of [`flags`].
    pub flags: u16,
    /// The robot's pose as it believes it (the accepted pose of the tick it answers), metres.
    pub pose: [f32; 2],
    /// Commanded velocity for this tick, metres per tick-second; the world clamps and applies it.
    pub velocity: [f32; 2],
    /// Desired position Dp of the strategy, metres (valid if `flags & DP_VALID`).
    pub dp: [f32; 2],
    /// Echo of the fitness the world sensed for this robot in the tick it answers.
    pub fitness: f32,
    /// The sender's process id: lets the world tell a slow robot from a dead or stopped one.
    /// [`PID_REMOTE`] when the state came from another host.
    pub pid: u32,
}

const _: () = assert!(size_of::<RobotState>() == 80);
const _: () = assert!(align_of::<RobotState>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn robot_state_field_offsets_are_pinned() {
        assert_eq!(offset_of!(RobotState, header), 0);
        assert_eq!(offset_of!(RobotState, tick), 32);
        assert_eq!(offset_of!(RobotState, iteration), 40);
        assert_eq!(offset_of!(RobotState, role), 44);
        assert_eq!(offset_of!(RobotState, _pad0), 45);
        assert_eq!(offset_of!(RobotState, flags), 46);
        assert_eq!(offset_of!(RobotState, pose), 48);
        assert_eq!(offset_of!(RobotState, velocity), 56);
        assert_eq!(offset_of!(RobotState, dp), 64);
        assert_eq!(offset_of!(RobotState, fitness), 72);
        assert_eq!(offset_of!(RobotState, pid), 76);
    }
}
