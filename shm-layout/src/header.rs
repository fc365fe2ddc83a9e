//! The header every message starts with.
//!
//! The header lets a receiver reject what it must not apply: a message of another layout
//! (`layout_version`), of a previous incarnation of its sender (`generation`), or an old or
//! duplicated one (`sequence`). It carries no meaning of its own beyond that.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::LAYOUT_VERSION;

/// Sender id of the world process in [`Header::robot_id`].
pub const SENDER_WORLD: u32 = u32::MAX;
/// Sender id of the trainer process in [`Header::robot_id`].
pub const SENDER_TRAINER: u32 = u32::MAX - 1;
/// Sender id of the launcher (supervisor) in [`Header::robot_id`].
pub const SENDER_LAUNCHER: u32 = u32::MAX - 2;
/// Sender id of a control client (`swarm-ctl`) in [`Header::robot_id`].
pub const SENDER_CONTROL: u32 = u32::MAX - 3;
/// Sender id of a Zenoh bridge (`swarm-bridge`) in [`Header::robot_id`].
pub const SENDER_BRIDGE: u32 = u32::MAX - 4;

/// Common header of every message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.Header.v5")]
pub struct Header {
    /// [`LAYOUT_VERSION`] of the sender's build.
    pub layout_version: u32,
    /// Sender id: a robot's id (`0..MAX_ROBOTS`), or one of the `SENDER_*` constants for the
    /// other processes.
    pub robot_id: u32,
    /// Process-start generation the launcher gave the sender (argv/env). A receiver accepts a
    /// robot's message only from the generation it registered for that robot's slot.
    pub generation: u32,
    /// Always 0; makes the padding before `sequence` explicit.
    pub _pad: u32,
    /// Per-sender, per-service message counter, starting at 0 and incremented by 1 per message.
    pub sequence: u64,
    /// Send time, nanoseconds of `CLOCK_MONOTONIC` (comparable between processes of one host,
    /// not between hosts, not wall-clock time).
    pub timestamp_ns: u64,
}

impl Header {
    /// A header of this build's [`LAYOUT_VERSION`].
    pub const fn new(robot_id: u32, generation: u32, sequence: u64, timestamp_ns: u64) -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            robot_id,
            generation,
            _pad: 0,
            sequence,
            timestamp_ns,
        }
    }
}

const _: () = assert!(size_of::<Header>() == 32);
const _: () = assert!(align_of::<Header>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn header_field_offsets_are_pinned() {
        assert_eq!(offset_of!(Header, layout_version), 0);
        assert_eq!(offset_of!(Header, robot_id), 4);
        assert_eq!(offset_of!(Header, generation), 8);
        assert_eq!(offset_of!(Header, _pad), 12);
        assert_eq!(offset_of!(Header, sequence), 16);
        assert_eq!(offset_of!(Header, timestamp_ns), 24);
    }

    #[test]
    fn new_header_carries_this_layout_version() {
        let h = Header::new(3, 2, 7, 11);
        assert_eq!(h.layout_version, LAYOUT_VERSION);
        assert_eq!(h._pad, 0);
    }
}
