//! Smoke tests of `swarm bench …`: each benchmark runs with tiny counts through the real
//! binary (which re-executes itself for the robot side) and must print complete JSON whose
//! numbers are finite and positive. No timing is asserted.

mod common;

use common::{json_of, leftovers, run, unique_id};
use serde_json::Value;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(120);

/// `v[key]` as a finite, positive number.
fn positive(v: &Value, key: &str) -> f64 {
    let x = v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing or not a number in {v}"));
    assert!(x.is_finite() && x > 0.0, "{key} = {x} in {v}");
    x
}

fn check_percentiles(v: &Value) {
    let mut last = 0.0;
    for k in ["p50_us", "p90_us", "p99_us", "p999_us", "max_us"] {
        let x = positive(v, k);
        assert!(x >= last, "percentiles not ordered in {v}");
        last = x;
    }
}

#[test]
fn bench_ipc_reports_every_transport_and_size_and_leaves_nothing() {
    let id = unique_id("benchipc");
    let out = run(
        "swarm",
        &[
            "bench",
            "ipc",
            "--hunters",
            "1,3",
            "--rounds",
            "30",
            "--warmup",
            "5",
            "--swarm-id",
            &id,
            "--json",
        ],
        LIMIT,
    );
    let v = json_of(&out);
    let results = v["results"].as_array().expect("results");
    assert_eq!(results.len(), 8, "4 transports × 2 sizes: {v}");
    let mut seen = Vec::new();
    for r in results {
        let t = r["transport"].as_str().expect("transport");
        assert!(
            ["iceoryx2", "iceoryx2-poll", "uds", "tcp"].contains(&t),
            "{t}"
        );
        let n = r["hunters"].as_u64().expect("hunters");
        seen.push((t.to_string(), n));
        assert_eq!(r["rounds"].as_u64(), Some(30), "{r}");
        check_percentiles(&r["round_trip"]);
        check_percentiles(&r["one_way"]);
        positive(r, "rounds_per_s");
        let ratio = &r["ratio_to_iceoryx2"];
        for k in [
            "round_trip_p50",
            "round_trip_p99",
            "one_way_p50",
            "rounds_per_s",
        ] {
            positive(ratio, k);
        }
        if t == "iceoryx2" {
            assert_eq!(ratio["round_trip_p50"].as_f64(), Some(1.0));
        }
    }
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 8, "every (transport, N) once: {seen:?}");
    positive(&v["machine"], "cpus");
    assert_eq!(leftovers(&id), Vec::<String>::new());
}

#[test]
fn bench_payload_reports_every_size_for_both_transports() {
    let id = unique_id("benchpayload");
    let out = run(
        "swarm",
        &[
            "bench",
            "payload",
            "--sizes",
            "64,70000",
            "--messages",
            "20",
            "--swarm-id",
            &id,
            "--json",
        ],
        LIMIT,
    );
    let v = json_of(&out);
    let results = v["results"].as_array().expect("results");
    assert_eq!(results.len(), 4, "2 transports × 2 sizes: {v}");
    for r in results {
        assert!(
            [64, 70000].contains(&r["payload_bytes"].as_u64().expect("bytes")),
            "{r}"
        );
        assert_eq!(r["messages"].as_u64(), Some(20));
        check_percentiles(&r["one_way"]);
        positive(r, "p50_ratio_to_iceoryx2");
    }
    assert_eq!(leftovers(&id), Vec::<String>::new());
}

#[test]
fn bench_swarm_runs_the_same_hunt_in_processes_and_in_process() {
    let out = run(
        "swarm",
        &[
            "bench",
            "swarm",
            "--hunters",
            "2",
            "--iterations",
            "3",
            "--swarm-repeats",
            "1",
            "--sim-repeats",
            "1",
            "--json",
        ],
        LIMIT,
    );
    let v = json_of(&out);
    let results = v["results"].as_array().expect("results");
    assert_eq!(results.len(), 1, "{v}");
    let r = &results[0];
    assert_eq!(
        r["ticks"].as_u64(),
        Some(30),
        "3 iterations of 10 ticks: {r}"
    );
    assert_eq!(r["same_trajectory"], Value::Bool(true), "{r}");
    for k in ["swarm_ticks_per_s", "sim_ticks_per_s", "slowdown"] {
        positive(r, k);
    }
    let b = &r["swarm_breakdown"];
    for k in [
        "tick_us",
        "world_step_us",
        "slowest_robot_us",
        "robots_total_us",
    ] {
        positive(b, k);
    }
    assert!(b["ipc_wait_us"].as_f64().is_some_and(f64::is_finite), "{b}");
    positive(&r["swarm_tick_round_trip"], "p50_us");
}

#[test]
fn bench_sim_and_report_render_tables_and_plots() {
    let out = run(
        "swarm",
        &[
            "bench",
            "sim",
            "--steps",
            "300",
            "--envs",
            "3",
            "--repeats",
            "1",
            "--episode-steps",
            "20",
            "--json",
        ],
        LIMIT,
    );
    let sim = json_of(&out);
    let results = sim["results"].as_array().expect("results");
    assert_eq!(
        results.len(),
        8,
        "(1 env, 3 envs) × (hfc, random) × (without, with MADDPG obs): {sim}"
    );
    for r in results {
        positive(r, "env_steps_per_s");
        positive(r, "us_per_step_per_thread");
        positive(r, "cpu_us_per_step");
        positive(r, "cores_used");
    }

    // Two thread counts in one invocation, and the in-process scale measurement.
    let out = run(
        "swarm",
        &[
            "bench",
            "sim",
            "--steps",
            "200",
            "--envs",
            "4",
            "--threads",
            "1,2",
            "--repeats",
            "1",
            "--episode-steps",
            "20",
            "--strategies",
            "random",
            "--json",
        ],
        LIMIT,
    );
    let sim2 = json_of(&out);
    let threads: Vec<u64> = sim2["results"]
        .as_array()
        .expect("results")
        .iter()
        .filter(|r| r["envs"] == 4)
        .map(|r| r["threads"].as_u64().expect("threads"))
        .collect();
    assert_eq!(
        threads,
        [1, 2, 1, 2],
        "(without, with obs) × (1, 2 threads): {sim2}"
    );
    let out = run(
        "swarm",
        &[
            "bench",
            "sim",
            "--scale",
            "2,8",
            "--iterations",
            "2",
            "--repeats",
            "1",
            "--json",
        ],
        LIMIT,
    );
    let scale = json_of(&out);
    let rows = scale["results"].as_array().expect("results");
    assert_eq!(rows.len(), 2, "{scale}");
    for r in rows {
        positive(r, "ticks_per_s");
        positive(r, "us_per_robot_tick");
        positive(r, "build_ms");
    }

    // The report reads what the benchmarks wrote, here one run of ipc and sim.
    let dir = tempfile::tempdir().expect("tempdir");
    let run1 = dir.path().join("run1");
    std::fs::create_dir_all(&run1).expect("mkdir");
    std::fs::write(run1.join("sim.json"), sim.to_string()).expect("write");
    let id = unique_id("benchreport");
    let ipc = run(
        "swarm",
        &[
            "bench",
            "ipc",
            "--hunters",
            "1,2",
            "--rounds",
            "10",
            "--swarm-id",
            &id,
            "--json",
        ],
        LIMIT,
    );
    std::fs::write(run1.join("ipc.json"), json_of(&ipc).to_string()).expect("write");
    let dir_arg = dir.path().to_string_lossy().into_owned();
    let rep = run("swarm", &["bench", "report", "--dir", &dir_arg], LIMIT);
    assert!(
        rep.status.success(),
        "{}",
        String::from_utf8_lossy(&rep.stderr)
    );
    let tables = std::fs::read_to_string(dir.path().join("tables.md")).expect("tables.md");
    assert!(tables.contains("| uds | 2 |"), "{tables}");
    assert!(
        tables.contains("| hfc-swarm | hfc | tick (poses, fitness) | 1 | 1 |"),
        "{tables}"
    );
    let png = std::fs::read(dir.path().join("latency_vs_hunters.png")).expect("png");
    assert!(png.starts_with(b"\x89PNG"), "not a PNG");
    assert!(!dir.path().join("latency_vs_payload.png").exists());
}

#[test]
fn bench_refuses_bad_input_with_exit_code_2() {
    for args in [
        &["bench", "ipc", "--hunters", "1025"][..],
        &["bench", "ipc", "--transports", "udp"][..],
        &["bench", "payload", "--sizes", "0"][..],
        &["bench", "sim", "--envs", "x"][..],
        &["bench", "swarm", "--hunters", "0"][..],
    ] {
        let out = run("swarm", args, LIMIT);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
        assert!(!out.stderr.is_empty(), "{args:?} printed no reason");
    }
    let out = run(
        "swarm",
        &["bench", "report", "--dir", "/nonexistent/x"],
        LIMIT,
    );
    assert_eq!(out.status.code(), Some(2), "{out:?}");
}

#[test]
fn bench_record_reports_every_variant_against_the_unrecorded_hunt() {
    let out = run(
        "swarm",
        &["bench-record", "--hunts", "1", "--repeats", "1", "--json"],
        LIMIT,
    );
    let v = json_of(&out);
    let rows = v["rows"].as_array().expect("rows");
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 4, "{names:?}");
    assert!(names[0].contains("baseline"), "{names:?}");
    assert!(names[3].contains("inline"), "{names:?}");
    assert_eq!(rows[0]["bytes_per_1000_ticks"], 0.0);
    assert_eq!(rows[0]["ratio_vs_baseline"], 1.0);
    for r in rows {
        positive(r, "hunt_ticks_per_s");
        positive(r, "end_to_end_ticks_per_s");
        for k in ["extra_cpu_us_per_tick", "extra_process_cpu_us_per_tick"] {
            assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k}: {r}");
        }
    }
    for r in &rows[1..] {
        positive(r, "bytes_per_1000_ticks");
    }
    // With and without /scene: the scene adds bytes.
    assert!(
        rows[1]["bytes_per_1000_ticks"].as_f64() > rows[2]["bytes_per_1000_ticks"].as_f64(),
        "{v}"
    );
}
