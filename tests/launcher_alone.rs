//! The launcher needs nothing but itself: a copy of `swarm-launch` alone in an empty
//! directory, run from another working directory, starts every process kind from its own
//! executable (the shipped policy inside it), names them by role, and hunts exactly like
//! `swarm sim`.

mod common;

use common::{json_of, leftovers, run, unique_id, wait_output};
use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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

    let seed = "11";
    let id = unique_id("alone");
    let child = Command::new(&launcher)
        .args(["--hunters", "4", "--seed", seed, "--json", "--quiet"])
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
    let out = wait_output(child, Duration::from_secs(180));
    let swarm = json_of(&out);
    assert!(
        want.is_subset(&seen),
        "children seen {seen:?}, want {want:?}"
    );
    let sim = json_of(&run(
        "swarm",
        &["sim", "--hunters", "4", "--seed", seed, "--json"],
        Duration::from_secs(60),
    ));
    assert_eq!(sim["planner"], "maddpg");
    assert_eq!(swarm["trajectory_hash"], sim["trajectory_hash"]);
    assert_eq!(swarm["capture_iteration"], sim["capture_iteration"]);
    assert!(leftovers(&id).is_empty(), "{:?}", leftovers(&id));
}
