//! What only the world knows: the targets. Sent to the trainer and the observers (live view,
//! Foxglove server), never to a robot strategy — with the one named exception of
//! [`OracleTarget`].
//!
//! [`TargetState`] carries every target of the hunt (up to [`MAX_TARGETS`]): the one in focus
//! in `position`, then all of them with their captures. [`OracleTarget`] carries the target in
//! focus only; its bytes are the first 56 bytes of a [`TargetState`] (the same fields at the
//! same offsets), under another type name and service, so a robot process that subscribes to
//! the target can only do so by naming the oracle explicitly (and a review can grep for it).

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// Largest number of targets of one hunt: the length of [`TargetState::positions`] and
/// [`TargetState::capture_iteration`], and the bits of [`TargetState::captured`] in use.
pub const MAX_TARGETS: usize = 16;

/// The targets at a tick (world → trainer / observers only).
///
/// Slots `0..target_count` of the arrays hold the targets, target 0 first; the slots beyond
/// are zero. Bit `k` of `captured` is set exactly when `capture_iteration[k]` is not 0. One
/// target (the paper's hunt) is `target_count = 1`, `focus = 0`, `positions[0] = position`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.TargetState.v5")]
pub struct TargetState {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// World tick of the positions.
    pub tick: u64,
    /// Iteration of that tick.
    pub iteration: u32,
    /// Always 0.
    pub _pad: u32,
    /// Position of the target in focus (`positions[focus]`), metres: the one the oracle is
    /// told, the free target nearest to the live hunters' centroid.
    pub position: [f32; 2],
    /// Number of targets of the hunt, 1..=[`MAX_TARGETS`].
    pub target_count: u32,
    /// Index of the target in focus, below `target_count`.
    pub focus: u32,
    /// Bit `k` set: target `k` is captured (it stopped where it was caught).
    pub captured: u32,
    /// Always 0.
    pub _pad1: u32,
    /// Every target's position, metres, target 0 first.
    pub positions: [[f32; 2]; MAX_TARGETS],
    /// The iteration each target was captured in; 0 while it is free (iterations count
    /// from 1).
    pub capture_iteration: [u32; MAX_TARGETS],
}

impl Default for TargetState {
    fn default() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}

const _: () = assert!(size_of::<TargetState>() == 72 + 8 * MAX_TARGETS + 4 * MAX_TARGETS);
const _: () = assert!(size_of::<TargetState>() == 264);
const _: () = assert!(align_of::<TargetState>() == 8);
const _: () = assert!(MAX_TARGETS <= u32::BITS as usize);

/// The target in focus for the reference strategy `greedy-oracle`, the only robot strategy
/// allowed to know where a target is (a baseline, not a hunter). Published by the world only
/// when a run uses that strategy. Its fields are the first fields of [`TargetState`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.OracleTarget.v5")]
pub struct OracleTarget {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// World tick of the position.
    pub tick: u64,
    /// Iteration of that tick.
    pub iteration: u32,
    /// Always 0.
    pub _pad: u32,
    /// Position of the target in focus, metres.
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
        assert_eq!(offset_of!(TargetState, target_count), 56);
        assert_eq!(offset_of!(TargetState, focus), 60);
        assert_eq!(offset_of!(TargetState, captured), 64);
        assert_eq!(offset_of!(TargetState, _pad1), 68);
        assert_eq!(offset_of!(TargetState, positions), 72);
        assert_eq!(offset_of!(TargetState, capture_iteration), 200);
    }

    #[test]
    fn oracle_target_field_offsets_are_pinned() {
        assert_eq!(offset_of!(OracleTarget, header), 0);
        assert_eq!(offset_of!(OracleTarget, tick), 32);
        assert_eq!(offset_of!(OracleTarget, iteration), 40);
        assert_eq!(offset_of!(OracleTarget, _pad), 44);
        assert_eq!(offset_of!(OracleTarget, position), 48);
    }

    #[test]
    fn the_oracle_target_is_a_prefix_of_the_target_state() {
        let t = TargetState {
            tick: 7,
            iteration: 3,
            position: [1.5, -2.0],
            target_count: 2,
            captured: 1,
            ..TargetState::default()
        };
        let o = OracleTarget {
            header: t.header,
            tick: t.tick,
            iteration: t.iteration,
            _pad: 0,
            position: t.position,
        };
        assert_eq!(
            bytemuck::bytes_of(&o),
            &bytemuck::bytes_of(&t)[..size_of::<OracleTarget>()]
        );
    }
}
