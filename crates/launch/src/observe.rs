//! `swarm-ctl list | echo TOPIC | hz TOPIC`: a running swarm's topics from the outside, like
//! `ros2 topic list | echo | hz`. These subscribe to the swarm's services directly (the
//! launcher is not asked) and never publish, so watching cannot change a hunt.
//!
//! - `list`: every topic of the swarm that exists, with its payload type (iceoryx2's type
//!   name, as `iox2 service details` shows it), its publishers and the nodes attached.
//! - `echo`: every message as one JSON line ([`hfc_runtime::topics`]), with the publishing
//!   process's pid.
//! - `hz`: once a second, messages per second and the latency from the header's send time to
//!   arrival (p50 / max, same host only: `CLOCK_MONOTONIC`).

use std::time::{Duration, Instant};

use anyhow::Result;
use hfc_runtime::ipc::{Flow, IpcError, SwarmNode, SwarmScope, monotonic_ns};
use hfc_runtime::topics::{self, find, publishers_of, topic_name, watch};
use serde_json::json;
use shm_layout::MAX_ROBOTS;

/// The observer's node, `ctl-<pid>` like every `swarm-ctl` (the launcher does not count it
/// as a process of the swarm).
fn node(scope: &SwarmScope) -> Result<SwarmNode> {
    Ok(SwarmNode::create(
        scope,
        &format!("ctl-{}", std::process::id()),
    )?)
}

/// `list`: prints one line (or, with `json`, one JSON object) per existing topic.
pub fn list(scope: &SwarmScope, json_out: bool) -> Result<u8> {
    let services = scope.list_services()?;
    let node = node(scope)?;
    let mut rows = Vec::new();
    for service in topics::topics(MAX_ROBOTS) {
        let name = scope.service_name(service)?;
        let Some(info) = services
            .iter()
            .find(|s| s.name == name && s.payload_type.is_some())
        else {
            continue;
        };
        let header = info.user_header_type.clone().unwrap_or_default();
        let payload = info.payload_type.clone().unwrap_or_default();
        // A slice service's type is its user header's, the payload being its elements.
        let typ = if header == "()" {
            payload
        } else {
            format!("{header} + [{payload}]")
        };
        rows.push(json!({
            "topic": topic_name(service),
            "type": typ,
            "publishers": publishers_of(&node, service)?,
            "nodes": info.nodes,
        }));
    }
    if json_out {
        println!("{}", json!({ "topics": rows }));
    } else if rows.is_empty() {
        println!("no topics: no swarm {:?} runs here", scope.swarm_id());
    } else {
        println!(
            "{:<32} {:<40} {:>10} {:>6}",
            "topic", "type", "publishers", "nodes"
        );
        for r in &rows {
            println!(
                "{:<32} {:<40} {:>10} {:>6}",
                r["topic"].as_str().unwrap_or_default(),
                r["type"].as_str().unwrap_or_default(),
                r["publishers"],
                r["nodes"]
            );
        }
    }
    Ok(0)
}

/// `echo`: JSON lines of `topic` until `count` messages or `seconds` passed (0: forever).
pub fn echo(scope: &SwarmScope, topic: &str, count: Option<u64>, seconds: u64) -> Result<u8> {
    let Some(service) = topic_or_say(topic) else {
        return Ok(hfc_runtime::cli::EXIT_BAD_INPUT as u8);
    };
    let node = node(scope)?;
    let deadline = deadline_after(seconds);
    let mut printed = 0u64;
    let watched = watch(&node, service, deadline, |seen| {
        let line = json!({ "pid": seen.from.pid, "message": seen.json });
        println!("{line}");
        printed += 1;
        if count.is_some_and(|c| printed >= c) || node.termination_requested() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    });
    until_interrupted(watched)?;
    Ok(0)
}

/// Ctrl-C (SIGINT, SIGTERM) ends a watch normally: the node is dropped on the way out.
fn until_interrupted(watched: Result<(), IpcError>) -> Result<()> {
    match watched {
        Ok(()) | Err(IpcError::Interrupted { .. }) => Ok(()),
        Err(e) => Err(e.into()),
    }
}

/// `hz`: a line per second with the rate and latency of `topic`, for `seconds` (0: forever).
pub fn hz(scope: &SwarmScope, topic: &str, seconds: u64, json_out: bool) -> Result<u8> {
    let Some(service) = topic_or_say(topic) else {
        return Ok(hfc_runtime::cli::EXIT_BAD_INPUT as u8);
    };
    let node = node(scope)?;
    let end = deadline_after(seconds);
    loop {
        let window_start = Instant::now();
        let until = (window_start + Duration::from_secs(1)).min(end);
        let mut latencies_us: Vec<f64> = Vec::new();
        let watched = watch(&node, service, until, |seen| {
            let now = monotonic_ns();
            latencies_us.push(now.saturating_sub(seen.timestamp_ns) as f64 / 1e3);
            Flow::Continue
        });
        let interrupted = matches!(watched, Err(IpcError::Interrupted { .. }));
        until_interrupted(watched)?;
        let elapsed = window_start.elapsed().as_secs_f64().max(1e-9);
        latencies_us.sort_by(f64::total_cmp);
        let rate = latencies_us.len() as f64 / elapsed;
        let p50 = latencies_us.get(latencies_us.len() / 2).copied();
        let max = latencies_us.last().copied();
        if json_out {
            println!(
                "{}",
                json!({"topic": topic_name(service), "messages": latencies_us.len(),
                       "per_s": rate, "latency_p50_us": p50, "latency_max_us": max})
            );
        } else {
            match (p50, max) {
                (Some(p50), Some(max)) => println!(
                    "{}: {rate:.1} msg/s, latency p50 {p50:.1} µs, max {max:.1} µs",
                    topic_name(service)
                ),
                _ => println!("{}: no messages", topic_name(service)),
            }
        }
        if interrupted || Instant::now() >= end || node.termination_requested() {
            return Ok(0);
        }
    }
}

/// The service `topic` names, or `None` after saying which topics there are.
fn topic_or_say(topic: &str) -> Option<shm_layout::Service> {
    find(topic).map_err(|e| eprintln!("swarm-ctl: {e}")).ok()
}

/// `seconds` from now, or (0) far enough to be forever.
fn deadline_after(seconds: u64) -> Instant {
    let secs = if seconds == 0 {
        100 * 365 * 86_400
    } else {
        seconds
    };
    Instant::now() + Duration::from_secs(secs)
}
