//! The `swarm` binary: seeded runs are bit-identical, seeds differ, the JSON has every key,
//! eval reports, and bad configuration is refused with exit code 2 and the key's name.

use std::path::PathBuf;
use std::process::{Command, Output};

fn swarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarm"))
        .args(args)
        .output()
        .expect("swarm runs")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = swarm(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf8");
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON line: {text}"
    );
    serde_json::from_str(&text).expect("valid JSON")
}

#[test]
fn sim_json_has_every_key_and_is_reproducible() {
    for scenario in ["random", "paper"] {
        let args = ["sim", "--seed", "5", "--scenario", scenario, "--json"];
        let a = json(&args);
        for key in [
            "seed",
            "hunters",
            "scenario",
            "strategy",
            "planner",
            "captured",
            "capture_iteration",
            "iterations",
            "collisions",
            "path_length",
            "capture_position",
            "trajectory_hash",
        ] {
            assert!(a.get(key).is_some(), "missing {key} in {a}");
        }
        assert!(a["collisions"]["obstacle"].is_u64() && a["collisions"]["robot"].is_u64());
        assert_eq!(a["path_length"].as_array().map(Vec::len), Some(4));
        let b = json(&args);
        assert_eq!(a, b, "same seed, same run");
        assert_eq!(a["trajectory_hash"].as_str().map(str::len), Some(16));
    }
}

#[test]
fn different_seeds_give_different_trajectories() {
    let mut hashes = std::collections::BTreeSet::new();
    for seed in 0..6 {
        let v = json(&["sim", "--seed", &seed.to_string(), "--json"]);
        hashes.insert(
            v["trajectory_hash"]
                .as_str()
                .unwrap_or_default()
                .to_string(),
        );
    }
    assert_eq!(hashes.len(), 6);
}

#[test]
fn every_strategy_and_planner_runs_and_is_reproducible() {
    for strategy in [
        "hfc",
        "hfc-ring",
        "hfc-trilaterate",
        "greedy-oracle",
        "random",
    ] {
        for planner in ["straight", "apf"] {
            let args = [
                "sim",
                "--seed",
                "3",
                "--strategy",
                strategy,
                "--planner",
                planner,
                "--json",
            ];
            let a = json(&args);
            assert_eq!(a["strategy"], strategy);
            assert_eq!(a["planner"], planner);
            assert_eq!(a["trajectory_hash"], json(&args)["trajectory_hash"]);
        }
    }
}

#[test]
fn eval_json_reports_statistics() {
    let v = json(&["eval", "--episodes", "20", "--seed", "0", "--json"]);
    for key in [
        "episodes",
        "capture_rate",
        "capture_iteration_median",
        "capture_iteration_p90",
        "collisions_per_hunt",
        "path_length_mean",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["episodes"], 20);
    let rate = v["capture_rate"].as_f64().unwrap_or(-1.0);
    assert!((0.0..=1.0).contains(&rate));
    // Same seeds in one thread or two: the same statistics.
    let one = json(&[
        "eval",
        "--episodes",
        "20",
        "--seed",
        "0",
        "--threads",
        "1",
        "--json",
    ]);
    assert_eq!(one["capture_rate"], v["capture_rate"]);
    assert_eq!(
        one["capture_iteration_median"],
        v["capture_iteration_median"]
    );
    assert_eq!(one["collisions_per_hunt"], v["collisions_per_hunt"]);
}

#[test]
fn printed_default_config_checks_and_runs() {
    let out = swarm(&["config", "--print-default"]);
    assert!(out.status.success());
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("default.toml");
    std::fs::write(&path, &out.stdout).expect("write");
    let p = path.to_str().expect("utf8 path");
    let check = swarm(&["config", "--check", p]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let a = json(&["sim", "--seed", "9", "--config", p, "--json"]);
    let b = json(&["sim", "--seed", "9", "--json"]);
    assert_eq!(a, b, "the printed default is the default");
}

/// Write `toml` to a temp file, run `swarm sim` with it, expect exit 2 and `needle` in stderr.
fn refused(toml: &str, needle: &str) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path: PathBuf = dir.path().join("bad.toml");
    std::fs::write(&path, toml).expect("write");
    let out = swarm(&[
        "sim",
        "--seed",
        "0",
        "--config",
        path.to_str().expect("utf8"),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{toml:?} should exit 2; stderr: {err}"
    );
    assert!(
        err.contains(needle),
        "{toml:?}: stderr {err:?} should name {needle:?}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn unknown_key_is_refused() {
    refused("[world]\nwidht = 20.0\n", "widht");
    refused("hunterz = 4\n", "hunterz");
}

#[test]
fn wrong_type_is_refused() {
    refused("hunters = \"four\"\n", "hunters");
    refused("[world]\nwidth = [1, 2]\n", "width");
}

#[test]
fn nan_is_refused() {
    refused("[world]\nwidth = nan\n", "world.width");
    refused("[hfc]\nsigma = nan\n", "hfc.sigma");
}

#[test]
fn out_of_range_values_are_refused_with_the_range() {
    refused("[hfc]\nstep_factor = 1.5\n", "hfc.step_factor");
    refused("[world]\ntick_dt = -0.1\n", "world.tick_dt");
    refused("[capture]\nmin_hunters = 9\n", "capture.min_hunters");
    refused(
        "[world]\nobstacle_size = [2.0, 1.0]\n",
        "world.obstacle_size",
    );
    refused("hunters = 0\n", "hunters");
    refused("hunters = 1025\n", "hunters");
}

#[test]
fn start_inside_an_obstacle_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let map = dir.path().join("map.toml");
    std::fs::write(
        &map,
        "[[obstacle]]\nkind = \"disc\"\ncenter = [5.0, 5.0]\nradius = 2.0\n",
    )
    .expect("write");
    let cfg = format!(
        "[world]\nmap_file = {:?}\nstarts = [[5.0, 5.5], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0]]\n",
        map.to_str().expect("utf8")
    );
    refused(&cfg, "hunter 0's start");
    let cfg = format!(
        "[world]\nmap_file = {:?}\ntarget_start = [5.0, 4.0]\n",
        map.to_str().expect("utf8")
    );
    refused(&cfg, "target's start");
    refused(
        "[world]\nstarts = [[25.0, 5.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0]]\n",
        "world.starts[0]",
    );
}

#[test]
fn impossible_worlds_are_refused() {
    // A wall of boxes splitting the world in two.
    let dir = tempfile::tempdir().expect("tempdir");
    let map = dir.path().join("wall.toml");
    std::fs::write(
        &map,
        "[[obstacle]]\nkind = \"box\"\ncenter = [10.0, 10.0]\nhalf_extents = [0.5, 10.0]\n",
    )
    .expect("write");
    refused(
        &format!("[world]\nmap_file = {:?}\n", map.to_str().expect("utf8")),
        "regions",
    );
    // Obstacles too large for the world, and more robots than fit.
    refused(
        "[world]\nobstacle_size = [5.0, 10.0]\n",
        "world.obstacle_size[1]",
    );
    refused(
        "hunters = 64\n[world]\nwidth = 3.0\nheight = 3.0\nobstacle_size = [0.1, 0.2]\n",
        "hunters",
    );
    // A health timeout too short to tell a slow robot from a hung one.
    refused(
        "[swarm]\nhealth_timeout_ms = 50\n",
        "swarm.health_timeout_ms",
    );
    // A degenerate obstacle in a map file.
    std::fs::write(
        &map,
        "[[obstacle]]\nkind = \"disc\"\ncenter = [10.0, 10.0]\nradius = 0.0\n",
    )
    .expect("write");
    refused(
        &format!("[world]\nmap_file = {:?}\n", map.to_str().expect("utf8")),
        "degenerate",
    );
}

#[test]
fn bad_flags_exit_2() {
    assert_eq!(swarm(&["sim", "--hunters", "1025"]).status.code(), Some(2));
    assert_eq!(swarm(&["sim", "--strategy", "nope"]).status.code(), Some(2));
}
