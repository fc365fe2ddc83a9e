//! `swarm-launch --view` on a real pseudo-terminal (util-linux `script` provides it): the
//! view draws the swarm while the hunt runs, closes itself when the hunt ends, gives the
//! terminal back (leaves the alternate screen), and the summary follows; a `q` typed into the
//! view stops the hunt like Ctrl-C. Nothing of the swarm is left in shared memory.

mod common;

use common::*;
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);

/// `swarm-launch ARGS` under `script`, so its stdout is a terminal; `input` is typed into it.
fn under_pty(args: &[&str], input: Option<(&[u8], Duration)>) -> (Option<i32>, String) {
    // An 80×24 terminal (a fresh pty has no size).
    let cmd = std::iter::once("stty rows 24 cols 80; exec".to_string())
        .chain(argv("swarm-launch", args))
        .collect::<Vec<_>>()
        .join(" ");
    let mut child = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .env("TERM", "xterm")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("`script` (util-linux) runs");
    let mut stdin = child.stdin.take().expect("stdin");
    if let Some((bytes, after)) = input {
        std::thread::sleep(after);
        stdin.write_all(bytes).expect("type into the view");
        stdin.flush().expect("flush");
    }
    let out = wait_output(child, LONG);
    drop(stdin);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
fn the_view_runs_with_the_hunt_and_gives_the_terminal_back() {
    let id = unique_id("view");
    let (code, out) = under_pty(
        &["--view", "--swarm-id", &id, "--seed", "3", "--rate", "100"],
        None,
    );
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("(swarm-launch)"),
        "the view drew its title: {out}"
    );
    let leave = out.rfind("\x1b[?1049l").expect("left the alternate screen");
    let summary = out.find("trajectory hash").expect("summary printed");
    assert!(summary > leave, "summary after the terminal was restored");
    assert!(
        leftovers(&id).is_empty(),
        "left behind: {:?}",
        leftovers(&id)
    );
}

#[test]
fn q_in_the_view_stops_the_hunt() {
    let id = unique_id("viewq");
    // 5 ticks/s: ~50 s of hunt, stopped after 3 s by the key.
    let (code, out) = under_pty(
        &["--view", "--swarm-id", &id, "--seed", "3", "--rate", "5"],
        Some((b"q", Duration::from_secs(3))),
    );
    assert_eq!(code, Some(130), "{out}");
    assert!(out.contains("hunt not finished"), "{out}");
    assert!(
        leftovers(&id).is_empty(),
        "left behind: {:?}",
        leftovers(&id)
    );
}

#[test]
fn view_without_a_terminal_is_bad_input() {
    let out = run(
        "swarm-launch",
        &["--view", "--swarm-id", &unique_id("viewnotty")],
        LONG,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs a terminal"));
}
