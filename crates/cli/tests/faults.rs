//! The fault suite: real processes misbehaving on purpose (switched on by the HFC_FAULT_*
//! environment knobs of `hfc_runtime::swarm::fault`), rogue messages from a process that opens
//! the swarm's services directly, and bad files. Every test ends by checking that nothing of
//! its swarm id is left in shared memory.

mod common;

use common::*;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);

/// A hunt paced to wall-clock time (about 5 s for seed 0), slow enough for the test to act
/// on it while it runs even on a loaded machine.
fn base_args(id: &str, seed: &str) -> Vec<String> {
    paced_args(id, seed, "50")
}

/// `base_args` at `rate` ticks per second.
fn paced_args(id: &str, seed: &str, rate: &str) -> Vec<String> {
    [
        "--swarm-id",
        id,
        "--json",
        "--quiet",
        "--seed",
        seed,
        "--rate",
        rate,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn launch_env(args: &[String], env: &[(&str, &str)]) -> std::process::Child {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    spawn_env("swarm-launch", &a, env)
}

fn finish(child: std::process::Child, id: &str) -> (serde_json::Value, String) {
    finish_launch(child, id, LONG)
}

#[test]
fn robot_sigkill_restarts_cleanly_without_gaps_in_the_others() {
    let id = unique_id("fkill");
    let child = launch_env(&base_args(&id, "0"), &[]);
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(20)
    ));
    let victim = entry(&status(&id), "robot", 1);
    signal(victim["pid"].as_i64().expect("pid"), libc::SIGKILL);
    let (v, stderr) = finish(child, &id);
    assert!(!stderr.contains("ExceedsMax"), "{stderr}");
    assert_eq!(v["restarts"][1], 1);
    assert_eq!(v["finished"], true);
    assert_eq!(v["recovery_ms"].as_array().map(Vec::len), Some(1), "{v}");
    for k in [0, 2, 3] {
        assert_eq!(v["sequence_gaps"][k], 0, "robot {k} lost messages: {v}");
    }
}

#[test]
fn a_hung_robot_is_marked_lost_and_rejoins_after_sigcont() {
    let id = unique_id("fhang");
    // 20 ticks/s: the hunt (~200-250 ticks) outlasts the hang, the 10 ticks without the robot
    // and its rejoin by many seconds even on a loaded machine.
    let args = paced_args(&id, "0", "20");
    let child = launch_env(&args, &[("HFC_FAULT_ROBOT", "1:0:hang-after=15")]);
    assert!(
        wait_until(LONG, || entry(&status(&id), "robot", 1)["alive"] == false),
        "robot 1 marked lost while stopped"
    );
    // The hunt goes on without it.
    let t0 = entry(&status(&id), "world", 0)["last_tick"]
        .as_u64()
        .unwrap_or(0);
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(t0 + 10)
    ));
    let pid = entry(&status(&id), "robot", 1)["pid"]
        .as_i64()
        .expect("pid");
    signal(pid, libc::SIGCONT);
    assert!(
        wait_until(LONG, || entry(&status(&id), "robot", 1)["alive"] == true),
        "robot 1 rejoined"
    );
    let (v, _) = finish(child, &id);
    assert_eq!(v["restarts"][1], 0, "rejoined, not restarted");
    assert!(v["deadline_misses"].as_u64() >= Some(3));
    assert_eq!(v["finished"], true);
}

#[test]
fn a_robot_hung_past_the_health_timeout_is_killed_and_restarted() {
    let id = unique_id("fhealth");
    let (_dir, cfg) = config_file("[swarm]\nhealth_timeout_ms = 500\n");
    let mut args = paced_args(&id, "0", "20");
    args.extend(["--config".to_string(), cfg]);
    // Generation 0 of robot 1 stops itself (SIGSTOP) after 15 ticks and never continues.
    let child = launch_env(&args, &[("HFC_FAULT_ROBOT", "1:0:hang-after=15")]);
    let (v, stderr) = finish(child, &id);
    assert_eq!(v["restarts"][1], 1, "killed once and restarted: {v}");
    assert!(stderr.contains("health timeout"), "{stderr}");
    assert_eq!(v["finished"], true, "{v}");
    assert_eq!(v["given_up"], serde_json::json!([]), "{v}");
}

#[test]
fn a_robot_sending_nan_is_dropped_and_goes_lost_without_stalling_the_hunt() {
    let id = unique_id("fnan");
    let child = launch_env(
        &base_args(&id, "0"),
        &[("HFC_FAULT_ROBOT", "1:0:nan-after=20")],
    );
    let (v, _) = finish(child, &id);
    assert!(v["drops"]["NonFinite"].as_u64() > Some(0), "{v}");
    // It answered every tick (badly): nobody waited for a deadline on it.
    assert_eq!(v["deadline_misses"], 0, "{v}");
    assert_eq!(v["finished"], true, "{v}");
}

#[test]
fn world_killed_mid_snapshot_resumes_from_the_last_complete_one() {
    let id = unique_id("fsnap");
    let child = launch_env(
        &base_args(&id, "0"),
        &[("HFC_FAULT_WORLD", "0:crash-in-snapshot=6")],
    );
    let (v, _) = finish(child, &id);
    assert_eq!(v["world_restarts"], 1, "{v}");
    assert_eq!(
        v["restarts"],
        serde_json::json!([0, 0, 0, 0]),
        "robots did not crash-loop"
    );
    assert_eq!(v["finished"], true);
    assert_eq!(v["captured"], true);
}

#[test]
fn a_crash_looping_robot_is_given_up_while_the_rest_hunts_on() {
    let id = unique_id("fstorm");
    let (_dir, cfg) = config_file(
        "[swarm]\nmax_restarts = 3\nrestart_window_s = 20.0\nbackoff_initial_ms = 10\nbackoff_max_ms = 40\n",
    );
    let mut args = base_args(&id, "1");
    args.extend(["--config".to_string(), cfg]);
    let child = launch_env(&args, &[("HFC_FAULT_ROBOT", "2:*:crash-after=0")]);
    let (v, _) = finish(child, &id);
    assert_eq!(v["given_up"], serde_json::json!([2]), "{v}");
    assert_eq!(v["restarts"][2], 3);
    assert_eq!(v["finished"], true, "the others kept hunting");
}

#[test]
fn launcher_sigkill_takes_its_children_and_a_new_launch_cleans_up() {
    let id = unique_id("flaunch");
    let child = launch_env(&base_args(&id, "2"), &[]);
    assert!(wait_until(LONG, || status(&id)["processes"]
        .as_array()
        .is_some_and(|p| p.len() == 5)));
    let pids: Vec<i64> = status(&id)["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .filter_map(|p| p["pid"].as_i64())
        .collect();
    let launcher = child.id();
    // Its run directory (config, world snapshots), which a SIGKILLed launcher cannot remove.
    let run_dir = std::env::temp_dir().join(format!("hfc-swarm-{id}-{launcher}"));
    assert!(run_dir.is_dir(), "{}", run_dir.display());
    signal(launcher as i64, libc::SIGKILL);
    let _ = wait_output(child, LONG);
    assert!(run_dir.is_dir(), "still there after the kill");
    assert!(
        wait_until(Duration::from_secs(20), || pids
            .iter()
            .all(|p| !process_exists(*p))),
        "no child outlives the launcher"
    );
    // Same swarm id again: dead nodes are cleaned and the hunt runs normally.
    let out = run(
        "swarm-launch",
        &["--swarm-id", &id, "--json", "--quiet", "--seed", "2"],
        LONG,
    );
    let v = json_of(&out);
    assert_eq!(v["trajectory_hash"], sim_hash("2", &[]));
    assert!(
        !run_dir.exists(),
        "the new launch removed the killed one's run directory"
    );
    // No shared-memory segment of the swarm's services survives. Known limit, seen only under
    // heavy load: a node of the SIGKILLed run can stay listed in a state iceoryx2 cannot clean
    // (its 3 node-monitor files and the 16-byte node counter stay); those are not data.
    let data: Vec<String> = leftovers(&id)
        .into_iter()
        .filter(|f| !f.contains("node_monitor") && !f.ends_with("global_mgmt"))
        .collect();
    assert!(data.is_empty(), "{data:?}");
}

#[test]
fn ctrl_c_kills_a_child_that_ignores_sigterm_after_the_grace_period() {
    let id = unique_id("fsigterm");
    let (_dir, cfg) = config_file("[swarm]\ngrace_ms = 300\n");
    let mut args = base_args(&id, "0");
    args.extend(["--config".to_string(), cfg]);
    let child = launch_env(&args, &[("HFC_FAULT_ROBOT", "1:*:ignore-sigterm")]);
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(10)
    ));
    let stubborn = entry(&status(&id), "robot", 1)["pid"]
        .as_i64()
        .expect("pid");
    signal(child.id() as i64, libc::SIGINT);
    let out = wait_output(child, LONG);
    assert_eq!(out.status.code(), Some(130));
    assert!(!process_exists(stubborn), "the stubborn robot was killed");
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

#[test]
fn a_second_robot_with_a_live_id_refuses_to_start() {
    let id = unique_id("fdup");
    // A hunt that cannot end by capture while the test runs.
    let (_dir, cfg) = config_file("[capture]\nradius = 0.001\n[world]\nmax_iterations = 1000\n");
    let mut args = base_args(&id, "0");
    args.extend(["--config".to_string(), cfg]);
    let child = launch_env(&args, &[]);
    assert!(wait_until(LONG, || status(&id)["processes"]
        .as_array()
        .is_some_and(|p| p.len() == 5)));
    let out = run(
        "swarm-robot",
        &["--swarm-id", &id, "--seed", "0", "--id", "1"],
        LONG,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already running"));
    let _ = run("swarm-ctl", &["--swarm-id", &id, "stop"], LONG);
    let _ = finish(child, &id);
}

#[test]
fn rogue_messages_are_dropped_as_impostors_and_change_nothing() {
    use hfc_runtime::ipc::{SwarmNode, SwarmScope};
    use shm_layout::{Header, RobotState, Service};
    let id = unique_id("frogue");
    // 10 ticks/s (seed 0's 174 ticks take about 17.4 s; the pace does not change the
    // trajectory).
    let child = launch_env(&paced_args(&id, "0", "10"), &[]);
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(10)
    ));
    {
        let scope = SwarmScope::new(&id).expect("scope");
        let node = SwarmNode::create(&scope, "rogue").expect("node");
        let publisher = node
            .publisher::<RobotState>(Service::RobotState)
            .expect("publisher");
        let tick = entry(&status(&id), "world", 0)["last_tick"]
            .as_u64()
            .unwrap_or(0);
        let valid = RobotState {
            header: Header::new(0, 0, 1, 0),
            tick,
            pose: [5.0, 5.0],
            velocity: [0.5, 0.0],
            fitness: -1.0,
            pid: std::process::id(),
            ..RobotState::default()
        };
        type Spoil = Box<dyn Fn(&mut RobotState)>;
        let variants: Vec<Spoil> = vec![
            Box::new(|s| s.velocity = [f32::NAN, 0.0]),
            Box::new(|s| s.pose = [f32::INFINITY, 1.0]),
            Box::new(|s| s.pose = [55.0, 5.0]),
            Box::new(|s| s.velocity = [40.0, 0.0]),
            Box::new(|s| s.header.robot_id = 70),
            Box::new(|s| s.header.layout_version = 99),
            // Valid content, but a sequence number the real robot passed long ago.
            Box::new(|_| {}),
        ];
        for _round in 0..3 {
            for v in &variants {
                let mut s = valid;
                v(&mut s);
                publisher.send(&s).expect("send");
                // The world's buffer per publisher holds 4 states, and a world that blocks
                // between ticks drains it once per tick: one message per five ticks leaves
                // room for a world delayed by 20 ticks on a loaded host (one per 15 ms against
                // 20 ms ticks lost some on a loaded run, and one per 100 ms against 50 ms ticks
                // lost one beside three full test suites). The 21 messages take about 10.5 s
                // of seed 0's 17.4 s hunt (at 20 ticks/s its 8.7 s hunt ended before the last
                // three in a fresh-clone CI run).
                std::thread::sleep(Duration::from_millis(500));
            }
        }
    }
    // While the hunt runs, `swarm-ctl status` shows the world's counts by reason.
    let live = status(&id);
    assert!(
        live["world"]["drops"]["Impostor"].as_u64() > Some(0),
        "drops visible in swarm-ctl status: {live}"
    );
    let (v, _) = finish(child, &id);
    // This process is not the robot's (nor the launcher's child): every message it sent for
    // robot 0 is an impostor's, refused before any of its fields (NaN, outside the world, too
    // fast, a wrong layout, an old sequence number) was read; the 3 for robot 70 name no slot
    // at all. The content checks are the real robots' (the HFC_FAULT_* tests above) and the
    // unit tests' of `hfc_core::lockstep`.
    let drops = &v["drops"];
    assert_eq!(drops["Impostor"].as_u64(), Some(18), "{drops}");
    assert_eq!(drops["WrongId"].as_u64(), Some(3), "{drops}");
    for reason in [
        "NonFinite",
        "OutOfWorld",
        "TooFast",
        "WrongLayout",
        "RepeatedSequence",
    ] {
        assert!(
            drops[reason].is_null(),
            "{reason} read from a stranger: {drops}"
        );
    }
    assert_eq!(
        v["trajectory_hash"],
        sim_hash("0", &[]),
        "the rogue changed nothing"
    );
}

#[test]
fn a_bad_newest_snapshot_falls_back_to_the_previous_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let snap = dir.path().join("world.snapshot");
    let id = unique_id("fsnapfile");
    let run_world = |resume: bool| {
        let mut a = vec!["--swarm-id", id.as_str(), "--seed", "4", "--snapshot"];
        a.push(snap.to_str().expect("utf8"));
        if resume {
            a.push("--resume");
        }
        a.push("--startup-timeout-ms");
        a.push("200");
        a.push("--json");
        run("swarm-world", &a, LONG)
    };
    // A world with no robots writes snapshots while it waits them out.
    let out = run_world(false);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let prev = hfc_runtime::swarm::world_node::previous(&snap);
    assert!(snap.exists() && prev.exists());
    // Flip a byte in the newest: the world resumes from the previous one and says so.
    let mut bytes = std::fs::read(&snap).expect("read");
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x20;
    std::fs::write(&snap, &bytes).expect("write");
    let out = run_world(true);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("previous snapshot"), "{err}");
    // None readable (the newest, the previous and the durable one): a clear error naming the
    // file, exit 2 — never a silent fresh start.
    let durable = hfc_runtime::swarm::snapshot_writer::SnapshotFiles::of(&snap).durable;
    assert!(
        durable.exists(),
        "the first snapshot is also written durably"
    );
    for bad in [&snap, &prev, &durable] {
        std::fs::write(bad, b"garbage").expect("write");
    }
    let out = run_world(true);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("world.snapshot"), "{err}");
    // A world run without its launcher leaves iceoryx2's node counter: `swarm-ctl cleanup`.
    let out = run("swarm-ctl", &["--swarm-id", &id, "cleanup"], LONG);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}

/// The tick clock (`hfc_runtime::ipc::TickClock`) is the swarm's own file in /dev/shm: a
/// world killed with SIGKILL cannot remove it, so the next world started on the host (of any
/// swarm) does, once neither the killed world nor any robot it counted lives.
#[test]
fn a_killed_world_alone_leaves_its_clock_and_the_next_world_removes_it() {
    let killed = unique_id("fclockkill");
    let clock =
        hfc_runtime::ipc::TickClock::path_of(&hfc_runtime::ipc::SwarmScope::new(&killed).unwrap());
    // No robots: the world waits out their start-up allowance (30 s) at its first tick.
    let world = spawn(
        "swarm-world",
        &["--swarm-id", &killed, "--seed", "0", "--json"],
    );
    assert!(
        wait_until(LONG, || clock.exists()),
        "the world made no clock"
    );
    signal(world.id() as i64, libc::SIGKILL);
    let _ = wait_output(world, LONG);
    assert!(clock.exists(), "a SIGKILLed world cannot remove its clock");
    let next = unique_id("fclocknext");
    let out = run(
        "swarm-world",
        &[
            "--swarm-id",
            &next,
            "--seed",
            "0",
            "--startup-timeout-ms",
            "200",
            "--json",
        ],
        LONG,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !clock.exists(),
        "the next world left the killed one's clock {}",
        clock.display()
    );
    // Worlds run without a launcher leave iceoryx2's node records: `swarm-ctl cleanup`.
    for id in [&killed, &next] {
        let out = run("swarm-ctl", &["--swarm-id", id, "cleanup"], LONG);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(leftovers(id).is_empty(), "{id}: {:?}", leftovers(id));
    }
}

#[test]
fn shared_memory_of_a_swarm_is_owner_only_and_gone_after_the_hunt() {
    use std::os::unix::fs::PermissionsExt;
    let id = unique_id("fperm");
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).expect("temp dir");
    let listing = dir.path().join("left");
    // A /dev/shm and an iceoryx2 root of its own: every file in them is this swarm's.
    let Some(child) = in_private_shm(&argv("swarm-launch", &base_args(&id, "0")), &listing) else {
        return;
    };
    let shm = std::path::PathBuf::from(format!("/proc/{}/root/dev/shm", child.id()));
    let data_segments = || {
        std::fs::read_dir(&shm)
            .map(|rd| {
                rd.flatten()
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".data"))
                    .count()
            })
            .unwrap_or(0)
    };
    // The world's five publishers and one per robot.
    assert!(
        wait_until(LONG, || data_segments() >= 9),
        "the swarm's segments appear"
    );
    let mut checked = 0;
    for e in std::fs::read_dir(&shm).expect("shm").flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        // iceoryx2's node-id counter is created world-writable by design (its ids also carry
        // pid and time; every iceoryx2 application on a machine shares it); every segment
        // that holds swarm data is owner-only.
        if name.ends_with("global_mgmt") {
            continue;
        }
        let Ok(meta) = e.metadata() else { continue };
        let mode = meta.permissions().mode() & 0o777;
        assert_eq!(mode & 0o077, 0, "{name} has mode {mode:o}");
        checked += 1;
    }
    assert!(checked > 5, "found the swarm's segments ({checked})");
    let out = wait_output(child, LONG);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(json_of(&out)["finished"], true);
    // After the hunt: only the shared node-id counter, nothing under iceoryx2's root.
    let left = std::fs::read_to_string(&listing).expect("listing");
    let left: Vec<&str> = left.lines().collect();
    assert!(
        left.len() == 1
            && left[0].starts_with("/dev/shm/iox2_")
            && left[0].ends_with("global_mgmt"),
        "left behind: {left:?}"
    );
}
