//! `swarm-ctl list | echo | hz` against a real paced swarm: the topics are listed with their
//! iceoryx2 type names and publishers, messages come out as decodable JSON lines, the rate is
//! the pace's, an unknown topic is exit 2 naming the valid ones, and watching leaves nothing
//! behind in shared memory. iceoryx2's own listings with its default config (what `iox2
//! service list` and `iox2 node list` use) show the swarm's services and nodes.

mod common;

use common::*;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(180);

fn ctl(id: &str, args: &[&str]) -> std::process::Output {
    let mut a = vec!["--swarm-id", id];
    a.extend_from_slice(args);
    run("swarm-ctl", &a, LONG)
}

/// The services (name, payload type) and node names of swarm `id`, listed through
/// iceoryx2's own API with `Config::default()` — what `iox2 service list` / `node list` use.
fn iceoryx2_default_listing(id: &str) -> (Vec<(String, Option<String>)>, Vec<String>) {
    use iceoryx2::node::NodeView as _;
    use iceoryx2::prelude::*;
    use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;
    let config = iceoryx2::config::Config::default();
    let mine = format!("hfc/{id}/");
    let mut services = Vec::new();
    ipc::Service::list(&config, |s| {
        let name = s.static_details.name().as_str().to_string();
        if name.starts_with(&mine) {
            let ty = match s.static_details.messaging_pattern() {
                MessagingPattern::PublishSubscribe(c) => {
                    Some(c.message_type_details().payload.type_name().to_string())
                }
                _ => None,
            };
            services.push((name, ty));
        }
        CallbackProgression::Continue
    })
    .expect("iceoryx2 service list");
    let mut nodes = Vec::new();
    Node::<ipc::Service>::list(&config, |n| {
        if let NodeState::Alive(v) = &n
            && let Some(d) = v.details()
            && d.name().as_str().starts_with(&mine)
        {
            nodes.push(d.name().as_str().to_string());
        }
        CallbackProgression::Continue
    })
    .expect("iceoryx2 node list");
    (services, nodes)
}

#[test]
fn a_running_swarm_is_listed_echoed_and_timed_from_outside() {
    let id = unique_id("observe");
    // 20 ticks/s: the hunt (about 200 ticks) outlasts the looking.
    let child = spawn(
        "swarm-launch",
        &["--swarm-id", &id, "--json", "--quiet", "--rate", "20"],
    );
    assert!(
        wait_until(LONG, || entry(&status(&id), "world", 0)["last_tick"]
            .as_u64()
            > Some(2)),
        "the hunt runs"
    );

    // What iceoryx2's own tools see, with iceoryx2's default config and no config file.
    let (services, nodes) = iceoryx2_default_listing(&id);
    let v = shm_layout::LAYOUT_VERSION;
    for (name, ty) in [
        ("world/tick", "hfc.RobotSlot"),
        ("robot/state", "hfc.RobotState"),
        ("world/map", "hfc.Obstacle"),
    ] {
        let name = format!("hfc/{id}/v{v}/{name}");
        let ty = format!("{ty}.v{v}");
        assert!(
            services.contains(&(name.clone(), Some(ty.clone()))),
            "{name} of {ty} not in {services:?}"
        );
    }
    for role in [
        "launcher", "world", "robot-0", "robot-1", "robot-2", "robot-3",
    ] {
        let name = format!("hfc/{id}/{role}");
        assert!(nodes.contains(&name), "{name} not in {nodes:?}");
    }

    let list = json_of(&ctl(&id, &["list", "--json"]));
    let topic = |name: &str| {
        list["topics"]
            .as_array()
            .and_then(|t| t.iter().find(|t| t["topic"] == name).cloned())
            .unwrap_or_else(|| panic!("no {name} in {list}"))
    };
    assert_eq!(
        topic("world/tick")["type"],
        format!("hfc.WorldTick.v{v} + [hfc.RobotSlot.v{v}]"),
        "{list}"
    );
    assert_eq!(topic("world/tick")["publishers"], 1, "{list}");
    assert_eq!(topic("robot/state")["publishers"], 4, "{list}");
    assert_eq!(
        topic("world/map")["type"],
        format!("hfc.MapInfo.v{v} + [hfc.Obstacle.v{v}]"),
        "{list}"
    );

    let ticks = json_lines(&ctl(&id, &["echo", "/world/tick", "--count", "3"]));
    assert_eq!(ticks.len(), 3);
    let numbers: Vec<u64> = ticks
        .iter()
        .map(|t| t["message"]["tick"].as_u64().expect("tick"))
        .collect();
    assert!(numbers.windows(2).all(|w| w[0] < w[1]), "{numbers:?}");
    for t in &ticks {
        assert_eq!(t["message"]["robot_count"], 4, "{t}");
        assert_eq!(
            t["message"]["slots"].as_array().map(Vec::len),
            Some(4),
            "{t}"
        );
        assert!(t["pid"].as_u64() > Some(0), "{t}");
    }
    let map = json_lines(&ctl(&id, &["echo", "world/map", "--count", "1"]));
    let m = &map[0]["message"];
    assert_eq!(
        m["obstacles"].as_array().map(Vec::len),
        m["obstacle_count"].as_u64().map(|n| n as usize),
        "{m}"
    );

    // Four robots, one state each per tick, at 20 ticks/s.
    let hz = json_lines(&ctl(
        &id,
        &["hz", "robot/state", "--seconds", "2", "--json"],
    ));
    let rate = hz.last().and_then(|h| h["per_s"].as_f64()).expect("rate");
    assert!((40.0..=120.0).contains(&rate), "{hz:?}");

    let unknown = ctl(&id, &["echo", "world/ticks"]);
    assert_eq!(unknown.status.code(), Some(2));
    let why = String::from_utf8_lossy(&unknown.stderr);
    assert!(
        why.contains("unknown topic") && why.contains("world/tick,"),
        "{why}"
    );

    assert_eq!(ctl(&id, &["stop"]).status.code(), Some(0));
    // Watching changed nothing: no process was restarted or lost.
    let (v, _) = finish_launch(child, &id, LONG);
    assert_eq!(v["restarts"], serde_json::json!([0, 0, 0, 0]), "{v}");
    assert_eq!(v["deadline_misses"], 0, "{v}");
}
