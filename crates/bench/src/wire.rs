//! The swarm's message layouts as bytes, for the socket baselines.
//!
//! The baselines send exactly the bytes iceoryx2 carries: a [`WorldTick`] (1336 B) or a
//! [`RobotState`] (80 B) as laid out in `shm-layout`, with no serialisation step, so the
//! comparison measures transport only. That is sound because every layout there is
//! `#[repr(C)]`, `Copy`, made of integers and floats only, with every padding byte an explicit
//! field: all bytes of a value are initialised, and every bit pattern is a valid value.

use shm_layout::{Header, RobotState, WorldTick};
use std::io::{Read, Write};

/// A layout that may be viewed as bytes and rebuilt from any bytes of its size.
///
/// # Safety
/// The type must be `#[repr(C)]`, `Copy`, free of implicit padding, and valid for every bit
/// pattern (integers and floats only).
pub(crate) unsafe trait Plain: Copy + Default {}
// SAFETY: shm-layout's payloads are repr(C), integer/float fields only, with explicit `_pad`
// fields and const size asserts (see that crate's docs).
unsafe impl Plain for WorldTick {}
// SAFETY: as above.
unsafe impl Plain for RobotState {}
// SAFETY: as above.
unsafe impl Plain for Header {}

/// The bytes of `value`.
pub(crate) fn as_bytes<T: Plain>(value: &T) -> &[u8] {
    // SAFETY: `T: Plain` has no uninitialised bytes; the slice covers exactly `value`.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

/// A `T` rebuilt from the first `size_of::<T>()` bytes of `bytes` (`None` if shorter).
pub(crate) fn from_bytes<T: Plain>(bytes: &[u8]) -> Option<T> {
    if bytes.len() < size_of::<T>() {
        return None;
    }
    // SAFETY: enough bytes are there; `T: Plain` is valid for any bit pattern; the read is
    // unaligned-safe.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// Writes `value`'s bytes to `w`.
pub(crate) fn write_value<T: Plain>(w: &mut dyn Write, value: &T) -> std::io::Result<()> {
    w.write_all(as_bytes(value))
}

/// Reads one `T` from `r` (through `buf`, grown as needed).
pub(crate) fn read_value<T: Plain>(r: &mut dyn Read, buf: &mut Vec<u8>) -> std::io::Result<T> {
    buf.resize(size_of::<T>(), 0);
    r.read_exact(buf)?;
    from_bytes(buf).ok_or_else(|| std::io::Error::other("short message"))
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
        tick.slots[2].pose = [1.5, -2.25];
        let bytes = as_bytes(&tick).to_vec();
        assert_eq!(bytes.len(), 1336);
        assert_eq!(from_bytes::<WorldTick>(&bytes), Some(tick));
        assert_eq!(from_bytes::<WorldTick>(&bytes[..100]), None);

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
