//! `swarm-launch --foxglove`: a WebSocket client speaking the Foxglove WebSocket protocol
//! connects to a running hunt, reads the advertised channels, subscribes to `/scene` and
//! decodes what arrives by the advertised schema (a protobuf `FileDescriptorSet`); the hunt
//! ends normally and leaves nothing of the swarm behind. A port in use is a clear bad-input
//! error.
//!
//! The protocol's subprotocol names: the `foxglove` crate's server speaks it as
//! `foxglove.sdk.v1` (the messages of `foxglove.websocket.v1` under the SDK's name) and refuses
//! a client that offers only the old name; the client here offers both, old name first, as
//! current Foxglove and Lichtblick clients do, and checks which one was agreed.

mod common;

use base64::Engine;
use prost::Message;
use serde_json::{Value, json};
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message as Ws, WebSocket};

/// A port free a moment ago on the loopback.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Both names of the Foxglove WebSocket protocol (v1, schemas inline in `advertise`).
const OFFERED: &str = "foxglove.websocket.v1, foxglove.sdk.v1";
/// The one the server agrees to.
const AGREED: &str = "foxglove.sdk.v1";

/// A WebSocket handshake on `tcp` offering `subprotocols` (the error as text).
fn handshake(
    tcp: TcpStream,
    port: u16,
    subprotocols: &str,
) -> Result<
    (
        WebSocket<TcpStream>,
        tungstenite::handshake::client::Response,
    ),
    String,
> {
    let mut req = format!("ws://127.0.0.1:{port}/")
        .into_client_request()
        .unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", subprotocols.parse().unwrap());
    tungstenite::client::client(req, tcp).map_err(|e| e.to_string())
}

/// Connect (retrying while the launcher starts) with the Foxglove subprotocols; checks the
/// server agreed to the protocol.
fn connect(port: u16, within: Duration) -> WebSocket<TcpStream> {
    let start = Instant::now();
    loop {
        match TcpStream::connect(("127.0.0.1", port)) {
            Ok(tcp) => {
                tcp.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
                let (ws, resp) = handshake(tcp, port, OFFERED).expect("handshake");
                assert_eq!(
                    resp.headers()
                        .get("sec-websocket-protocol")
                        .map(|v| v.to_str().unwrap()),
                    Some(AGREED)
                );
                return ws;
            }
            Err(e) if start.elapsed() > within => panic!("no server on {port}: {e}"),
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// The next text frame as JSON.
fn next_json(ws: &mut WebSocket<TcpStream>) -> Value {
    loop {
        match ws.read().expect("read") {
            Ws::Text(t) => return serde_json::from_str(&t).expect("JSON"),
            Ws::Binary(_) | Ws::Ping(_) | Ws::Pong(_) | Ws::Frame(_) => {}
            Ws::Close(c) => panic!("closed: {c:?}"),
        }
    }
}

/// A message-data frame: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
fn message_data(frame: &[u8]) -> Option<(u32, u64, &[u8])> {
    (frame.len() >= 13 && frame[0] == 1).then(|| {
        (
            u32::from_le_bytes(frame[1..5].try_into().unwrap()),
            u64::from_le_bytes(frame[5..13].try_into().unwrap()),
            &frame[13..],
        )
    })
}

#[test]
fn a_foxglove_client_subscribes_to_the_scene_and_decodes_it_by_its_schema() {
    let id = common::unique_id("foxglove-live");
    let port = free_port();
    let dir = tempfile::tempdir().unwrap();
    // 40 iterations of 10 ticks, no capture, paced: 4 s of hunt to connect in.
    let config = dir.path().join("hunt.toml");
    std::fs::write(
        &config,
        "[world]\nmax_iterations = 40\n[capture]\nradius = 0.001\n",
    )
    .unwrap();
    let addr = format!("127.0.0.1:{port}");
    let child = common::spawn(
        "swarm-launch",
        &[
            "--hunters",
            "4",
            "--seed",
            "3",
            "--config",
            config.to_str().unwrap(),
            "--rate",
            "100",
            "--json",
            "--quiet",
            "--swarm-id",
            &id,
            "--foxglove",
            &addr,
        ],
    );
    let mut ws = connect(port, Duration::from_secs(60));
    // Only the old name: refused (see the module doc).
    let old = handshake(
        TcpStream::connect(("127.0.0.1", port)).unwrap(),
        port,
        "foxglove.websocket.v1",
    );
    assert!(old.is_err(), "the old name alone was accepted");

    // serverInfo, then the channels.
    let info = next_json(&mut ws);
    assert_eq!(info["op"], "serverInfo", "{info}");
    let advertise = next_json(&mut ws);
    assert_eq!(advertise["op"], "advertise", "{advertise}");
    let channels = advertise["channels"].as_array().unwrap();
    let topics: Vec<&str> = channels
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    for t in [
        "/scene",
        "/hfc/world_tick",
        "/hfc/robot_state",
        "/hfc/target",
    ] {
        assert!(topics.contains(&t), "{t} advertised: {topics:?}");
    }
    let scene = channels.iter().find(|c| c["topic"] == "/scene").unwrap();
    assert_eq!(scene["encoding"], "protobuf");
    assert_eq!(scene["schemaName"], "foxglove.SceneUpdate");
    assert_eq!(scene["schemaEncoding"], "protobuf");

    // The advertised schema is a FileDescriptorSet defining foxglove.SceneUpdate, whose
    // `entities` field (2) holds foxglove.SceneEntity.
    let schema = base64::engine::general_purpose::STANDARD
        .decode(scene["schema"].as_str().unwrap())
        .expect("base64 schema");
    let set = prost_types::FileDescriptorSet::decode(&schema[..]).expect("FileDescriptorSet");
    let file = set
        .file
        .iter()
        .find(|f| {
            f.package() == "foxglove" && f.message_type.iter().any(|m| m.name() == "SceneUpdate")
        })
        .expect("a foxglove file with SceneUpdate");
    let update = file
        .message_type
        .iter()
        .find(|m| m.name() == "SceneUpdate")
        .unwrap();
    let entities = update
        .field
        .iter()
        .find(|f| f.name() == "entities")
        .unwrap();
    assert_eq!(
        (entities.number(), entities.type_name()),
        (2, ".foxglove.SceneEntity")
    );
    // The project's prost types are this very schema (decoded by the same declaration).
    assert_eq!(
        set,
        prost_types::FileDescriptorSet::decode(
            &hfc_record::proto::descriptor_set(&hfc_record::proto::SCENE_FILE)[..]
        )
        .unwrap()
    );

    let sub = 7u32;
    ws.send(Ws::text(
        json!({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": scene["id"]}]})
            .to_string(),
    ))
    .unwrap();

    // The map (sent on subscribe) and the hunt's ticks arrive, by the schema's message.
    let (mut saw_map, mut hunts, mut last_time) = (false, 0, 0u64);
    let deadline = Instant::now() + Duration::from_secs(30);
    while (!saw_map || hunts < 5) && Instant::now() < deadline {
        let Ws::Binary(frame) = ws.read().expect("read") else {
            continue;
        };
        let Some((s, time, payload)) = message_data(&frame) else {
            continue;
        };
        assert_eq!(s, sub, "the subscription's id");
        let update =
            hfc_record::foxglove::SceneUpdate::decode(payload).expect("a foxglove.SceneUpdate");
        assert!(!update.entities.is_empty(), "an update with entities");
        for e in &update.entities {
            assert_eq!(e.frame_id, "world");
            match e.id.as_str() {
                "map" => {
                    saw_map = true;
                    assert!(!e.cubes.is_empty(), "the floor");
                }
                "hunt" => {
                    hunts += 1;
                    // 4 robots, at most 4 desired positions, the target.
                    assert!((5..=9).contains(&e.spheres.len()), "{}", e.spheres.len());
                    // Simulated time, increasing.
                    assert!(time >= last_time, "{time} after {last_time}");
                    last_time = time;
                }
                other => panic!("unexpected entity {other}"),
            }
        }
    }
    assert!(saw_map, "the map entity arrived");
    assert!(hunts >= 5, "{hunts} hunt updates");
    drop(ws);

    let (summary, stderr) = common::finish_launch(child, &id, Duration::from_secs(120));
    assert_eq!(summary["finished"], true, "{summary}; {stderr}");
    assert_eq!(summary["ticks"], 400, "{summary}");
    assert!(
        stderr.contains(&format!("Foxglove live on ws://{addr}")),
        "{stderr}"
    );
    assert!(
        common::leftovers(&id).is_empty(),
        "{:?}",
        common::leftovers(&id)
    );
}

#[test]
fn a_port_in_use_is_bad_input_naming_the_address() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let id = common::unique_id("foxglove-port");
    let out = common::run(
        "swarm-launch",
        &["--hunters", "4", "--swarm-id", &id, "--foxglove", &addr],
        Duration::from_secs(60),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(&addr), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(common::leftovers(&id).is_empty());
}

/// The unpaced 4-hunter hunt of the measurement (capture off: every run the same length).
fn unpaced_config(dir: &std::path::Path, iterations: u32) -> std::path::PathBuf {
    let config = dir.join("unpaced.toml");
    std::fs::write(
        &config,
        format!("[world]\nmax_iterations = {iterations}\n[capture]\nradius = 0.001\n"),
    )
    .unwrap();
    config
}

/// One unpaced launch (with `--foxglove ADDR` if given): its JSON summary.
fn unpaced_launch(config: &std::path::Path, foxglove: Option<&str>) -> Value {
    let id = common::unique_id("foxglove-bench");
    let mut args = vec![
        "--hunters",
        "4",
        "--config",
        config.to_str().unwrap(),
        "--json",
        "--quiet",
        "--swarm-id",
        &id,
    ];
    if let Some(a) = foxglove {
        args.extend(["--foxglove", a]);
    }
    let child = common::spawn("swarm-launch", &args);
    common::finish_launch(child, &id, Duration::from_secs(300)).0
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The figures of BENCHMARKS.md § "Live in Foxglove", in one invocation:
/// `cargo test --release -p swarm-cli --test foxglove_live -- --ignored --nocapture`.
/// Unpaced hunts (4 hunters, 2000 iterations = 20000 ticks, capture off) alternate without
/// and with `--foxglove` and no client, 7 runs each: median ticks/s and their ratio. Then the
/// same hunt with one client subscribed to `/scene`: its messages per second (over the hunt,
/// from the first message to the last) and the hunt's ticks/s meanwhile, 3 runs (medians).
#[test]
#[ignore = "a measurement (about a minute and a half); run it by name"]
fn measure_the_live_servers_cost_and_rate() {
    let dir = tempfile::tempdir().unwrap();
    let config = unpaced_config(dir.path(), 2000);
    let (mut without, mut idle) = (Vec::new(), Vec::new());
    for _ in 0..7 {
        without.push(
            unpaced_launch(&config, None)["ticks_per_s"]
                .as_f64()
                .unwrap(),
        );
        let addr = format!("127.0.0.1:{}", free_port());
        idle.push(
            unpaced_launch(&config, Some(&addr))["ticks_per_s"]
                .as_f64()
                .unwrap(),
        );
    }
    let (mut rates, mut watched) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        let port = free_port();
        let id = common::unique_id("foxglove-rate");
        let addr = format!("127.0.0.1:{port}");
        let child = common::spawn(
            "swarm-launch",
            &[
                "--hunters",
                "4",
                "--config",
                config.to_str().unwrap(),
                "--json",
                "--quiet",
                "--swarm-id",
                &id,
                "--foxglove",
                &addr,
            ],
        );
        let mut ws = connect(port, Duration::from_secs(60));
        let _info = next_json(&mut ws);
        let advertise = next_json(&mut ws);
        let scene = advertise["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["topic"] == "/scene")
            .unwrap()
            .clone();
        ws.send(Ws::text(
            json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": scene["id"]}]})
                .to_string(),
        ))
        .unwrap();
        let (mut first, mut last, mut n) = (None, Instant::now(), 0u64);
        // Until the server closes the connection at the end of the hunt.
        while let Ok(m) = ws.read() {
            if let Ws::Binary(frame) = m
                && message_data(&frame).is_some()
            {
                let now = Instant::now();
                first.get_or_insert(now);
                last = now;
                n += 1;
            }
        }
        let summary = common::finish_launch(child, &id, Duration::from_secs(300)).0;
        let span = first.map_or(0.0, |f| (last - f).as_secs_f64());
        rates.push(if span > 0.0 {
            (n - 1) as f64 / span
        } else {
            0.0
        });
        watched.push(summary["ticks_per_s"].as_f64().unwrap());
    }
    let (w, i) = (median(&mut without.clone()), median(&mut idle.clone()));
    println!(
        "{}",
        json!({
            "ticks_per_s_without": w, "runs_without": without,
            "ticks_per_s_foxglove_no_client": i, "runs_foxglove_no_client": idle,
            "ratio_no_client_over_without": i / w,
            "scene_messages_per_s_one_client": median(&mut rates.clone()), "runs_scene_rate": rates,
            "ticks_per_s_one_client": median(&mut watched.clone()), "runs_one_client": watched,
        })
    );
}
