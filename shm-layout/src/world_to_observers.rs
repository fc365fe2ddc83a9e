//! What the world tells observers (`swarm-ctl status`, `swarm top`) about its own health:
//! the messages it refused, by reason, and the deadlines robots missed. Published at the
//! start of every iteration and whenever a count changes; the service keeps the newest sample
//! in its history, so a fresh observer has the current counts at once.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// Number of drop-reason counters in [`WorldHealth::drops`] (room to spare; the library's
/// `lockstep::DropReason` names the ones in use, by index).
pub const MAX_DROP_REASONS: usize = 16;

/// The world's counters since it (re)started.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.WorldHealth.v5")]
pub struct WorldHealth {
    /// `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
    pub header: Header,
    /// The world tick the counts are as of.
    pub tick: u64,
    /// Deadlines missed by robots, all slots together.
    pub deadline_misses: u64,
    /// Robot messages refused, per reason index.
    pub drops: [u64; MAX_DROP_REASONS],
}

const _: () = assert!(size_of::<WorldHealth>() == 48 + 8 * MAX_DROP_REASONS);
const _: () = assert!(align_of::<WorldHealth>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn world_health_field_offsets_are_pinned() {
        assert_eq!(offset_of!(WorldHealth, header), 0);
        assert_eq!(offset_of!(WorldHealth, tick), 32);
        assert_eq!(offset_of!(WorldHealth, deadline_misses), 40);
        assert_eq!(offset_of!(WorldHealth, drops), 48);
    }
}
