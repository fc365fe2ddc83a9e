//! Control of a running swarm: `swarm-ctl` asks, the launcher answers.
//!
//! A request names one process (or all); the reply echoes the request's `header.sequence` in
//! `request_sequence` so a client can match it, and lists the launcher's process table.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::MAX_ROBOTS;
use crate::header::Header;

/// [`ControlRequest::kind`]: reply with the process table, change nothing.
pub const REQUEST_STATUS: u8 = 0;
/// [`ControlRequest::kind`]: kill the process (SIGKILL); the restart policy then applies.
pub const REQUEST_KILL: u8 = 1;
/// [`ControlRequest::kind`]: stop and start the process again with a new generation.
pub const REQUEST_RESTART: u8 = 2;
/// [`ControlRequest::kind`]: stop the process (or the whole swarm) cleanly, no restart.
pub const REQUEST_STOP: u8 = 3;

/// [`ControlRequest::robot_id`] that addresses every process of the swarm.
pub const TARGET_ALL: u32 = u32::MAX;

/// [`ProcessStatus::kind`] values.
pub const PROCESS_WORLD: u8 = 0;
/// A `swarm-robot` process.
pub const PROCESS_ROBOT: u8 = 1;
/// The `swarm-trainer` process.
pub const PROCESS_TRAINER: u8 = 2;
/// A recorder process.
pub const PROCESS_RECORDER: u8 = 3;
/// The launcher itself.
pub const PROCESS_LAUNCHER: u8 = 4;
/// A `swarm-bridge` process (split launches).
pub const PROCESS_BRIDGE: u8 = 5;

/// Entries of a [`ControlReply`]: every robot plus world, trainer and bridge, and one spare.
pub const MAX_PROCESSES: usize = MAX_ROBOTS + 4;

/// A control request.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.ControlRequest.v5")]
pub struct ControlRequest {
    /// `robot_id` is [`SENDER_CONTROL`](crate::header::SENDER_CONTROL); `sequence` identifies
    /// the request.
    pub header: Header,
    /// One of the `REQUEST_*` constants.
    pub kind: u8,
    /// Always 0.
    pub _pad: [u8; 3],
    /// Robot the request is for, or [`TARGET_ALL`].
    pub robot_id: u32,
    /// The launcher's control token (from its token file, readable only by its user); a
    /// request that changes the swarm (kill, restart, stop) without it is refused. A status
    /// request needs none.
    pub token: [u64; 2],
}

const _: () = assert!(size_of::<ControlRequest>() == 56);
const _: () = assert!(align_of::<ControlRequest>() == 8);

/// One row of the launcher's process table.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.ProcessStatus.v5")]
pub struct ProcessStatus {
    /// One of the `PROCESS_*` constants.
    pub kind: u8,
    /// 1 if the process is running (started and not yet reaped), else 0.
    pub alive: u8,
    /// Always 0.
    pub _pad0: [u8; 2],
    /// Robot id for a robot, 0 for the other kinds.
    pub id: u32,
    /// OS process id of the current incarnation (0 if none).
    pub pid: u32,
    /// Generation of the current incarnation.
    pub generation: u32,
    /// Number of restarts so far.
    pub restarts: u32,
    /// Always 0.
    pub _pad1: u32,
    /// Last world tick the process was seen answering.
    pub last_tick: u64,
}

const _: () = assert!(size_of::<ProcessStatus>() == 32);
const _: () = assert!(align_of::<ProcessStatus>() == 8);

/// The launcher's reply to a [`ControlRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.ControlReply.v5")]
pub struct ControlReply {
    /// `robot_id` is [`SENDER_LAUNCHER`](crate::header::SENDER_LAUNCHER).
    pub header: Header,
    /// `header.sequence` of the request this answers.
    pub request_sequence: u64,
    /// Echo of the request's kind.
    pub kind: u8,
    /// 1 if the request was carried out (or is being carried out), 0 if refused.
    pub accepted: u8,
    /// Always 0.
    pub _pad: [u8; 2],
    /// Number of rows in use (`entries[..entry_count]`).
    pub entry_count: u32,
    /// The process table.
    pub entries: [ProcessStatus; MAX_PROCESSES],
}

impl Default for ControlReply {
    fn default() -> Self {
        Self {
            header: Header::default(),
            request_sequence: 0,
            kind: 0,
            accepted: 0,
            _pad: [0; 2],
            entry_count: 0,
            entries: [ProcessStatus::default(); MAX_PROCESSES],
        }
    }
}

const _: () = assert!(size_of::<ControlReply>() == 48 + 32 * MAX_PROCESSES);
const _: () = assert!(align_of::<ControlReply>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn control_request_field_offsets_are_pinned() {
        assert_eq!(offset_of!(ControlRequest, header), 0);
        assert_eq!(offset_of!(ControlRequest, kind), 32);
        assert_eq!(offset_of!(ControlRequest, _pad), 33);
        assert_eq!(offset_of!(ControlRequest, robot_id), 36);
        assert_eq!(offset_of!(ControlRequest, token), 40);
    }

    #[test]
    fn process_status_field_offsets_are_pinned() {
        assert_eq!(offset_of!(ProcessStatus, kind), 0);
        assert_eq!(offset_of!(ProcessStatus, alive), 1);
        assert_eq!(offset_of!(ProcessStatus, _pad0), 2);
        assert_eq!(offset_of!(ProcessStatus, id), 4);
        assert_eq!(offset_of!(ProcessStatus, pid), 8);
        assert_eq!(offset_of!(ProcessStatus, generation), 12);
        assert_eq!(offset_of!(ProcessStatus, restarts), 16);
        assert_eq!(offset_of!(ProcessStatus, _pad1), 20);
        assert_eq!(offset_of!(ProcessStatus, last_tick), 24);
    }

    #[test]
    fn control_reply_field_offsets_are_pinned() {
        assert_eq!(offset_of!(ControlReply, header), 0);
        assert_eq!(offset_of!(ControlReply, request_sequence), 32);
        assert_eq!(offset_of!(ControlReply, kind), 40);
        assert_eq!(offset_of!(ControlReply, accepted), 41);
        assert_eq!(offset_of!(ControlReply, _pad), 42);
        assert_eq!(offset_of!(ControlReply, entry_count), 44);
        assert_eq!(offset_of!(ControlReply, entries), 48);
    }
}
