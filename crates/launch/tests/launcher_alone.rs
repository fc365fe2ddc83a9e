//! The launcher needs nothing but itself: a copy of `swarm-launch` alone in an empty
//! directory, run from another working directory, starts every process kind from its own
//! executable (the shipped policy inside it), names them by role, and hunts exactly like
//! `swarm sim`.

use hfc_core::config::Config;
use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What `swarm sim --hunters 4 --seed SEED --json` prints: the same library call.
fn sim_summary(seed: u64) -> serde_json::Value {
    let cfg = Config::default();
    cfg.validate().unwrap();
    let summary = hfc_core::sim::run_hunt(&cfg, seed).unwrap();
    serde_json::to_value(summary).unwrap()
}

/// What of swarm `id` is left: its iceoryx2 nodes and services, a control token.
fn leftovers(id: &str) -> Vec<String> {
    let scope = hfc_runtime::ipc::SwarmScope::new(id).expect("scope");
    hfc_runtime::launch::token::swarm_residue(&scope).expect("iceoryx2 listing")
}

/// The names (`comm`, what `ps` and `top` show) of the children of `parent`.
fn child_names(parent: u32) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    let Ok(rd) = std::fs::read_dir("/proc") else {
        return names;
    };
    for e in rd.flatten() {
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        // "pid (comm) state ppid ...": the comm may hold spaces, the fields after ')' do not.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let mut rest = stat[close + 1..].split_whitespace();
        let ppid = rest.nth(1).and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(parent) {
            names.insert(stat[open + 1..close].to_string());
        }
    }
    names
}

#[test]
fn a_copied_launcher_alone_hunts_like_swarm_sim_and_names_its_processes() {
    let alone = tempfile::tempdir().unwrap();
    let elsewhere = tempfile::tempdir().unwrap();
    let launcher = alone.path().join("swarm-launch");
    std::fs::copy(env!("CARGO_BIN_EXE_swarm-launch"), &launcher).unwrap();
    assert_eq!(std::fs::read_dir(alone.path()).unwrap().count(), 1);

    let seed = 11;
    let id = format!("t{}-alone", std::process::id());
    let child = Command::new(&launcher)
        .args([
            "--hunters",
            "4",
            "--seed",
            &seed.to_string(),
            "--json",
            "--quiet",
        ])
        .args(["--rate", "400", "--swarm-id", &id])
        .current_dir(elsewhere.path())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let want: BTreeSet<String> = ["swarm-world", "swarm-robot 0", "swarm-robot 1"]
        .into_iter()
        .chain(["swarm-robot 2", "swarm-robot 3"])
        .map(String::from)
        .collect();
    let start = Instant::now();
    let mut seen = BTreeSet::new();
    while start.elapsed() < Duration::from_secs(60) && !want.is_subset(&seen) {
        seen.extend(child_names(child.id()));
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut child = child;
    let end = Instant::now() + Duration::from_secs(180);
    while child.try_wait().unwrap().is_none() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let swarm: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        want.is_subset(&seen),
        "children seen {seen:?}, want {want:?}"
    );
    let sim = sim_summary(seed);
    assert_eq!(sim["planner"], "maddpg");
    assert_eq!(swarm["trajectory_hash"], sim["trajectory_hash"]);
    assert_eq!(swarm["capture_iteration"], sim["capture_iteration"]);
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}
