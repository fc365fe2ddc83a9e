//! What every process of a swarm tells observers (`swarm-ctl status`) about the messages it
//! refused: a robot the world ticks, maps and weights of strangers, the trainer the
//! transitions, the launcher the control requests without its token. Published when a count
//! changed (at most a few times a second); the service keeps each publisher's newest sample in
//! its history, so a fresh observer has every process's counts at once.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;
use crate::world_to_observers::MAX_DROP_REASONS;

/// One process's refused messages since it started.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.Refusals.v5")]
pub struct Refusals {
    /// `robot_id` names the process: a robot's id or a `SENDER_*` constant.
    pub header: Header,
    /// The publishing process's pid (an observer also checks it against iceoryx2's).
    pub pid: u32,
    /// Always 0.
    pub _pad: u32,
    /// Messages refused, per reason index (the library's `lockstep::DropReason`).
    pub drops: [u64; MAX_DROP_REASONS],
}

const _: () = assert!(size_of::<Refusals>() == 40 + 8 * MAX_DROP_REASONS);
const _: () = assert!(align_of::<Refusals>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn refusals_field_offsets_are_pinned() {
        assert_eq!(offset_of!(Refusals, header), 0);
        assert_eq!(offset_of!(Refusals, pid), 32);
        assert_eq!(offset_of!(Refusals, _pad), 36);
        assert_eq!(offset_of!(Refusals, drops), 40);
    }
}
