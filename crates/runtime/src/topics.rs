//! The swarm's topics as an observer sees them (`swarm-ctl list | echo | hz`, like
//! `ros2 topic list | echo | hz`): every service by its topic name (the service name after
//! `hfc/<swarm-id>/v<layout>/`), and every message as JSON.
//!
//! Pure apart from [`watch`], which subscribes like any observer (one subscriber port, never
//! a publisher), so watching a swarm cannot change it. JSON shows every field a sender sets,
//! padding left out; a world tick shows its slots (its slice: one per robot of the swarm), a
//! control request hides its token.

use std::time::Instant;

use serde_json::{Value, json};
use shm_layout::{
    ControlReply, ControlRequest, Header, MAX_ROBOTS, MapInfo, Obstacle, OracleTarget,
    PolicyWeights, Refusals, RobotSlot, RobotState, Service, TargetState, Transition, WorldHealth,
    WorldTick,
};

use crate::ipc::{Flow, IpcError, Sender, SwarmNode, WaitStrategy};
use crate::swarm::refusals::by_name;

/// A name that is no topic of the swarm.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown topic {name:?}; the topics are: {}", valid.join(", "))]
pub struct UnknownTopic {
    /// The name asked for.
    pub name: String,
    /// Every topic name there is (per-robot weights as `trainer/weights/robot-<id>`).
    pub valid: Vec<String>,
}

/// The topic name of `service`: its service name without `hfc/<swarm-id>/v<layout>/`.
pub fn topic_name(service: Service) -> String {
    // Any valid swarm id gives the same tail.
    shm_layout::service_name("x", service)
        .map(|n| n.splitn(4, '/').nth(3).unwrap_or_default().to_string())
        .unwrap_or_default()
}

/// Every topic of a swarm of `hunters` robots: the swarm-wide ones, then each robot's weights.
pub fn topics(hunters: usize) -> Vec<Service> {
    let mut all = Service::SWARM_WIDE.to_vec();
    all.extend(
        (0..hunters.min(MAX_ROBOTS) as u32).map(|robot_id| Service::PolicyWeights { robot_id }),
    );
    all
}

/// The service a topic name names (a leading `/` is allowed, as in `/world/tick`).
pub fn find(name: &str) -> Result<Service, UnknownTopic> {
    let wanted = name.trim_start_matches('/');
    topics(MAX_ROBOTS)
        .into_iter()
        .find(|s| topic_name(*s) == wanted)
        .ok_or_else(|| UnknownTopic {
            name: name.to_string(),
            valid: Service::SWARM_WIDE
                .iter()
                .map(|s| topic_name(*s))
                .chain(["trainer/weights/robot-<id>".to_string()])
                .collect(),
        })
}

fn header(h: &Header) -> Value {
    json!({
        "layout_version": h.layout_version,
        "sender": h.robot_id,
        "generation": h.generation,
        "sequence": h.sequence,
        "timestamp_ns": h.timestamp_ns,
    })
}

/// A world tick: its user header and its slots, as many as the sample carries (a well-formed
/// tick has `robot_count` of them).
pub fn world_tick(t: &WorldTick, slots: &[RobotSlot]) -> Value {
    let slots: Vec<Value> = slots
        .iter()
        .map(|s| {
            json!({
                "pose": s.pose, "fitness": s.fitness, "generation": s.generation,
                "alive": s.alive, "lost": s.lost,
            })
        })
        .collect();
    json!({
        "header": header(&t.header), "tick": t.tick, "iteration": t.iteration,
        "tick_in_iteration": t.tick_in_iteration, "robot_count": t.robot_count,
        "captured": t.captured, "done": t.done, "slots": slots,
    })
}

/// A robot state.
pub fn robot_state(s: &RobotState) -> Value {
    json!({
        "header": header(&s.header), "tick": s.tick, "iteration": s.iteration, "role": s.role,
        "flags": s.flags, "pose": s.pose, "velocity": s.velocity, "dp": s.dp,
        "fitness": s.fitness, "pid": s.pid,
    })
}

/// The map: its header and obstacles.
pub fn map(m: &MapInfo, obstacles: &[Obstacle]) -> Value {
    let obstacles: Vec<Value> = obstacles
        .iter()
        .map(|o| json!({"kind": o.kind, "center": o.center, "size": o.size}))
        .collect();
    json!({
        "header": header(&m.header), "width": m.width, "height": m.height,
        "obstacle_count": m.obstacle_count, "hunters": m.hunters, "seed": m.seed,
        "config_digest": format!("{:016x}", m.config_digest), "obstacles": obstacles,
    })
}

/// The targets' state (world → trainer, observers): the one in focus, then every one (at
/// most `MAX_TARGETS`, however many the message claims).
pub fn target_state(t: &TargetState) -> Value {
    let k = (t.target_count as usize).min(shm_layout::MAX_TARGETS);
    json!({
        "header": header(&t.header), "tick": t.tick, "iteration": t.iteration,
        "position": t.position, "target_count": t.target_count, "focus": t.focus,
        "captured": t.captured, "positions": &t.positions[..k],
        "capture_iteration": &t.capture_iteration[..k],
    })
}

/// The oracle's target (world → `greedy-oracle` robots).
pub fn oracle_target(t: &OracleTarget) -> Value {
    json!({
        "header": header(&t.header), "tick": t.tick, "iteration": t.iteration,
        "position": t.position,
    })
}

/// A robot's transition, its observations cut to `obs_len`.
pub fn transition(t: &Transition) -> Value {
    let n = (t.obs_len as usize).min(t.obs.len());
    json!({
        "header": header(&t.header), "tick": t.tick, "iteration": t.iteration,
        "obs_len": t.obs_len, "done": t.done, "obs": &t.obs[..n], "next_obs": &t.next_obs[..n],
        "action": t.action, "reward": t.reward, "policy_version": t.policy_version,
    })
}

/// A weights message: its header and how many floats it carries (not the floats).
pub fn policy_weights(w: &PolicyWeights, floats: &[f32]) -> Value {
    json!({
        "header": header(&w.header), "version": w.version, "byte_len": w.byte_len,
        "network_layout": w.network_layout, "floats": floats.len(),
    })
}

/// A control request; its token is not shown.
pub fn control_request(r: &ControlRequest) -> Value {
    json!({
        "header": header(&r.header), "kind": r.kind, "robot_id": r.robot_id,
        "token": "(not shown)",
    })
}

/// A control reply: its first `entry_count` entries.
pub fn control_reply(r: &ControlReply) -> Value {
    let n = (r.entry_count as usize).min(r.entries.len());
    let entries: Vec<Value> = r.entries[..n]
        .iter()
        .map(|e| {
            json!({
                "kind": e.kind, "alive": e.alive, "id": e.id, "pid": e.pid,
                "generation": e.generation, "restarts": e.restarts, "last_tick": e.last_tick,
            })
        })
        .collect();
    json!({
        "header": header(&r.header), "request_sequence": r.request_sequence, "kind": r.kind,
        "accepted": r.accepted, "entry_count": r.entry_count, "entries": entries,
    })
}

/// The world's health report, drops by reason name.
pub fn world_health(h: &WorldHealth) -> Value {
    json!({
        "header": header(&h.header), "tick": h.tick, "deadline_misses": h.deadline_misses,
        "drops": by_name(&h.drops),
    })
}

/// A process's refusal report, drops by reason name.
pub fn refusals(r: &Refusals) -> Value {
    json!({"header": header(&r.header), "pid": r.pid, "drops": by_name(&r.drops)})
}

/// One message as [`watch`] hands it over: JSON, its send time, its publisher.
#[derive(Debug, Clone)]
pub struct Seen {
    pub json: Value,
    /// The header's send time (`CLOCK_MONOTONIC` of the sender's host).
    pub timestamp_ns: u64,
    pub from: Sender,
}

/// Subscribes to `service` and hands every message to `on_message` until it returns
/// [`Flow::Stop`] or `deadline` passes.
pub fn watch(
    node: &SwarmNode,
    service: Service,
    deadline: Instant,
    mut on_message: impl FnMut(Seen) -> Flow,
) -> Result<(), IpcError> {
    let mut hand = |json: Value, h: &Header, from: Sender| {
        on_message(Seen {
            json,
            timestamp_ns: h.timestamp_ns,
            from,
        })
    };
    let wait = WaitStrategy::Block;
    macro_rules! fixed {
        ($t:ty, $f:expr) => {{
            let sub = node.subscriber::<$t>(service)?;
            sub.receive_until_from(deadline, wait, |v: &$t, from| hand($f(v), &v.header, from))?;
        }};
    }
    match service {
        Service::RobotState => fixed!(RobotState, robot_state),
        Service::TargetState => fixed!(TargetState, target_state),
        Service::OracleTarget => fixed!(OracleTarget, oracle_target),
        Service::Transition => fixed!(Transition, transition),
        Service::ControlRequest => fixed!(ControlRequest, control_request),
        Service::ControlReply => fixed!(ControlReply, control_reply),
        Service::WorldHealth => fixed!(WorldHealth, world_health),
        Service::Refusals => fixed!(Refusals, refusals),
        Service::WorldTick => {
            let sub = node.slice_subscriber::<RobotSlot, WorldTick>(service)?;
            sub.receive_until_from(deadline, wait, |t, slots, from| {
                hand(world_tick(t, slots), &t.header, from)
            })?;
        }
        Service::Map => {
            let sub = node.slice_subscriber::<Obstacle, MapInfo>(service)?;
            sub.receive_until_from(deadline, wait, |m, obstacles, from| {
                hand(map(m, obstacles), &m.header, from)
            })?;
        }
        Service::PolicyWeights { .. } => {
            let sub = node.slice_subscriber::<f32, PolicyWeights>(service)?;
            sub.receive_until_from(deadline, wait, |w, floats, from| {
                hand(policy_weights(w, floats), &w.header, from)
            })?;
        }
    }
    Ok(())
}

/// How many publishers `service` has now (opens a subscriber for a moment; call it only on
/// a service that exists, e.g. one [`SwarmScope::list_services`](crate::ipc::SwarmScope)
/// listed, so that counting never creates one).
pub fn publishers_of(node: &SwarmNode, service: Service) -> Result<usize, IpcError> {
    Ok(match service {
        Service::WorldTick => node
            .slice_subscriber::<RobotSlot, WorldTick>(service)?
            .publishers(),
        Service::RobotState => node.subscriber::<RobotState>(service)?.publishers(),
        Service::TargetState => node.subscriber::<TargetState>(service)?.publishers(),
        Service::OracleTarget => node.subscriber::<OracleTarget>(service)?.publishers(),
        Service::Transition => node.subscriber::<Transition>(service)?.publishers(),
        Service::ControlRequest => node.subscriber::<ControlRequest>(service)?.publishers(),
        Service::ControlReply => node.subscriber::<ControlReply>(service)?.publishers(),
        Service::WorldHealth => node.subscriber::<WorldHealth>(service)?.publishers(),
        Service::Refusals => node.subscriber::<Refusals>(service)?.publishers(),
        Service::Map => node
            .slice_subscriber::<Obstacle, MapInfo>(service)?
            .publishers(),
        Service::PolicyWeights { .. } => node
            .slice_subscriber::<f32, PolicyWeights>(service)?
            .publishers(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_is_found_by_its_name_and_an_unknown_one_lists_them() {
        for s in topics(4) {
            assert_eq!(find(&topic_name(s)), Ok(s));
        }
        assert_eq!(find("/world/tick"), Ok(Service::WorldTick));
        let e = find("world/ticks").unwrap_err();
        assert!(e.valid.contains(&"world/tick".to_string()), "{e}");
        assert!(e.to_string().contains("robot/state"), "{e}");
    }

    #[test]
    fn a_world_tick_shows_its_slots_and_a_request_hides_its_token() {
        let t = WorldTick {
            robot_count: 3,
            ..bytemuck::Zeroable::zeroed()
        };
        let mut slots = [RobotSlot::default(); 3];
        slots[1].pose = [1.5, 2.0];
        let v = world_tick(&t, &slots);
        assert_eq!(v["slots"].as_array().map(Vec::len), Some(3));
        assert_eq!(v["slots"][1]["pose"], json!([1.5, 2.0]));
        let r = ControlRequest {
            token: [7, 9],
            ..bytemuck::Zeroable::zeroed()
        };
        assert_eq!(control_request(&r)["token"], "(not shown)");
    }
}
