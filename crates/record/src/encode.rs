//! The bytes of each channel's messages, written once for every sink: the MCAP recorder
//! ([`super::writer`]) and the live Foxglove server (`swarm-launch --foxglove`) both encode
//! through these functions, so a live message is byte for byte the message a recording holds
//! for the same tick (and one Foxglove layout works for both).
//!
//! A hunt's channels ([`Channel`], with their topics, schema names, encodings and schemas) are
//! in two groups here: the start messages, once per hunt ([`START_CHANNELS`]: the map, the
//! scenario and the scene's floor and obstacles), and the tick messages, once per tick
//! ([`TICK_CHANNELS`]: world tick, robot states, target and the scene's robots), which are
//! built from one [`TickMessages`]. Message times are simulated time (tick × tick_dt, see
//! [`tick_ns`]); the scene's entities carry that time too.
//!
//! Invariants: every function appends to `buf` without clearing it (the caller owns the
//! buffer and clears it between messages); a tick's leader is the first robot whose decision
//! has the leader role ([`leader_of`]), wherever the tick was assembled.

use super::messages::{DecisionMsg, MapMsg, RobotStatesMsg, ScenarioMsg, TargetMsg, WorldTickMsg};
use super::schema::Channel;
use super::{RecordError, proto, scene};
use hfc_core::hfc::Role;

/// The channels written once, at the start of a hunt, in this order.
pub const START_CHANNELS: [Channel; 3] = [Channel::Map, Channel::Scenario, Channel::Scene];

/// The channels written at every tick, in this order.
pub const TICK_CHANNELS: [Channel; 4] = [
    Channel::WorldTick,
    Channel::RobotState,
    Channel::Target,
    Channel::Scene,
];

/// What a hunt's start messages are made of.
#[derive(Debug, Clone, PartialEq)]
pub struct StartMessages {
    pub map: MapMsg,
    pub scenario: ScenarioMsg,
}

/// One tick's messages: what the world published, what the robots decided, where the target
/// was.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TickMessages {
    pub world: WorldTickMsg,
    pub robots: RobotStatesMsg,
    pub target: TargetMsg,
}

/// The leader of a tick: the first robot whose decision has the leader role.
pub fn leader_of(decisions: &[DecisionMsg]) -> Option<usize> {
    decisions
        .iter()
        .find(|d| d.role == Role::Leader)
        .map(|d| d.id)
}

/// A message time, nanoseconds of simulated time: tick × `tick_ns` (ns per tick).
pub fn tick_ns(tick: u64, tick_ns: f64) -> u64 {
    (tick as f64 * tick_ns).round() as u64
}

/// Nanoseconds per tick of a hunt whose tick lasts `tick_dt` seconds (at least 1).
pub fn ns_per_tick(tick_dt: f32) -> f64 {
    (tick_dt as f64 * 1e9).max(1.0)
}

/// Append channel `c`'s start message (for [`Channel::Scene`], the floor and obstacles at
/// time 0). Returns false for a channel without one.
pub fn start(c: Channel, m: &StartMessages, buf: &mut Vec<u8>) -> Result<bool, RecordError> {
    match c {
        Channel::Map => json(buf, &m.map)?,
        Channel::Scenario => json(buf, &m.scenario)?,
        Channel::Scene => scene::write_map(buf, &m.map, 0),
        _ => return Ok(false),
    }
    Ok(true)
}

/// Append channel `c`'s message of tick `t` at time `ns` (`map` draws the scene). Returns
/// false for a channel without tick messages.
pub fn tick(c: Channel, map: &MapMsg, t: &TickMessages, ns: u64, buf: &mut Vec<u8>) -> bool {
    let mut enc = proto::TickEncoder;
    match c {
        Channel::WorldTick => enc.world_tick(buf, &t.world),
        Channel::RobotState => enc.robot_states(buf, &t.robots),
        Channel::Target => enc.target(buf, &t.target),
        Channel::Scene => scene::write_tick(buf, map, &t.world, &t.robots.robots, &t.target, ns),
        _ => return false,
    }
    true
}

/// Append a JSON channel's message.
pub fn json<T: serde::Serialize>(buf: &mut Vec<u8>, msg: &T) -> Result<(), RecordError> {
    serde_json::to_writer(buf, msg).map_err(|e| RecordError::Encode(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn every_tick_and_start_channel_has_a_message_and_no_other() {
        let map = MapMsg {
            width: 10.0,
            height: 8.0,
            robot_radius: 0.25,
            target_radius: 0.2,
            capture_radius: 1.0,
            obstacles: Vec::new(),
        };
        let start_msgs = StartMessages {
            map: map.clone(),
            scenario: ScenarioMsg {
                hunters: vec![Vec2::ONE],
                target: Vec2::ZERO,
            },
        };
        let t = TickMessages::default();
        for c in Channel::ALL {
            let mut buf = Vec::new();
            let wrote = start(c, &start_msgs, &mut buf).unwrap();
            assert_eq!(wrote, START_CHANNELS.contains(&c), "{c:?}");
            assert_eq!(wrote, !buf.is_empty(), "{c:?}");
            let mut buf = Vec::new();
            let wrote = tick(c, &map, &t, 5, &mut buf);
            assert_eq!(wrote, TICK_CHANNELS.contains(&c), "{c:?}");
        }
    }
}
