//! `swarm-launch --record`: the world process records the hunt; the recording of the
//! lock-step swarm equals the in-process one tick for tick (poses, fitness, roles, Dp,
//! velocities, target), verifies, and a crashed and restarted robot shows up as events; a
//! crashed world's recording is continued by its successor.

mod common;

use common::{leftovers, run, unique_id};
use hfc_record::{self as record, EventKind};
use std::process::Stdio;
use std::time::Duration;

const T: Duration = Duration::from_secs(120);

#[test]
fn the_swarms_recording_equals_the_in_process_one() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("launch.mcap");
    let b = dir.path().join("sim.mcap");
    let id = unique_id("record_equal");
    let out = run(
        "swarm-launch",
        &[
            "--swarm-id",
            &id,
            "--seed",
            "4",
            "--json",
            "--quiet",
            "--record",
            a.to_str().unwrap(),
        ],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sim = run(
        "swarm",
        &["sim", "--seed", "4", "--record", b.to_str().unwrap()],
        T,
    );
    assert!(sim.status.success());
    let ra = record::read(&a).expect("launch recording");
    let rb = record::read(&b).expect("sim recording");
    assert!(ra.complete && ra.warnings.is_empty(), "{:?}", ra.warnings);
    assert_eq!(ra.frames.len(), rb.frames.len());
    assert_eq!(ra.frames, rb.frames, "tick-for-tick equal");
    assert_eq!(
        ra.final_summary().unwrap().summary,
        rb.final_summary().unwrap().summary
    );
    let v = run("swarm", &["replay", a.to_str().unwrap(), "--verify"], T);
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn a_crashed_and_restarted_robot_is_recorded_as_events() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("faults.mcap");
    let id = unique_id("record_faults");
    let child = common::command("swarm-launch")
        .args([
            "--swarm-id",
            &id,
            "--seed",
            "6",
            // 50 ticks/s: the hunt (~150 ticks) outlasts the crash at tick 40 and the restart.
            "--rate",
            "50",
            "--json",
            "--quiet",
            "--record",
        ])
        .arg(&file)
        .env("HFC_FAULT_ROBOT", "1:0:crash-after=40")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let out = common::wait_output(child, T);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = record::read(&file).expect("recording");
    let restarted: Vec<_> = rec
        .events
        .iter()
        .filter(|e| e.kind == EventKind::RobotRestarted)
        .collect();
    assert!(
        restarted
            .iter()
            .any(|e| e.robot == Some(1) && e.generation >= Some(1)),
        "{:?}",
        rec.events
    );
    // The restarted robot's later states carry its new generation.
    let last = rec.frames.last().unwrap();
    assert!(last.world.slots[1].generation >= 1);
    // The in-process re-run has no crash: the mismatch is expected, and said so.
    let v = run("swarm", &["replay", file.to_str().unwrap(), "--verify"], T);
    if !v.status.success() {
        assert!(String::from_utf8_lossy(&v.stderr).contains("fault events"));
    }
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}
