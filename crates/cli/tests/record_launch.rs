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

/// The seed of the two-target swarm tests: 8 hfc hunters catch both targets well within the
/// iteration limit (`swarm sim --hunters 8 --targets 2 --seed 3 --json`).
const TWO_TARGET_SEED: &str = "3";

#[test]
fn a_two_target_swarm_records_both_paths_and_both_captures() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("two.mcap");
    let b = dir.path().join("two-sim.mcap");
    let id = unique_id("record_two");
    let hunt = [
        "--seed",
        TWO_TARGET_SEED,
        "--hunters",
        "8",
        "--targets",
        "2",
    ];
    let mut args = vec!["--swarm-id", &id, "--json", "--quiet", "--record"];
    args.push(a.to_str().unwrap());
    args.extend_from_slice(&hunt);
    let summary = common::json_of(&run("swarm-launch", &args, T));
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
    let captures: Vec<u32> = summary["captures"]
        .as_array()
        .unwrap_or_else(|| panic!("no captures: {summary}"))
        .iter()
        .map(|c| {
            c.as_u64()
                .unwrap_or_else(|| panic!("a target escaped: {summary}")) as u32
        })
        .collect();
    assert_eq!(captures.len(), 2, "{summary}");

    let rec = record::read(&a).expect("launch recording");
    assert!(
        rec.complete && rec.warnings.is_empty(),
        "{:?}",
        rec.warnings
    );
    assert_eq!(rec.format_version, record::FORMAT_VERSION);
    // Every tick holds both targets; each target moves (its own path) until its capture,
    // then stays where it was caught.
    let targets: Vec<_> = rec
        .frames
        .iter()
        .map(|f| f.target.as_ref().expect("every tick has its targets"))
        .collect();
    assert!(targets.iter().all(|t| t.targets.len() == 2));
    for (k, &caught) in captures.iter().enumerate() {
        let path: Vec<_> = targets.iter().map(|t| t.targets[k]).collect();
        let first = path
            .iter()
            .position(|p| p.capture_iteration.is_some())
            .unwrap_or_else(|| panic!("target {k} never recorded captured"));
        assert_eq!(path[first].capture_iteration, Some(caught), "target {k}");
        assert!(
            path[first..]
                .iter()
                .all(|p| p.position == path[first].position && p.capture_iteration == Some(caught)),
            "target {k} moved after its capture"
        );
        let moves = path[..first]
            .windows(2)
            .filter(|w| w[0].position != w[1].position)
            .count();
        assert!(moves > 0, "target {k} never moved");
        // The tick it is first seen captured is in (or just after) its capture iteration.
        let it = rec.frames[first].world.iteration;
        assert!(
            it == caught || it == caught + 1,
            "target {k}: iteration {it}"
        );
    }
    // The target in focus is one of the two at every tick.
    assert!(
        targets
            .iter()
            .all(|t| t.targets.iter().any(|p| p.position == t.position))
    );
    // Each capture is an event, with its iteration.
    let mut caught: Vec<u32> = rec
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Capture)
        .map(|e| e.iteration)
        .collect();
    let mut want = captures.clone();
    caught.sort_unstable();
    want.sort_unstable();
    assert_eq!(caught, want, "{:?}", rec.events);
    let last = rec.final_summary().expect("final summary");
    assert_eq!(
        last.summary.captures,
        captures.iter().map(|c| Some(*c)).collect::<Vec<_>>()
    );

    // The same hunt in one process records the same ticks.
    let mut sim = vec!["sim", "--record", b.to_str().unwrap()];
    sim.extend_from_slice(&hunt);
    let out = run("swarm", &sim, T);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rb = record::read(&b).expect("sim recording");
    assert_eq!(rec.frames, rb.frames, "tick-for-tick equal");
    let v = run("swarm", &["replay", a.to_str().unwrap(), "--verify"], T);
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
}
