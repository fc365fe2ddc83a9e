//! The swarm's message layouts as bytes, for the socket baselines.
//!
//! The baselines send exactly the bytes iceoryx2 carries: a world tick ([`WorldTick`], 56 B,
//! then its N [`RobotSlot`]s, 20 B each) or a [`RobotState`] (80 B) as laid out in
//! `shm-layout`, with no serialisation step, so the
//! comparison measures transport only: every layout there is plain data (`bytemuck::Pod`,
//! derived and so checked for padding in `shm-layout`), viewed as bytes without a copy.

use bytemuck::Pod;
#[cfg(test)]
use shm_layout::{Header, RobotState};
use shm_layout::{RobotSlot, WorldTick};
use std::io::{Read, Write};

/// The bytes of `value`.
pub(crate) fn as_bytes<T: Pod>(value: &T) -> &[u8] {
    bytemuck::bytes_of(value)
}

/// A `T` rebuilt from the first `size_of::<T>()` bytes of `bytes` (`None` if shorter).
pub(crate) fn from_bytes<T: Pod>(bytes: &[u8]) -> Option<T> {
    bytes
        .get(..size_of::<T>())
        .map(bytemuck::pod_read_unaligned)
}

/// Writes `value`'s bytes to `w`.
pub(crate) fn write_value<T: Pod>(w: &mut dyn Write, value: &T) -> std::io::Result<()> {
    w.write_all(as_bytes(value))
}

/// Reads one `T` from `r` (through `buf`, grown as needed).
pub(crate) fn read_value<T: Pod>(r: &mut dyn Read, buf: &mut Vec<u8>) -> std::io::Result<T> {
    buf.resize(size_of::<T>(), 0);
    r.read_exact(buf)?;
    from_bytes(buf).ok_or_else(|| std::io::Error::other("short message"))
}

/// Writes a world tick's bytes to `w`: its header, then its slots.
pub(crate) fn write_tick(
    w: &mut dyn Write,
    tick: &WorldTick,
    slots: &[RobotSlot],
) -> std::io::Result<()> {
    w.write_all(as_bytes(tick))?;
    w.write_all(bytemuck::cast_slice(slots))
}

/// Reads one world tick from `r` (its header, then its `robot_count` slots into `buf`, which
/// are not kept: the baselines' robots read only the header).
pub(crate) fn read_tick(r: &mut dyn Read, buf: &mut Vec<u8>) -> std::io::Result<WorldTick> {
    let tick: WorldTick = read_value(r, buf)?;
    buf.resize(tick.robot_count as usize * size_of::<RobotSlot>(), 0);
    r.read_exact(buf)?;
    Ok(tick)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_round_trip_through_bytes() {
        let mut tick = WorldTick {
            tick: 77,
            robot_count: 3,
            done: 1,
            ..WorldTick::default()
        };
        tick.header = Header::new(9, 2, 5, 123_456);
        let mut slots = [RobotSlot::default(); 3];
        slots[2].pose = [1.5, -2.25];
        let mut bytes = Vec::new();
        write_tick(&mut bytes, &tick, &slots).expect("write");
        assert_eq!(bytes.len(), 56 + 3 * 20);
        assert_eq!(from_bytes::<WorldTick>(&bytes), Some(tick));
        assert_eq!(from_bytes::<WorldTick>(&bytes[..50]), None);
        let mut buf = Vec::new();
        let mut cursor = std::io::Cursor::new(bytes.clone());
        assert_eq!(read_tick(&mut cursor, &mut buf).ok(), Some(tick));
        assert_eq!(buf, bytes[56..]);

        let state = RobotState {
            tick: 4,
            fitness: -3.5,
            ..RobotState::default()
        };
        let mut buf = Vec::new();
        let mut cursor = std::io::Cursor::new(as_bytes(&state).to_vec());
        assert_eq!(
            read_value::<RobotState>(&mut cursor, &mut buf).ok(),
            Some(state)
        );
    }
}
