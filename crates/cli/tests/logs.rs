//! The processes' logs (`hfc_runtime::logging`): with `RUST_LOG=info` and `--log-format json`
//! every process of a launch logs its start and stop, the launcher its restarts and the world
//! its lost and rejoined robots, each line a JSON object carrying the process's swarm id, role,
//! pid and generation; without `RUST_LOG` a launch prints what it printed before there were
//! logs (nothing, for a clean `--quiet --json` hunt); Zenoh's own log reaches the bridge's
//! stderr when `RUST_LOG` asks for it.

mod common;

use common::*;
use serde_json::Value;
use std::process::{Command, Stdio};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);

/// A launch of swarm `id` with `args` after the common ones, `RUST_LOG` set to `rust_log` or
/// removed (and iceoryx2's own level variable removed: the defaults are under test).
fn launch(id: &str, args: &[&str], rust_log: Option<&str>) -> std::process::Child {
    let mut cmd = command("swarm-launch");
    cmd.args(["--swarm-id", id, "--hunters", "4", "--json", "--quiet"])
        .args(args)
        .env_remove("IOX2_LOG_LEVEL")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    match rust_log {
        Some(filter) => cmd.env("RUST_LOG", filter),
        None => cmd.env_remove("RUST_LOG"),
    };
    cmd.spawn().expect("spawn")
}

/// The JSON log lines of `stderr`; every line that looks like one must parse.
fn json_lines(stderr: &str) -> Vec<Value> {
    stderr
        .lines()
        .filter(|l| l.trim_start().starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON line {l:?}: {e}")))
        .collect()
}

fn message(e: &Value) -> &str {
    e["fields"]["message"].as_str().unwrap_or("")
}

/// The events `message` of the process with `role`, after checking that each carries the
/// process's fields: this swarm's id, a pid, a generation.
fn events<'a>(log: &'a [Value], id: &str, role: &str, msg: &str) -> Vec<&'a Value> {
    let found: Vec<&Value> = log
        .iter()
        .filter(|e| e["span"]["role"] == role && message(e) == msg)
        .collect();
    for e in &found {
        assert_eq!(e["span"]["name"], "process", "{e}");
        assert_eq!(e["span"]["swarm_id"], id, "{e}");
        assert!(e["span"]["pid"].as_u64().is_some_and(|p| p > 0), "{e}");
        assert!(e["span"]["generation"].as_u64().is_some(), "{e}");
    }
    found
}

fn generations(events: &[&Value]) -> Vec<u64> {
    let mut g: Vec<u64> = events
        .iter()
        .filter_map(|e| e["span"]["generation"].as_u64())
        .collect();
    g.sort_unstable();
    g
}

#[test]
fn json_logs_tell_each_start_stop_restart_loss_and_rejoin() {
    let id = unique_id("logsjson");
    // A restarted robot comes back after 500 ms, long after the world has marked it lost
    // (3 missed 50 ms deadlines).
    let (_dir, cfg) = config_file("[swarm]\nbackoff_initial_ms = 500\n");
    let args = [
        "--seed",
        "0",
        "--rate",
        "50",
        "--log-format",
        "json",
        "--config",
        cfg.as_str(),
    ];
    let child = launch(&id, &args, Some("info"));
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(20)
    ));
    let victim = entry(&status(&id), "robot", 1)["pid"]
        .as_i64()
        .expect("pid");
    signal(victim, libc::SIGKILL);
    let (v, stderr) = finish_launch(child, &id, LONG);
    assert_eq!(v["restarts"][1], 1, "{v}");
    assert_eq!(v["finished"], true, "{v}");
    let log = json_lines(&stderr);

    for role in ["launcher", "world"] {
        for msg in ["started", "stopped"] {
            let e = events(&log, &id, role, msg);
            assert_eq!(generations(&e), [0], "{role} {msg}: {stderr}");
        }
    }
    for k in [0, 2, 3] {
        let role = format!("robot-{k}");
        assert_eq!(
            generations(&events(&log, &id, &role, "started")),
            [0],
            "{stderr}"
        );
        assert_eq!(
            generations(&events(&log, &id, &role, "stopped")),
            [0],
            "{stderr}"
        );
    }
    // The killed robot: generation 0 started (with the pid that was killed) and never
    // stopped; generation 1 started and stopped.
    let started = events(&log, &id, "robot-1", "started");
    assert_eq!(generations(&started), [0, 1], "{stderr}");
    assert!(
        started
            .iter()
            .any(|e| e["span"]["generation"] == 0 && e["span"]["pid"] == victim),
        "{stderr}"
    );
    assert_eq!(
        generations(&events(&log, &id, "robot-1", "stopped")),
        [1],
        "{stderr}"
    );

    // The launcher saw it die and restarted it as generation 1 after the backoff.
    let launcher = |msg: &str| -> Vec<&Value> {
        events(&log, &id, "launcher", msg)
            .into_iter()
            .filter(|e| e["fields"]["child"] == "robot-1")
            .collect()
    };
    assert!(
        launcher("child exited")
            .iter()
            .any(|e| e["fields"]["child_pid"] == victim && e["fields"]["killed"] == true),
        "{stderr}"
    );
    let restarts = launcher("restarting child");
    assert_eq!(restarts.len(), 1, "{stderr}");
    assert_eq!(restarts[0]["fields"]["generation"], 1, "{stderr}");
    assert_eq!(restarts[0]["fields"]["backoff_ms"], 500, "{stderr}");
    assert_eq!(launcher("child started").len(), 2, "{stderr}");

    // The world marked it lost, then took its successor in.
    let world = |msg: &str| -> Vec<&Value> {
        events(&log, &id, "world", msg)
            .into_iter()
            .filter(|e| e["fields"]["robot"] == 1)
            .collect()
    };
    let lost = world("robot lost");
    let rejoined = world("robot rejoined");
    assert_eq!(lost.len(), 1, "{stderr}");
    assert_eq!(lost[0]["fields"]["robot_generation"], 0, "{stderr}");
    assert_eq!(rejoined.len(), 1, "{stderr}");
    assert_eq!(rejoined[0]["fields"]["robot_generation"], 1, "{stderr}");
    assert!(
        lost[0]["fields"]["tick"].as_u64() < rejoined[0]["fields"]["tick"].as_u64(),
        "{stderr}"
    );
    // Nobody else was lost.
    assert!(
        log.iter()
            .filter(|e| message(e) == "robot lost")
            .all(|e| e["fields"]["robot"] == 1),
        "{stderr}"
    );
}

#[test]
fn without_rust_log_a_clean_hunt_prints_no_log_line() {
    for format in ["text", "json"] {
        let id = unique_id("logsquiet");
        let child = launch(&id, &["--seed", "0", "--log-format", format], None);
        let (v, stderr) = finish_launch(child, &id, LONG);
        assert_eq!(v["finished"], true, "{v}");
        assert_eq!(stderr, "", "--log-format {format} without RUST_LOG");
    }
    // The same hunt with RUST_LOG does log, in text by default: the check above can fail.
    let id = unique_id("logstext");
    let child = launch(&id, &["--seed", "0"], Some("info"));
    let (_, stderr) = finish_launch(child, &id, LONG);
    assert!(
        stderr
            .lines()
            .any(|l| l.contains("INFO") && l.contains("role=world") && l.contains("started")),
        "{stderr}"
    );
    assert!(json_lines(&stderr).is_empty(), "{stderr}");
}

#[test]
fn zenoh_logs_reach_the_bridge_stderr_when_rust_log_asks() {
    let run = |rust_log: Option<&str>| -> String {
        let id = unique_id("logszenoh");
        let port = 20_000 + std::process::id() % 20_000;
        let mut cmd = Command::new(SWARM);
        std::os::unix::process::CommandExt::arg0(&mut cmd, "swarm-bridge");
        cmd.args(["--swarm-id", id.as_str(), "--host", "world"])
            .arg("--listen")
            .arg(format!("tcp/127.0.0.1:{port}"))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        match rust_log {
            Some(filter) => cmd.env("RUST_LOG", filter),
            None => cmd.env_remove("RUST_LOG"),
        };
        let child = cmd.spawn().expect("spawn");
        std::thread::sleep(Duration::from_millis(1500));
        signal(child.id() as i64, libc::SIGTERM);
        let out = wait_output(child, LONG);
        assert!(
            leftovers(&id).is_empty(),
            "left behind: {:?}",
            leftovers(&id)
        );
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let debug = run(Some("zenoh=debug"));
    assert!(
        debug
            .lines()
            .any(|l| l.contains("DEBUG") && l.contains("zenoh")),
        "{debug}"
    );
    assert_eq!(run(None), "", "Zenoh stays silent by default");
}
