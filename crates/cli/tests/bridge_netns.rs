//! Hosts that share no memory: two network namespaces joined by a veth pair, each process
//! started in its own mount namespace with private tmpfs `/dev/shm` and `/tmp`, so the world's
//! host and the robots' host can only talk through `swarm-bridge` over Zenoh (TCP on the veth
//! pair's addresses, which exist nowhere else). Needs root (CI runs as root); elsewhere every
//! test prints why it skipped. Namespaces are removed by a guard even when a test fails. The
//! last test runs `swarm bench bridge` once (it makes its own namespaces).

mod common;

use common::*;
use hfc_bridge::netns::Hosts;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(180);
const PORT: u16 = 7447;

/// Makes the namespaces or prints why this test is skipped.
fn hosts_or_skip(test: &str, tag: &str) -> Option<Hosts> {
    match Hosts::make(tag) {
        Ok(h) => Some(h),
        Err(why) => {
            eprintln!("SKIPPED {test}: cannot make network namespaces here: {why}");
            None
        }
    }
}

/// Directories that must stay visible under a host's private `/tmp` (the binaries, the
/// test's files): the target dir, and the repository when it lives under /tmp.
fn kept_dirs() -> Vec<PathBuf> {
    let target = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .map(PathBuf::from)
        .expect("target dir");
    vec![target, PathBuf::from(env!("CARGO_MANIFEST_DIR"))]
}

/// `program args…` on host `ns` with private /dev/shm and /tmp, stdout/stderr piped.
fn on_host(ns: &str, argv: &[String]) -> Child {
    Hosts::command(ns, &kept_dirs(), &argv[0], &argv[1..])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn on host")
}

/// `swarm-ctl status --json` run inside the namespaces of process `pid` (a launcher).
fn status_in(pid: u32, id: &str) -> serde_json::Value {
    // Until `ip netns exec … sh` has exec'd the launcher, `pid` is still in the real host's
    // mount namespace: a swarm-ctl joined there would leave its node counter in the real
    // /dev/shm.
    let exe = format!("/proc/{pid}/exe");
    assert!(
        wait_until(LONG, || std::fs::read_link(&exe)
            .is_ok_and(|p| p.as_path() == std::path::Path::new(SWARM))),
        "the launcher (pid {pid}) never started"
    );
    for _ in 0..20 {
        let out = Command::new("nsenter")
            .args(["--target", &pid.to_string(), "--mount", "--net"])
            .args(argv(
                "swarm-ctl",
                &["--swarm-id", id, "--timeout-ms", "5000", "status", "--json"],
            ))
            .output()
            .expect("nsenter swarm-ctl");
        if out.status.success() {
            return json_of(&out);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    panic!("no status from the launcher of swarm {id} (pid {pid})");
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// `swarm-launch` arguments of host a (the world and robots 0-1, listening) or host b
/// (robots 2-3, connecting to a), then `extra`.
fn host_args(id: &str, world: bool, extra: &[&str]) -> Vec<String> {
    let (role, ids, zenoh) = if world {
        ("world", "0-1", "--zenoh-listen")
    } else {
        ("robots", "2-3", "--zenoh-connect")
    };
    let endpoint = format!("tcp/{}:{PORT}", Hosts::ADDR_A);
    let mut a = strings(&[
        "--role",
        role,
        "--swarm-id",
        id,
        "--hunters",
        "4",
        "--robot-ids",
        ids,
        zenoh,
        &endpoint,
        "--json",
        "--quiet",
    ]);
    a.extend(strings(extra));
    a
}

/// Wait for both hosts' launchers; the robots' host must succeed. Returns the world's JSON.
fn finish(world: Child, robots: Child) -> serde_json::Value {
    let w = wait_output(world, LONG);
    let r = wait_output(robots, LONG);
    assert!(
        r.status.success(),
        "robots' host: {:?} {}",
        r.status,
        String::from_utf8_lossy(&r.stderr)
    );
    json_of(&w)
}

#[test]
fn a_hunt_split_over_two_hosts_reproduces_the_single_host_hash() {
    let Some(hosts) = hosts_or_skip("a_hunt_split_over_two_hosts", "h") else {
        return;
    };
    let id = unique_id("netnshash");
    let seed = "3";
    let sim = run(
        "swarm",
        &["sim", "--json", "--seed", seed, "--hunters", "4"],
        LONG,
    );
    let expected = json_of(&sim)["trajectory_hash"].clone();
    let world = on_host(
        &hosts.a,
        &argv("swarm-launch", &host_args(&id, true, &["--seed", seed])),
    );
    let robots = on_host(
        &hosts.b,
        &argv("swarm-launch", &host_args(&id, false, &["--seed", seed])),
    );
    let v = finish(world, robots);
    assert_eq!(v["finished"], true, "{v}");
    assert_eq!(v["deadline_misses"], 0, "{v}");
    assert_eq!(
        v["trajectory_hash"], expected,
        "split hunt differs from `swarm sim`: {v}"
    );
    // Everything went through the private tmpfs of each host: nothing on the real one.
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn a_cut_link_marks_the_remote_robots_lost_and_they_rejoin_when_it_is_back() {
    let Some(hosts) = hosts_or_skip("a_cut_link_marks_the_remote_robots_lost", "l") else {
        return;
    };
    let id = unique_id("netnscut");
    // A remote robot's liveness cannot be probed, so it misses at the stall timeout: 1 s
    // here, so the robots are lost ~3 s after the cut. 10 ticks/s: the hunt (hundreds of
    // ticks) outlasts the cut and the rejoin.
    let cfg = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{id}.toml"));
    std::fs::write(&cfg, "[swarm]\nstall_timeout_ms = 1000\n").expect("config");
    let cfg = cfg.to_string_lossy().into_owned();
    let extra = ["--seed", "0", "--rate", "10", "--config", cfg.as_str()];
    let world = on_host(
        &hosts.a,
        &argv("swarm-launch", &host_args(&id, true, &extra)),
    );
    let robots = on_host(
        &hosts.b,
        &argv("swarm-launch", &host_args(&id, false, &extra)),
    );
    let wpid = world.id();
    let alive = |k: u64| entry(&status_in(wpid, &id), "robot", k)["alive"] == true;
    let tick = || {
        entry(&status_in(wpid, &id), "world", 0)["last_tick"]
            .as_u64()
            .unwrap_or(0)
    };
    assert!(
        wait_until(LONG, || tick() > 20 && alive(2) && alive(3)),
        "the remote robots take part"
    );
    hosts.link(false).expect("link down");
    assert!(
        wait_until(LONG, || !alive(2) && !alive(3)),
        "remote robots marked lost after the cut"
    );
    assert!(alive(0) && alive(1), "the local robots hunt on");
    let t0 = tick();
    assert!(wait_until(LONG, || tick() > t0 + 10), "the hunt goes on");
    hosts.link(true).expect("link up");
    assert!(
        wait_until(LONG, || alive(2) && alive(3)),
        "remote robots rejoined after the link came back"
    );
    let v = finish(world, robots);
    assert_eq!(v["finished"], true, "{v}");
    assert!(v["deadline_misses"].as_u64() >= Some(6), "{v}");
    assert_eq!(
        v["restarts"],
        serde_json::json!([0, 0, 0, 0]),
        "rejoined, not restarted"
    );
    let _ = std::fs::remove_file(&cfg);
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn swarm_bench_bridge_measures_the_split_hunt_against_one_host() {
    let Some(hosts) = hosts_or_skip("swarm_bench_bridge", "x") else {
        return;
    };
    // The benchmark makes its own namespaces; these were only the check that it can.
    drop(hosts);
    let out = run(
        "swarm",
        &["bench", "bridge", "--runs", "1", "--seed", "2", "--json"],
        LONG,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    let r = &v["runs"][0];
    assert_eq!(r["seed"], 2, "{v}");
    assert_eq!(
        r["same_hash"], true,
        "split and single-host hunts differ: {v}"
    );
    for side in ["single_host", "split"] {
        assert!(r[side]["p50_us"].as_f64() > Some(0.0), "{v}");
        assert!(r[side]["ticks"].as_u64() > Some(0), "{v}");
    }
    assert!(v["p50_ratio_median"].as_f64() > Some(0.0), "{v}");
}
