//! The swarm as real processes over real iceoryx2 shared memory: equivalence with the
//! in-process hunt, kill and restart of robots and of the world, swarm-ctl, clean shutdown,
//! isolation of parallel swarms, and refusal of bad input. Each test has its own swarm id.

mod common;

use common::*;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);

fn sim(args: &[&str]) -> serde_json::Value {
    let mut a = vec!["sim", "--json"];
    a.extend_from_slice(args);
    json_of(&run("swarm", &a, LONG))
}

fn launch(id: &str, args: &[&str]) -> serde_json::Value {
    let mut a = vec!["--swarm-id", id, "--json", "--quiet"];
    a.extend_from_slice(args);
    let v = json_of(&run("swarm-launch", &a, LONG));
    assert!(leftovers(id).is_empty(), "left behind: {:?}", leftovers(id));
    v
}

fn assert_equivalent(sim: &serde_json::Value, swarm: &serde_json::Value, what: &str) {
    for key in [
        "captured",
        "capture_iteration",
        "collisions",
        "trajectory_hash",
        "iterations",
        "path_length",
        "captures",
    ] {
        assert_eq!(sim[key], swarm[key], "{what}: {key} differs");
    }
    assert_eq!(swarm["deadline_misses"], 0, "{what}: a fault-free run");
    assert_eq!(swarm["dropped_stale"], 0, "{what}");
    let restarts = swarm["restarts"].as_array().expect("restarts");
    assert_eq!(
        restarts.len(),
        sim["hunters"].as_u64().expect("hunters") as usize,
        "{what}"
    );
    assert!(restarts.iter().all(|r| r == 0), "{what}: {restarts:?}");
}

/// Regression test of the 64-robot cap (issue 18): a swarm larger than the old
/// `MAX_ROBOTS` = 64 runs as 100 robot processes, its tick carrying 100 slots, and hunts
/// exactly as the in-process loop, in a world scaled to the team (100 m² per hunter).
#[test]
fn a_hundred_robot_processes_reproduce_the_in_process_hunt() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = dir.path().join("scaled.toml");
    std::fs::write(&cfg, "[world]\narea_per_hunter = 100.0\n").expect("config");
    let cfg = cfg.to_string_lossy().into_owned();
    let args = ["--hunters", "100", "--seed", "1", "--config", cfg.as_str()];
    let id = unique_id("eq100");
    let swarm = launch(&id, &args);
    let reference = sim(&args);
    assert!(reference["iterations"].as_u64() > Some(2), "{reference}");
    assert_equivalent(&reference, &swarm, "100 robots");
}

#[test]
fn lock_step_swarm_reproduces_the_in_process_hunt() {
    for scenario in ["random", "paper"] {
        for seed in 0..5 {
            let s = seed.to_string();
            let args = ["--hunters", "4", "--seed", &s, "--scenario", scenario];
            let id = unique_id(&format!("eq{scenario}{seed}"));
            assert_equivalent(
                &sim(&args[2..]),
                &launch(&id, &args),
                &format!("{scenario} seed {seed}"),
            );
        }
    }
}

#[test]
fn equivalence_holds_for_other_strategies_and_planners() {
    for (strategy, planner) in [
        ("greedy-oracle", "apf"),
        ("hfc-trilaterate", "straight"),
        ("hfc-ring", "apf"),
    ] {
        let args = ["--seed", "7", "--strategy", strategy, "--planner", planner];
        let id = unique_id(&format!("eq{strategy}"));
        let mut la = vec!["--hunters", "4"];
        la.extend_from_slice(&args);
        assert_equivalent(&sim(&args), &launch(&id, &la), strategy);
    }
}

#[test]
fn equivalence_holds_for_an_evading_target_and_failing_sensors() {
    let dir = std::env::temp_dir().join(format!("hfc-evade-eq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let cfg = dir.join("sensors.toml");
    std::fs::write(
        &cfg,
        "[sensing]\ndropout = 0.3\nfailures = 1\nfailure_iteration = 3\n",
    )
    .expect("config");
    let cfg = cfg.to_string_lossy().into_owned();
    for (strategy, extra) in [
        ("hfc-encircle", vec!["--target-speed", "1.2"]),
        ("greedy-oracle", vec![]),
        ("hfc", vec!["--config", cfg.as_str()]),
    ] {
        let mut args = vec!["--seed", "3", "--target", "evade", "--strategy", strategy];
        args.extend_from_slice(&extra);
        let id = unique_id(&format!("ev{strategy}"));
        let mut la = vec!["--hunters", "4"];
        la.extend_from_slice(&args);
        assert_equivalent(&sim(&args), &launch(&id, &la), strategy);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn equivalence_holds_for_several_targets() {
    for (strategy, seed) in [
        ("hfc", "0"),
        ("greedy-oracle", "1"),
        ("hfc-trilaterate", "2"),
    ] {
        let args = [
            "--seed",
            seed,
            "--hunters",
            "8",
            "--targets",
            "2",
            "--strategy",
            strategy,
        ];
        let id = unique_id(&format!("k2{strategy}"));
        let (s, l) = (sim(&args), launch(&id, &args));
        assert_equivalent(&s, &l, strategy);
        assert_eq!(s["captures"].as_array().map(Vec::len), Some(2), "{s}");
    }
}

#[test]
fn two_swarms_in_parallel_do_not_interfere() {
    let (a, b) = (unique_id("para"), unique_id("parb"));
    let args = |id: &str| {
        vec![
            "--swarm-id".to_string(),
            id.to_string(),
            "--json".into(),
            "--quiet".into(),
            "--seed".into(),
            "11".into(),
        ]
    };
    let aa = args(&a);
    let bb = args(&b);
    let ca = spawn(
        "swarm-launch",
        &aa.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let cb = spawn(
        "swarm-launch",
        &bb.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let (ra, rb) = (
        json_of(&wait_output(ca, LONG)),
        json_of(&wait_output(cb, LONG)),
    );
    let reference = sim(&["--seed", "11"]);
    assert_equivalent(&reference, &ra, "swarm a");
    assert_equivalent(&reference, &rb, "swarm b");
    assert!(leftovers(&a).is_empty() && leftovers(&b).is_empty());
}

#[test]
fn bad_hunter_counts_and_swarm_ids_are_refused() {
    // Beyond the layout's maximum (MAX_ROBOTS = 1024) is bad input, not a host limit.
    for n in ["0", "1025", "2000"] {
        let out = run(
            "swarm-launch",
            &["--hunters", n, "--swarm-id", &unique_id("bad")],
            LONG,
        );
        assert_eq!(out.status.code(), Some(2), "--hunters {n}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("hunters") && err.contains("1..=1024"), "{err}");
    }
    let out = run("swarm-launch", &["--swarm-id", "no/slash"], LONG);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("swarm id"));
}

#[test]
fn a_world_that_cannot_be_built_ends_the_launch_before_any_process_starts() {
    // 100 obstacles in the default 20 × 20 m world: no random map keeps the free space
    // connected. The launcher says so and exits 2 instead of robots waiting for a map.
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = dir.path().join("crowded.toml");
    std::fs::write(&cfg, "[world]\nobstacle_count = 100\n").expect("write config");
    let id = unique_id("nomap");
    let started = std::time::Instant::now();
    let out = run(
        "swarm-launch",
        &["--swarm-id", &id, "--config", cfg.to_str().expect("utf8")],
        LONG,
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("impossible world"), "{err}");
    assert!(started.elapsed() < std::time::Duration::from_secs(20));
    assert!(leftovers(&id).is_empty());
}

/// A hunt slowed to wall-clock pace so that tests can act on it while it runs. At 20 ticks/s
/// seed 0's hunt (with the default policy 251 ticks, 176 when robot 2 is killed and
/// restarted) lasts several times what a kill, the restart and the `swarm-ctl status` polls
/// that must see it take; at 50 ticks/s it could end before a test saw the restarted robot.
fn slow_hunt(id: &str, seed: &str) -> std::process::Child {
    spawn(
        "swarm-launch",
        &[
            "--swarm-id",
            id,
            "--json",
            "--quiet",
            "--seed",
            seed,
            "--rate",
            "20",
        ],
    )
}

#[test]
fn a_killed_robot_is_restarted_with_a_new_generation_and_the_hunt_ends_in_capture() {
    let id = unique_id("killrobot");
    let child = slow_hunt(&id, "0");
    assert!(wait_until(LONG, || status(&id)["processes"]
        .as_array()
        .is_some_and(|p| p.len() == 5)));
    let before = entry(&status(&id), "robot", 2);
    assert_eq!(before["generation"], 0);
    signal(before["pid"].as_i64().expect("pid"), libc::SIGKILL);
    assert!(
        wait_until(LONG, || {
            let e = entry(&status(&id), "robot", 2);
            e["generation"] == 1 && e["alive"] == true && e["pid"] != before["pid"]
        }),
        "robot 2 came back as generation 1"
    );
    let out = json_of(&wait_output(child, LONG));
    assert_eq!(out["restarts"][2], 1);
    assert_eq!(out["captured"], true, "{out}");
    assert_eq!(out["finished"], true);
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn a_killed_world_resumes_at_the_iteration_it_had_reached() {
    let id = unique_id("killworld");
    let child = slow_hunt(&id, "0");
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(40)
    ));
    let w = entry(&status(&id), "world", 0);
    let tick_before = w["last_tick"].as_u64().expect("tick");
    signal(w["pid"].as_i64().expect("pid"), libc::SIGKILL);
    assert!(wait_until(LONG, || {
        let e = entry(&status(&id), "world", 0);
        e["generation"] == 1 && e["pid"] != w["pid"] && e["last_tick"].as_u64() > Some(tick_before)
    }));
    let out = json_of(&wait_output(child, LONG));
    assert_eq!(out["world_restarts"], 1);
    assert_eq!(out["finished"], true);
    // The resumed world continued from its snapshot: the hunt ran past the kill.
    assert!(out["ticks"].as_u64() > Some(tick_before), "{out}");
    assert!(leftovers(&id).is_empty());
}

#[test]
fn swarm_ctl_kill_restart_status_and_stop() {
    let id = unique_id("ctl");
    // A hunt that cannot end by capture while the test works on it.
    let (_dir, cfg) = config_file("[capture]\nradius = 0.001\n[world]\nmax_iterations = 1000\n");
    let child = spawn(
        "swarm-launch",
        &[
            "--swarm-id",
            &id,
            "--json",
            "--quiet",
            "--seed",
            "3",
            "--rate",
            "50",
            "--config",
            &cfg,
        ],
    );
    assert!(wait_until(LONG, || status(&id)["processes"]
        .as_array()
        .is_some_and(|p| p.len() == 5)));
    let st = status(&id);
    for p in st["processes"].as_array().expect("processes") {
        for key in [
            "kind",
            "id",
            "pid",
            "generation",
            "restarts",
            "last_tick",
            "alive",
        ] {
            assert!(p.get(key).is_some(), "{key} missing in {p}");
        }
    }
    let out = run("swarm-ctl", &["--swarm-id", &id, "kill", "1"], LONG);
    assert!(out.status.success());
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "robot", 1)["generation"] == 1
    ));
    let out = run("swarm-ctl", &["--swarm-id", &id, "restart", "3"], LONG);
    assert!(out.status.success());
    assert!(wait_until(LONG, || {
        let e = entry(&status(&id), "robot", 3);
        e["generation"] == 1 && e["restarts"] == 1
    }));
    let out = run("swarm-ctl", &["--swarm-id", &id, "kill", "9"], LONG);
    assert_eq!(out.status.code(), Some(2), "no robot 9");
    let out = run("swarm-ctl", &["--swarm-id", &id, "stop"], LONG);
    assert!(out.status.success());
    let out = wait_output(child, LONG);
    assert_eq!(out.status.code(), Some(0));
    let v = json_of(&out);
    assert_eq!(v["restarts"], serde_json::json!([0, 1, 0, 1]));
    assert_eq!(
        v["given_up"],
        serde_json::json!([]),
        "stopped, not given up"
    );
    assert!(v.get("trajectory_hash").is_some());
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
    let out = run(
        "swarm-ctl",
        &["--swarm-id", &id, "--timeout-ms", "300", "status"],
        LONG,
    );
    assert_eq!(out.status.code(), Some(1), "nobody answers after the stop");
    assert!(
        leftovers(&id).is_empty(),
        "an unanswered status left {:?}",
        leftovers(&id)
    );
}

#[test]
fn ctrl_c_stops_everything_prints_the_summary_and_leaves_nothing() {
    let id = unique_id("ctrlc");
    let child = slow_hunt(&id, "1");
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(10)
    ));
    let pids: Vec<i64> = status(&id)["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .filter_map(|p| p["pid"].as_i64())
        .collect();
    signal(child.id() as i64, libc::SIGINT);
    let out = wait_output(child, LONG);
    assert_eq!(out.status.code(), Some(130));
    let v = json_of(&out);
    assert_eq!(v["finished"], false);
    assert!(v["ticks"].as_u64() > Some(10));
    for pid in pids {
        assert!(
            !std::path::Path::new(&format!("/proc/{pid}")).exists(),
            "child {pid} survived"
        );
    }
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn a_status_request_before_the_launch_does_not_take_the_swarm_id() {
    let id = unique_id("early");
    // swarm-ctl asks before any launcher exists: its node is in the swarm's namespace while
    // the launcher starts, and it gets its answer once the launcher is up.
    let ctl = spawn(
        "swarm-ctl",
        &[
            "--swarm-id",
            &id,
            "--timeout-ms",
            "60000",
            "status",
            "--json",
        ],
    );
    assert!(
        wait_until(LONG, || !leftovers(&id).is_empty()),
        "swarm-ctl opened the swarm's namespace"
    );
    let out = run(
        "swarm-launch",
        &[
            "--swarm-id",
            &id,
            "--json",
            "--quiet",
            "--seed",
            "3",
            "--rate",
            "50",
        ],
        LONG,
    );
    let v = json_of(&out);
    assert_eq!(v["finished"], true, "{v}");
    let status = json_of(&wait_output(ctl, LONG));
    assert_eq!(
        status["processes"].as_array().map(Vec::len),
        Some(5),
        "{status}"
    );
    assert!(
        wait_until(Duration::from_secs(10), || leftovers(&id).is_empty()),
        "left behind: {:?}",
        leftovers(&id)
    );
}
