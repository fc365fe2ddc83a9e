//! Hosts that share no memory: two network namespaces joined by a veth pair, each process
//! started in its own mount namespace with private tmpfs `/dev/shm` and `/tmp`, so the world's
//! host and the robots' host can only talk through `swarm-bridge` over Zenoh (TCP on the veth
//! pair's addresses, which exist nowhere else). Needs root (CI runs as root); elsewhere every
//! test prints why it skipped. Namespaces are removed by a guard even when a test fails. One
//! test lets a foreign Zenoh peer (this test process, on host b's network) flood the bridges'
//! keys during a split hunt; one has the world host's bridge take each next tick on its
//! Zenoh thread (`HFC_BRIDGE_TICK_SPIN=follow`); the last runs `swarm bench bridge` once (it
//! makes its own namespaces).

mod common;

use common::*;
use hfc_bridge::netns::Hosts;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_layout::header::SENDER_WORLD;
use shm_layout::{
    LAYOUT_VERSION, MapInfo, Obstacle, OracleTarget, RobotSlot, RobotState, Service, WorldTick,
};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::Wait;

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
    let expected = sim_hash(seed, &["--hunters", "4"]);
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
fn a_split_hunt_whose_zenoh_thread_takes_the_next_tick_keeps_the_hash() {
    let Some(hosts) = hosts_or_skip("a_split_hunt_with_follow", "f") else {
        return;
    };
    let id = unique_id("netnsfollow");
    let seed = "4";
    let expected = sim_hash(seed, &["--hunters", "4"]);
    let stats = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{id}-a.json"));
    let _ = std::fs::remove_file(&stats);
    // A spin that does not depend on the host being idle, so the spin always runs.
    let extra = ["--seed", seed, "--wait", "spin-then-block:200"];
    let spawn = |ns: &str, world: bool| {
        let a = argv("swarm-launch", &host_args(&id, world, &extra));
        let mut c = Hosts::command(ns, &kept_dirs(), &a[0], &a[1..]);
        c.env(hfc_bridge::role::TICK_SPIN_ENV, "follow")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if world {
            c.env(hfc_bridge::role::STATS_ENV, &stats);
        }
        c.spawn().expect("spawn on host")
    };
    let robots = spawn(&hosts.b, false);
    let world = spawn(&hosts.a, true);
    let v = finish(world, robots);
    assert_eq!(v["finished"], true, "{v}");
    assert_eq!(v["deadline_misses"], 0, "{v}");
    assert_eq!(
        v["trajectory_hash"], expected,
        "split hunt with the tick taken on the Zenoh thread differs from `swarm sim`: {v}"
    );
    let text = std::fs::read_to_string(&stats).expect("the world host's bridge statistics");
    let s: serde_json::Value = serde_json::from_str(&text).expect("statistics JSON");
    // Each tick's last remote answer started a spin (whether the tick came within it
    // depends on the machine's load).
    let spins = s["followed"].as_u64().unwrap_or(0) + s["not_followed"].as_u64().unwrap_or(0);
    assert!(
        spins > 0,
        "the Zenoh thread never spun for the next tick: {s}"
    );
    let _ = std::fs::remove_file(&stats);
}

#[test]
fn a_robots_host_with_another_seed_or_config_refuses_with_exit_2_naming_the_flag() {
    let Some(hosts) = hosts_or_skip("a_robots_host_with_another_seed", "m") else {
        return;
    };
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).expect("temp dir");
    let other_config = dir.path().join("other.toml");
    std::fs::write(&other_config, "[hfc]\nlambda = 3.0\n").expect("config");
    let other_config = other_config.display().to_string();
    for (extra, flag) in [
        (vec!["--seed", "4"], "--seed"),
        (
            vec!["--seed", "3", "--config", other_config.as_str()],
            "--config",
        ),
    ] {
        let id = unique_id("netnsmismatch");
        // The world paced so that it is still there when the refusal comes.
        let world = on_host(
            &hosts.a,
            &argv(
                "swarm-launch",
                &host_args(&id, true, &["--seed", "3", "--rate", "50"]),
            ),
        );
        let robots = on_host(
            &hosts.b,
            &argv("swarm-launch", &host_args(&id, false, &extra)),
        );
        let r = wait_output(robots, LONG);
        let why = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{flag}: {why}");
        assert!(
            why.contains(&format!("runs {flag} ")) && why.contains("refused to join"),
            "{flag}: {why}"
        );
        // SIGINT: the world's launcher stops its hunt and cleans up.
        signal(world.id() as i64, libc::SIGINT);
        let w = wait_output(world, LONG);
        assert!(matches!(w.status.code(), Some(0 | 130)), "{:?}", w.status);
    }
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

/// How long the foreign peer floods, and how often (one message per key per round).
const ROGUE_FOR: Duration = Duration::from_secs(3);
const ROUND: Duration = Duration::from_millis(4);
/// Host b's bridge also listens (so the foreign peer can reach it too).
const PORT_B: u16 = 7448;

/// A Zenoh peer that is no bridge of the swarm: from a thread moved into network namespace
/// `ns`, it connects to `endpoints` and, for [`ROGUE_FOR`], puts on every key the bridges
/// forward, and on keys of the swarm they do not: odd rounds fully random bytes (random length,
/// random or no attachment), even rounds a well-formed message whose header claims a live
/// sender (robot `round % 4`, or the world) under an origin marker of its own. Returns the
/// messages put per key.
fn foreign_peer(ns: &str, endpoints: Vec<String>, id: &str, seed: u64) -> BTreeMap<String, u64> {
    use std::os::fd::AsRawFd;
    let (ns, id) = (ns.to_string(), id.to_string());
    let peer = std::thread::spawn(move || {
        let netns = std::fs::File::open(format!("/run/netns/{ns}")).expect("netns file");
        // SAFETY: moves this thread only (the fd is open for the call); the Zenoh runtime's
        // threads, made from here, inherit its network namespace.
        let moved = unsafe { libc::setns(netns.as_raw_fd(), libc::CLONE_NEWNET) };
        assert_eq!(moved, 0, "setns: {}", std::io::Error::last_os_error());
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", "\"peer\"").expect("mode");
        c.insert_json5("scouting/multicast/enabled", "false")
            .expect("scouting");
        // The bridges' transport (`hfc_bridge` sets it): a peer on another one is not
        // even let in, and this one must be, to try its messages.
        c.insert_json5("transport/unicast/lowlatency", "true")
            .expect("lowlatency");
        c.insert_json5("transport/unicast/qos/enabled", "false")
            .expect("qos");
        c.insert_json5(
            "connect/endpoints",
            &serde_json::to_string(&endpoints).unwrap(),
        )
        .expect("endpoints");
        let session = zenoh::open(c).wait().expect("zenoh session");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let key = |s| hfc_bridge::wire::key_of(&id, s).expect("key");
        let keys = [
            key(Service::WorldTick),
            key(Service::RobotState),
            key(Service::Map),
            key(Service::OracleTarget),
            // Of the swarm, but forwarded by no bridge: another layout's tick, transitions.
            format!("hfc/{id}/v{}/world/tick", LAYOUT_VERSION + 1),
            key(Service::Transition),
        ];
        let marker = hfc_bridge::wire::origin_marker(rng.random());
        let mut sent: BTreeMap<String, u64> = BTreeMap::new();
        let start = Instant::now();
        let mut round = 0u64;
        // Give the connections a moment: a put before them goes nowhere.
        std::thread::sleep(Duration::from_millis(300));
        while start.elapsed() < ROGUE_FOR {
            round += 1;
            let claims = round.is_multiple_of(2);
            for (k, key) in keys.iter().enumerate() {
                let (bytes, attachment): (Vec<u8>, Option<Vec<u8>>) = if claims {
                    let robot = (round / 2 % 4) as u32;
                    let bytes = match k {
                        0 | 4 => {
                            let mut t: WorldTick = random(&mut rng);
                            claim(&mut t.header, SENDER_WORLD, &mut rng);
                            t.robot_count = rng.random_range(0..=8);
                            let slots: Vec<RobotSlot> =
                                (0..t.robot_count).map(|_| random(&mut rng)).collect();
                            hfc_bridge::wire::tick_to_bytes(&t, &slots)
                        }
                        1 | 5 => {
                            let mut r: RobotState = random(&mut rng);
                            claim(&mut r.header, robot, &mut rng);
                            bytemuck::bytes_of(&r).to_vec()
                        }
                        2 => {
                            let mut m: MapInfo = random(&mut rng);
                            claim(&mut m.header, SENDER_WORLD, &mut rng);
                            let obstacles: Vec<Obstacle> =
                                (0..3).map(|_| random(&mut rng)).collect();
                            m.obstacle_count = obstacles.len() as u32;
                            hfc_bridge::wire::map_to_bytes(&m, &obstacles)
                        }
                        _ => {
                            let mut o: OracleTarget = random(&mut rng);
                            claim(&mut o.header, SENDER_WORLD, &mut rng);
                            bytemuck::bytes_of(&o).to_vec()
                        }
                    };
                    (bytes, Some(marker.to_vec()))
                } else {
                    let mut bytes = vec![0u8; rng.random_range(0..2048)];
                    rng.fill_bytes(&mut bytes);
                    let attachment = rng.random_bool(0.5).then(|| {
                        let mut a = vec![0u8; 12];
                        rng.fill_bytes(&mut a);
                        a
                    });
                    (bytes, attachment)
                };
                let mut put = session.put(key.as_str(), bytes);
                if let Some(a) = attachment {
                    put = put.attachment(a);
                }
                put.wait().expect("put");
                *sent.entry(key.clone()).or_default() += 1;
            }
            std::thread::sleep(ROUND);
        }
        let _ = session.close().wait();
        sent
    });
    peer.join().expect("foreign peer")
}

/// The refusals of this host's bridge in a `swarm-ctl status`.
fn bridge_drops(status: &serde_json::Value) -> serde_json::Value {
    status["refused"]
        .as_array()
        .and_then(|r| r.iter().find(|r| r["sender"] == "bridge").cloned())
        .map(|r| r["drops"].clone())
        .unwrap_or_else(|| panic!("no refusals of the bridge in {status}"))
}

#[test]
fn a_foreign_zenoh_peer_cannot_stop_or_bend_a_split_hunt() {
    let Some(hosts) = hosts_or_skip("a_foreign_zenoh_peer", "z") else {
        return;
    };
    let id = unique_id("netnsrogue");
    let seed = "3";
    let expected = sim_hash(seed, &["--hunters", "4"]);
    // Paced so that the hunt outlasts the flood.
    let extra = ["--seed", seed, "--rate", "20"];
    let world = on_host(
        &hosts.a,
        &argv("swarm-launch", &host_args(&id, true, &extra)),
    );
    let listen_b = format!("tcp/{}:{PORT_B}", Hosts::ADDR_B);
    let mut b_extra = extra.to_vec();
    b_extra.extend(["--zenoh-listen", listen_b.as_str()]);
    let robots = on_host(
        &hosts.b,
        &argv("swarm-launch", &host_args(&id, false, &b_extra)),
    );
    let (wpid, rpid) = (world.id(), robots.id());
    let tick = || {
        entry(&status_in(wpid, &id), "world", 0)["last_tick"]
            .as_u64()
            .unwrap_or(0)
    };
    assert!(wait_until(LONG, || tick() > 10), "the split hunt runs");
    let endpoints = vec![format!("tcp/{}:{PORT}", Hosts::ADDR_A), listen_b.clone()];
    let sent = foreign_peer(&hosts.b, endpoints, &id, 21);
    eprintln!("foreign peer's messages per key: {sent:?}");
    let on_a = bridge_drops(&status_in(wpid, &id));
    let on_b = bridge_drops(&status_in(rpid, &id));
    eprintln!("refused by the world host's bridge: {on_a}");
    eprintln!("refused by the robots host's bridge: {on_b}");
    // Each host refused what it runs itself, what came without a bridge's marker, and what
    // claimed a remote sender bound to the real bridge.
    for (host, drops) in [("world", &on_a), ("robots", &on_b)] {
        for reason in ["NotForwarded", "Unmarked", "Impostor"] {
            assert!(
                drops[reason].as_u64() > Some(0),
                "{host} host's bridge refused nothing as {reason}: {drops}"
            );
        }
    }
    let v = finish(world, robots);
    assert_eq!(v["finished"], true, "{v}");
    assert_eq!(v["deadline_misses"], 0, "{v}");
    assert_eq!(v["restarts"], serde_json::json!([0, 0, 0, 0]), "{v}");
    assert_eq!(
        v["trajectory_hash"], expected,
        "the foreign peer changed the split hunt: {v}"
    );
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
    // The split hunt's own count of robots given up on (none, or the hash would differ).
    assert_eq!(r["split"]["deadline_misses"], 0, "{v}");
    assert!(r["variants"][0]["stderr_when_differs"].is_null(), "{v}");
    assert!(v["p50_ratio_median"].as_f64() > Some(0.0), "{v}");
}
