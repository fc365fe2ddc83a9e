//! What crosses the network, as pure functions: which services a bridge forwards, the Zenoh
//! key of each, the message bytes, and the checks a message passes on arrival.
//!
//! A message travels as its raw `#[repr(C)]` bytes (every padding byte is an explicit field in
//! [`shm_layout`], so the bytes are fully defined). On arrival it is accepted only if its key
//! is one of this build's keys (`hfc/<swarm-id>/v<LAYOUT_VERSION>/…`, so another layout's
//! traffic never matches), its length is exactly the payload's size (for a slice message, the
//! header's size plus as many elements as the header counts), its header's
//! `layout_version` is this build's, and its origin marker names another bridge. Nothing here
//! does I/O; which bridge may speak for which sender is [`crate::inbound`]'s job.

use bytemuck::Pod;
use hfc_core::lockstep::DropReason;
use shm_layout::{
    Header, LAYOUT_VERSION, MapInfo, Obstacle, OracleTarget, RobotSlot, RobotState, Service,
    WorldTick, service_name,
};

/// The services a bridge forwards, both ways: everything a robot needs from the world and
/// the world from a robot. (The target state and transitions stay on the world's host: the
/// trainer and recorder run there; control stays with each host's launcher.)
pub const FORWARDED: [Service; 4] = [
    Service::WorldTick,
    Service::RobotState,
    Service::Map,
    Service::OracleTarget,
];

/// Zenoh key of `service` in swarm `swarm_id`: the same text as its iceoryx2 service name,
/// `hfc/<swarm-id>/v<LAYOUT_VERSION>/…`.
pub fn key_of(swarm_id: &str, service: Service) -> Result<String, shm_layout::ServiceNameError> {
    service_name(swarm_id, service)
}

/// The key expression a bridge subscribes to: every key of the swarm, of any layout version
/// (so that traffic of another layout is seen and counted, not silently missed).
pub fn swarm_key_expr(swarm_id: &str) -> Result<String, shm_layout::ServiceNameError> {
    shm_layout::validate_swarm_id(swarm_id)?;
    Ok(format!("hfc/{swarm_id}/**"))
}

/// The forwarded service a key names, if it is one of this build's keys.
pub fn service_of_key(swarm_id: &str, key: &str) -> Option<Service> {
    FORWARDED
        .into_iter()
        .find(|s| key_of(swarm_id, *s).is_ok_and(|k| k == key))
}

/// Why an arriving message was not injected: the bus's own drop reasons
/// ([`DropReason::NotForwarded`], [`DropReason::WrongSize`], [`DropReason::WrongLayout`],
/// [`DropReason::Unmarked`] here, [`DropReason::Impostor`] in [`crate::inbound`]), so the
/// bridge's refusals read like every other process's in `swarm-ctl status`.
pub type Reject = DropReason;

/// The fixed-size payloads the bridge carries: plain data (`Pod`: `#[repr(C)]`, no padding,
/// every bit pattern valid, checked by the derive in `shm-layout`) with a header.
pub trait Wire: Pod {
    /// The header, for the layout check.
    fn header(&self) -> &Header;
    /// The world tick the message is of or answers, if it names one (for the bridge's
    /// per-hop times, [`crate::hops`]).
    fn tick(&self) -> Option<u64> {
        None
    }
}

/// The world tick's user header (its slots follow it: [`tick_to_bytes`]).
impl Wire for WorldTick {
    fn header(&self) -> &Header {
        &self.header
    }
    fn tick(&self) -> Option<u64> {
        Some(self.tick)
    }
}
impl Wire for RobotState {
    fn header(&self) -> &Header {
        &self.header
    }
    fn tick(&self) -> Option<u64> {
        Some(self.tick)
    }
}
impl Wire for OracleTarget {
    fn header(&self) -> &Header {
        &self.header
    }
    fn tick(&self) -> Option<u64> {
        Some(self.tick)
    }
}
impl Wire for MapInfo {
    fn header(&self) -> &Header {
        &self.header
    }
}

/// The bytes of `value`.
pub fn to_bytes<T: Wire>(value: &T) -> &[u8] {
    bytemuck::bytes_of(value)
}

/// A fixed-size message back from its bytes, if its length and layout version are right.
pub fn from_bytes<T: Wire>(bytes: &[u8]) -> Result<T, Reject> {
    if bytes.len() != size_of::<T>() {
        return Err(Reject::WrongSize);
    }
    let value: T = bytemuck::pod_read_unaligned(bytes);
    if value.header().layout_version != LAYOUT_VERSION {
        return Err(Reject::WrongLayout);
    }
    Ok(value)
}

/// A slice sample (a user header and its elements) as one message: the header's bytes, then
/// the elements' bytes.
fn slice_to_bytes<H: Wire, T: Pod>(head: &H, items: &[T]) -> Vec<u8> {
    let mut out = Vec::with_capacity(size_of::<H>() + size_of_val(items));
    out.extend_from_slice(to_bytes(head));
    out.extend_from_slice(bytemuck::cast_slice(items));
    out
}

/// A slice sample back from [`slice_to_bytes`]'s bytes, if they are well formed: a whole
/// number of elements, as many as `count` reads from the header.
fn slice_from_bytes<H: Wire, T: Pod>(
    bytes: &[u8],
    count: impl FnOnce(&H) -> u32,
) -> Result<(H, Vec<T>), Reject> {
    let head = size_of::<H>();
    if bytes.len() < head || !(bytes.len() - head).is_multiple_of(size_of::<T>()) {
        return Err(Reject::WrongSize);
    }
    let info: H = from_bytes(&bytes[..head])?;
    let items: Vec<T> = bytes[head..]
        .chunks_exact(size_of::<T>())
        .map(bytemuck::pod_read_unaligned::<T>)
        .collect();
    if count(&info) as usize != items.len() {
        return Err(Reject::WrongSize);
    }
    Ok((info, items))
}

/// The map as one message: its [`MapInfo`] bytes, then the obstacles' bytes.
pub fn map_to_bytes(info: &MapInfo, obstacles: &[Obstacle]) -> Vec<u8> {
    slice_to_bytes(info, obstacles)
}

/// The map back from [`map_to_bytes`]'s bytes, if they are well formed.
pub fn map_from_bytes(bytes: &[u8]) -> Result<(MapInfo, Vec<Obstacle>), Reject> {
    slice_from_bytes(bytes, |i: &MapInfo| i.obstacle_count)
}

/// A world tick as one message: its [`WorldTick`] bytes, then its `robot_count` slots' bytes
/// (as long as the swarm, like the shared-memory sample).
pub fn tick_to_bytes(tick: &WorldTick, slots: &[RobotSlot]) -> Vec<u8> {
    slice_to_bytes(tick, slots)
}

/// A world tick back from [`tick_to_bytes`]'s bytes, if they are well formed.
pub fn tick_from_bytes(bytes: &[u8]) -> Result<(WorldTick, Vec<RobotSlot>), Reject> {
    slice_from_bytes(bytes, |t: &WorldTick| t.robot_count)
}

/// The origin marker a bridge attaches to everything it puts on Zenoh: `HFCB` and its id.
pub fn origin_marker(bridge_id: u64) -> [u8; 12] {
    let mut m = [0u8; 12];
    m[..4].copy_from_slice(b"HFCB");
    m[4..].copy_from_slice(&bridge_id.to_le_bytes());
    m
}

/// The attachment a bridge puts on Zenoh with a message: its [`origin_marker`], then the
/// time `put` was called (`CLOCK_MONOTONIC` ns, little-endian) for the per-hop times.
pub fn attachment(bridge_id: u64, sent_ns: u64) -> [u8; 20] {
    let mut a = [0u8; 20];
    a[..12].copy_from_slice(&origin_marker(bridge_id));
    a[12..].copy_from_slice(&sent_ns.to_le_bytes());
    a
}

/// The attachment of one part of a split message ([`crate::parts`]): the [`attachment`], then
/// the part's index and the part count (`u32`, little-endian each).
pub fn part_attachment(bridge_id: u64, sent_ns: u64, index: u32, count: u32) -> [u8; 28] {
    let mut a = [0u8; 28];
    a[..20].copy_from_slice(&attachment(bridge_id, sent_ns));
    a[20..24].copy_from_slice(&index.to_le_bytes());
    a[24..].copy_from_slice(&count.to_le_bytes());
    a
}

/// The part index and count a [`part_attachment`] carries (`None` for a whole message).
pub fn part_index_of(attachment: &[u8]) -> Option<(u32, u32)> {
    let index: [u8; 4] = attachment.get(20..24)?.try_into().ok()?;
    let count: [u8; 4] = attachment.get(24..28)?.try_into().ok()?;
    Some((u32::from_le_bytes(index), u32::from_le_bytes(count)))
}

/// The send time an [`attachment`] carries (`None` for a bare origin marker).
pub fn sent_ns_of(attachment: &[u8]) -> Option<u64> {
    let t: [u8; 8] = attachment.get(12..20)?.try_into().ok()?;
    Some(u64::from_le_bytes(t))
}

/// The bridge that sent a message with `attachment`, if bridge `own_id` may inject it: it
/// must carry another bridge's marker (a message without one did not come from a bridge and
/// one with ours is our own coming back); the marker may be followed by a send time
/// ([`attachment`]) and a part's place ([`part_attachment`]).
pub fn accept_origin(attachment: Option<&[u8]>, own_id: u64) -> Result<u64, Reject> {
    match attachment {
        Some(a) if matches!(a.len(), 12 | 20 | 28) && &a[..4] == b"HFCB" => {
            let mut id = [0u8; 8];
            id.copy_from_slice(&a[4..12]);
            let id = u64::from_le_bytes(id);
            if id == own_id {
                Err(Reject::Unmarked)
            } else {
                Ok(id)
            }
        }
        _ => Err(Reject::Unmarked),
    }
}

/// What a bridge does with a sample it read from its local bus: a sample that its own
/// injecting port sent came from Zenoh and is not sent back out.
pub fn export_local<O: PartialEq>(sample_origin: O, own_injector: Option<O>) -> bool {
    own_injector.is_none_or(|own| own != sample_origin)
}

/// A robot state as injected on the world's host: the sender's pid means nothing there, so
/// it becomes [`PID_REMOTE`](shm_layout::robot_to_world::PID_REMOTE) (the world then waits
/// for the robot up to its stall timeout instead of probing a local process).
pub fn as_remote(mut state: RobotState) -> RobotState {
    state.pid = shm_layout::robot_to_world::PID_REMOTE;
    state
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> RobotState {
        RobotState {
            header: Header::new(2, 1, 9, 77),
            tick: 5,
            iteration: 1,
            pose: [1.5, 2.25],
            velocity: [0.1, -0.2],
            fitness: 0.75,
            pid: 4242,
            ..Default::default()
        }
    }

    #[test]
    fn a_message_round_trips_bit_for_bit() {
        let s = state();
        let back: RobotState = from_bytes(to_bytes(&s)).expect("accepted");
        assert_eq!(to_bytes(&back), to_bytes(&s));
        let t = WorldTick {
            header: Header::new(shm_layout::header::SENDER_WORLD, 0, 3, 1),
            robot_count: 300,
            ..Default::default()
        };
        let mut slots = vec![RobotSlot::default(); 300];
        slots[299].fitness = f32::from_bits(0x7f7f_ffff);
        let bytes = tick_to_bytes(&t, &slots);
        assert_eq!(
            bytes.len(),
            size_of::<WorldTick>() + 300 * size_of::<RobotSlot>()
        );
        let (back, back_slots) = tick_from_bytes(&bytes).expect("accepted");
        assert_eq!(back, t);
        assert_eq!(back_slots[299].fitness.to_bits(), 0x7f7f_ffff);
        assert_eq!(
            tick_from_bytes(&bytes[..bytes.len() - size_of::<RobotSlot>()]),
            Err(Reject::WrongSize),
            "a slot short of robot_count"
        );
    }

    #[test]
    fn another_layout_or_size_is_refused() {
        let mut s = state();
        s.header.layout_version = LAYOUT_VERSION + 1;
        assert_eq!(
            from_bytes::<RobotState>(to_bytes(&s)),
            Err(Reject::WrongLayout)
        );
        let s = state();
        let bytes = to_bytes(&s);
        assert_eq!(
            from_bytes::<RobotState>(&bytes[..bytes.len() - 1]),
            Err(Reject::WrongSize)
        );
        assert_eq!(from_bytes::<OracleTarget>(bytes), Err(Reject::WrongSize));
    }

    #[test]
    fn the_map_round_trips_and_a_bad_count_is_refused() {
        let info = MapInfo {
            header: Header::new(shm_layout::header::SENDER_WORLD, 0, 0, 0),
            width: 10.0,
            height: 8.0,
            obstacle_count: 2,
            ..MapInfo::default()
        };
        let obs = [
            Obstacle {
                kind: 0,
                center: [1.0, 2.0],
                size: [0.5, 0.0],
                ..Default::default()
            },
            Obstacle {
                kind: 1,
                center: [3.0, 4.0],
                size: [0.5, 0.25],
                ..Default::default()
            },
        ];
        let bytes = map_to_bytes(&info, &obs);
        assert_eq!(map_from_bytes(&bytes), Ok((info, obs.to_vec())));
        assert_eq!(
            map_from_bytes(&bytes[..bytes.len() - 20]),
            Err(Reject::WrongSize)
        );
        assert_eq!(
            map_from_bytes(&bytes[..bytes.len() - 3]),
            Err(Reject::WrongSize)
        );
    }

    #[test]
    fn own_and_unmarked_messages_are_not_injected() {
        let mine = origin_marker(7);
        assert_eq!(accept_origin(Some(&mine), 7), Err(Reject::Unmarked));
        assert_eq!(accept_origin(Some(&origin_marker(8)), 7), Ok(8));
        assert_eq!(accept_origin(None, 7), Err(Reject::Unmarked));
        assert_eq!(accept_origin(Some(b"HFCB"), 7), Err(Reject::Unmarked));
        let timed = attachment(8, 12_345);
        assert_eq!(accept_origin(Some(&timed), 7), Ok(8));
        assert_eq!(
            accept_origin(Some(&attachment(7, 1)), 7),
            Err(Reject::Unmarked)
        );
        assert_eq!(sent_ns_of(&timed), Some(12_345));
        assert_eq!(sent_ns_of(&mine), None);
        assert_eq!(accept_origin(Some(&timed[..19]), 7), Err(Reject::Unmarked));
        let part = part_attachment(8, 12_345, 2, 5);
        assert_eq!(accept_origin(Some(&part), 7), Ok(8));
        assert_eq!(sent_ns_of(&part), Some(12_345));
        assert_eq!(part_index_of(&part), Some((2, 5)));
        assert_eq!(part_index_of(&timed), None);
        assert_eq!(accept_origin(Some(&part[..27]), 7), Err(Reject::Unmarked));
    }

    #[test]
    fn what_the_bridge_injected_is_not_exported_again() {
        assert!(export_local(1, None));
        assert!(export_local(1, Some(2)));
        assert!(!export_local(2, Some(2)));
    }

    #[test]
    fn keys_are_the_service_names_and_only_this_layouts_are_known() {
        let k = key_of("s1", Service::WorldTick).expect("key");
        assert_eq!(k, format!("hfc/s1/v{LAYOUT_VERSION}/world/tick"));
        assert_eq!(service_of_key("s1", &k), Some(Service::WorldTick));
        let other = format!("hfc/s1/v{}/world/tick", LAYOUT_VERSION + 1);
        assert_eq!(service_of_key("s1", &other), None);
        assert_eq!(service_of_key("s2", &k), None);
        assert_eq!(swarm_key_expr("s1").as_deref(), Ok("hfc/s1/**"));
        assert!(swarm_key_expr("a/b").is_err());
    }

    #[test]
    fn injected_states_say_their_pid_is_remote() {
        assert_eq!(
            as_remote(state()).pid,
            shm_layout::robot_to_world::PID_REMOTE
        );
        assert_eq!(as_remote(state()).pose, state().pose);
    }
}
