//! What only the world knows: the target. Sent to the trainer and the recorder, never to a
//! robot strategy — with the one named exception of [`OracleTarget`].
//!
//! [`TargetState`] and [`OracleTarget`] have the same bytes but different type names and
//! services, so a robot process that subscribes to the target can only do so by naming the
//! oracle explicitly (and a review can grep for it).

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// The target's position at a tick (world → trainer / recorder only).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.TargetState.v4")]
pub struct TargetState {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// World tick of the position.
    pub tick: u64,
    /// Iteration of that tick.
    pub iteration: u32,
    /// Always 0.
    pub _pad: u32,
    /// Target position, metres.
    pub position: [f32; 2],
}

const _: () = assert!(size_of::<TargetState>() == 56);
const _: () = assert!(align_of::<TargetState>() == 8);

/// The target's position for the reference strategy `greedy-oracle`, the only robot strategy
/// allowed to know where the target is (a baseline, not a hunter). Published by the world only
/// when a run uses that strategy.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.OracleTarget.v4")]
pub struct OracleTarget {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// World tick of the position.
    pub tick: u64,
    /// Iteration of that tick.
    pub iteration: u32,
    /// Always 0.
    pub _pad: u32,
    /// Target position, metres.
    pub position: [f32; 2],
}

const _: () = assert!(size_of::<OracleTarget>() == 56);
const _: () = assert!(align_of::<OracleTarget>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn target_state_field_offsets_are_pinned() {
        assert_eq!(offset_of!(TargetState, header), 0);
        assert_eq!(offset_of!(TargetState, tick), 32);
        assert_eq!(offset_of!(TargetState, iteration), 40);
        assert_eq!(offset_of!(TargetState, _pad), 44);
        assert_eq!(offset_of!(TargetState, position), 48);
    }

    #[test]
    fn oracle_target_field_offsets_are_pinned() {
        assert_eq!(offset_of!(OracleTarget, header), 0);
        assert_eq!(offset_of!(OracleTarget, tick), 32);
        assert_eq!(offset_of!(OracleTarget, iteration), 40);
        assert_eq!(offset_of!(OracleTarget, _pad), 44);
        assert_eq!(offset_of!(OracleTarget, position), 48);
    }
}
