//! Robots and observers in Python over the same iceoryx2 bus: `examples/python/robot.py` and
//! `observer.py`, run with iceoryx2's official Python package (pinned, in a virtual
//! environment under `target/`) and the generated ctypes layouts, against a real
//! `swarm-launch --external 3`. The Python robot's states are admitted (its slot moves, the
//! hunt ends, nothing is refused), the observer prints the hunt to its final tick, and nothing
//! of the swarm is left; a Python robot that publishes garbage is dropped and counted like a
//! Rust one. A Rust robot started by hand for an external slot with another `--seed` refuses
//! to join with exit 2 naming the flag.

mod common;

use common::*;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(180);

fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/python")
}

fn python() -> PathBuf {
    python::venv("iceoryx2", &examples().join("requirements.txt"))
}

/// `script args…` in the environment (made before any swarm starts, so that a first
/// `pip install` does not eat into the world's start-up allowance).
fn python_example(python: &PathBuf, script: &str, args: &[&str]) -> Child {
    Command::new(python)
        .arg(examples().join(script))
        // Started together with the launcher: the swarm's services may take a while to
        // appear on a loaded machine (a later `--join-wait` in `args` wins).
        .args(["--join-wait", "120"])
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn python")
}

fn launch_with_external(id: &str, extra: &[&str]) -> Child {
    let mut args = vec![
        "--swarm-id",
        id,
        "--hunters",
        "4",
        "--external",
        "3",
        "--json",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    spawn("swarm-launch", &args)
}

#[test]
fn a_python_robot_takes_its_slot_and_a_python_observer_sees_the_hunt() {
    let py = python();
    let id = unique_id("pyrobot");
    // The Python processes start first: they wait for the swarm to appear, and a waiting
    // external robot does not make the swarm id look taken to the launcher.
    let observer = python_example(
        &py,
        "observer.py",
        &["--swarm-id", &id, "--json", "--targets"],
    );
    let robot = python_example(&py, "robot.py", &["--swarm-id", &id, "--id", "3", "--json"]);
    std::thread::sleep(Duration::from_millis(300));
    let launcher = launch_with_external(&id, &["--seed", "0"]);
    let _guard = StopOnPanic::new(&launcher);
    let r = json_lines(&wait_output(robot, LONG));
    let o = json_lines(&wait_output(observer, LONG));
    let (v, _) = finish_launch(launcher, &id, LONG);

    assert_eq!(v["finished"], true, "{v}");
    // Every state the Python robot sent after registering was applied: nothing refused, and
    // its slot moved as far as the others.
    assert_eq!(v["drops"], serde_json::json!({}), "{v}");
    assert_eq!(v["deadline_misses"], 0, "{v}");
    let moved = v["path_length"][3].as_f64().expect("path length");
    assert!(moved > 1.0, "robot 3 did not move: {v}");
    let summary = &r[0];
    assert_eq!(summary["robot"], 3);
    let acted = summary["acted"].as_u64().expect("acted");
    let ticks = v["ticks"].as_u64().expect("ticks");
    assert!(
        acted + 2 >= ticks && acted > 10,
        "{summary} of {ticks} ticks"
    );

    let last = o.last().expect("the observer printed ticks");
    assert_eq!(last["done"], true, "{last}");
    assert_eq!(last["tick"].as_u64(), Some(ticks), "{last} vs {v}");
    assert_eq!(last["robots"].as_array().map(Vec::len), Some(4));
    // `--targets`: the world's target message, one target here, in focus.
    assert_eq!(last["targets"].as_array().map(Vec::len), Some(1), "{last}");
    assert_eq!(last["focus"], 0, "{last}");
}

#[test]
fn a_python_robot_publishing_garbage_is_dropped_and_counted_like_a_rust_one() {
    let py = python();
    let id = unique_id("pygarbage");
    let launcher = launch_with_external(&id, &["--seed", "1"]);
    let _guard = StopOnPanic::new(&launcher);
    let robot = python_example(
        &py,
        "robot.py",
        &["--swarm-id", &id, "--id", "3", "--json", "--garbage"],
    );
    let r = json_lines(&wait_output(robot, LONG));
    let (v, _) = finish_launch(launcher, &id, LONG);
    assert_eq!(v["finished"], true, "{v}");
    let nan = v["drops"]["NonFinite"].as_u64().unwrap_or(0);
    assert!(nan > 0, "NaN velocities counted: {v}");
    assert_eq!(
        nan,
        r[0]["acted"].as_u64().expect("acted"),
        "{v} vs {}",
        r[0]
    );
    assert_eq!(v["path_length"][3].as_f64(), Some(0.0), "{v}");
}

#[test]
fn a_robot_for_an_external_slot_with_another_seed_refuses_with_exit_2() {
    let id = unique_id("extseed");
    // Paced, so that the world is still there when the refusal comes; a short join allowance
    // and a late start, so that the robot joins a hunt that no longer waits for it (the world
    // must still hand it the map).
    let launcher = launch_with_external(
        &id,
        &["--seed", "0", "--rate", "20", "--join-timeout-ms", "200"],
    );
    let _guard = StopOnPanic::new(&launcher);
    std::thread::sleep(Duration::from_millis(1500));
    let out = run(
        "swarm-robot",
        &[
            "--swarm-id",
            &id,
            "--id",
            "3",
            "--hunters",
            "4",
            "--seed",
            "9",
        ],
        LONG,
    );
    let why = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{why}");
    assert!(
        why.contains("runs --seed 0") && why.contains("--seed 9"),
        "{why}"
    );
    assert_eq!(
        run("swarm-ctl", &["--swarm-id", &id, "stop"], LONG)
            .status
            .code(),
        Some(0)
    );
    // The stopped hunt leaves nothing behind (checked by finish_launch).
    let _ = finish_launch(launcher, &id, LONG);
}

#[test]
fn a_python_robot_for_a_swarm_that_never_appears_gives_up_with_exit_2() {
    let py = python();
    let id = unique_id("pynone");
    let start = std::time::Instant::now();
    let robot = python_example(
        &py,
        "robot.py",
        &["--swarm-id", &id, "--id", "0", "--join-wait", "0.5"],
    );
    let out = wait_output(robot, LONG);
    let why = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{why}");
    assert!(
        why.contains("cannot join swarm") && why.contains("DoesNotExist"),
        "{why}"
    );
    assert!(
        start.elapsed() < Duration::from_secs(60),
        "{:?}",
        start.elapsed()
    );
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn an_external_id_outside_the_team_is_bad_input() {
    let out = run(
        "swarm-launch",
        &[
            "--swarm-id",
            &unique_id("extbad"),
            "--hunters",
            "4",
            "--external",
            "4",
        ],
        LONG,
    );
    assert_eq!(out.status.code(), Some(2));
    let why = String::from_utf8_lossy(&out.stderr);
    assert!(why.contains("--external: robot 4 is outside"), "{why}");
}
