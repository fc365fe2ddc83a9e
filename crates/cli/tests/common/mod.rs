//! Helpers for the integration tests that run the real binaries: a unique swarm id per test,
//! bounded waits, a check that nothing of a swarm is left in shared memory, and the rogue's
//! random messages.
#![allow(dead_code)]

pub mod python;

use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A swarm id no other test (or test run) uses.
pub fn unique_id(test: &str) -> String {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let short: String = test
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(20)
        .collect();
    format!("t{}-{n}-{short}", std::process::id())
}

/// The `swarm` tool. Every program the tests run is this one executable: the launcher as
/// `swarm launch`, `swarm-ctl` as `swarm ctl`, and the swarm's processes by their role names as
/// `argv[0]` (one executable runs every process kind, like `swarm-launch` does).
pub const SWARM: &str = env!("CARGO_BIN_EXE_swarm");

/// The program and leading arguments that run the workspace binary `name`.
pub fn invocation(name: &str) -> (&'static str, &'static [&'static str]) {
    match name {
        "swarm" | "swarm-world" | "swarm-robot" | "swarm-trainer" => (SWARM, &[]),
        "swarm-launch" => (SWARM, &["launch"]),
        "swarm-ctl" => (SWARM, &["ctl"]),
        other => panic!("unknown binary {other}"),
    }
}

/// A command running the workspace binary `name` (its own arguments still to add).
pub fn command(name: &str) -> Command {
    let (program, lead) = invocation(name);
    let mut cmd = Command::new(program);
    if name != "swarm" && lead.is_empty() {
        std::os::unix::process::CommandExt::arg0(&mut cmd, name);
    }
    cmd.args(lead);
    cmd
}

/// `name`'s program followed by its leading arguments and `args`, as one argument list (for
/// running it through another program: a shell, `ip netns exec`, `nsenter`).
pub fn argv<S: AsRef<str>>(name: &str, args: &[S]) -> Vec<String> {
    let (program, lead) = invocation(name);
    std::iter::once(program)
        .chain(lead.iter().copied())
        .chain(args.iter().map(AsRef::as_ref))
        .map(String::from)
        .collect()
}

/// Run a command to completion (bounded by `timeout`; killed past it).
pub fn run(name: &str, args: &[&str], timeout: Duration) -> Output {
    let child = command(name)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    wait_output(child, timeout)
}

/// Start a command in the background with piped output.
pub fn spawn(name: &str, args: &[&str]) -> Child {
    command(name)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn")
}

/// Wait for `child` at most `timeout`, then kill it; returns its output. Its pipes are read
/// while it runs, so a child that prints more than a pipe holds (an observer's JSON lines)
/// is not stalled on a full pipe.
pub fn wait_output(mut child: Child, timeout: Duration) -> Output {
    fn drain(
        pipe: Option<impl std::io::Read + Send + 'static>,
    ) -> std::thread::JoinHandle<Vec<u8>> {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut buf);
            }
            buf
        })
    }
    let (out, err) = (drain(child.stdout.take()), drain(child.stderr.take()));
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                let stderr = err.join().unwrap_or_default();
                panic!(
                    "timed out after {timeout:?}; stderr: {}",
                    String::from_utf8_lossy(&stderr)
                );
            }
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
    };
    Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

/// Waits (up to `timeout`) for a launch of swarm `id` to end; returns its JSON summary and its
/// stderr, after checking that nothing of the swarm is left in shared memory.
pub fn finish_launch(child: Child, id: &str, timeout: Duration) -> (serde_json::Value, String) {
    let out = wait_output(child, timeout);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let v = json_of(&out);
    assert!(leftovers(id).is_empty(), "left behind: {:?}", leftovers(id));
    (v, stderr)
}

/// The JSON lines a successful command printed, one value per line.
pub fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l:?}: {e}")))
        .collect()
}

/// The one JSON object a command printed.
pub fn json_of(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() || out.status.code() == Some(130),
        "status {:?}; stderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "bad JSON {text:?}: {e}; stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// `swarm-ctl --swarm-id ID status --json`, retried until the launcher answers (a launcher
/// still starting on a loaded machine may not have opened its control service yet; up to a
/// minute in all).
pub fn status(id: &str) -> serde_json::Value {
    let start = Instant::now();
    loop {
        let out = run(
            "swarm-ctl",
            &["--swarm-id", id, "--timeout-ms", "5000", "status", "--json"],
            Duration::from_secs(30),
        );
        let unanswered = !out.status.success()
            && String::from_utf8_lossy(&out.stderr).contains("answered within");
        if !unanswered || start.elapsed() > Duration::from_secs(60) {
            return json_of(&out);
        }
    }
}

/// The process entry of `kind`/`id` in a status.
pub fn entry(status: &serde_json::Value, kind: &str, id: u64) -> serde_json::Value {
    status["processes"]
        .as_array()
        .and_then(|ps| {
            ps.iter()
                .find(|p| p["kind"] == kind && p["id"] == id)
                .cloned()
        })
        .unwrap_or_else(|| panic!("no {kind} {id} in {status}"))
}

/// Poll `cond` every 20 ms until it holds or `timeout` passes.
pub fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// What of swarm `id` is left: its iceoryx2 nodes and services, a control token.
pub fn leftovers(id: &str) -> Vec<String> {
    let scope = hfc_runtime::ipc::SwarmScope::new(id).expect("scope");
    hfc_runtime::launch::token::swarm_residue(&scope).expect("iceoryx2 listing")
}

/// Runs `argv` in a mount namespace of its own with private tmpfs `/dev/shm` and
/// `/tmp/iceoryx2`, so that every iceoryx2 file there is the program's; once it exits, the
/// files left there are listed, one path per line, into `listing` (outside both mounts).
/// Needs root (CI runs as root): `None`, after printing why, where mounting is refused. The
/// child's pid is the namespace's shell, so `/proc/<pid>/root/dev/shm` shows its segments.
pub fn in_private_shm(argv: &[String], listing: &std::path::Path) -> Option<Child> {
    const SCRIPT: &str = "mount -t tmpfs -o mode=1777 tmpfs /dev/shm || exit 97
mkdir -p /tmp/iceoryx2 && mount -t tmpfs -o mode=1777 tmpfs /tmp/iceoryx2 || exit 97
\"$@\"; code=$?
find /dev/shm /tmp/iceoryx2 -type f > \"$HFC_TEST_LISTING\"
exit $code";
    let probe = Command::new("unshare")
        .args(["--mount", "--propagation", "private"])
        .args(["sh", "-c", "mount -t tmpfs tmpfs /dev/shm"])
        .stderr(Stdio::null())
        .status();
    if !probe.is_ok_and(|s| s.success()) {
        eprintln!("SKIPPED: cannot mount a private /dev/shm here (needs root and unshare)");
        return None;
    }
    Some(
        Command::new("unshare")
            .args([
                "--mount",
                "--propagation",
                "private",
                "sh",
                "-c",
                SCRIPT,
                "sh",
            ])
            .args(argv)
            .env("HFC_TEST_LISTING", listing)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn unshare"),
    )
}

/// SIGKILL / SIGINT a pid.
pub fn signal(pid: i64, sig: i32) {
    // SAFETY: kill(2) on a pid this test observed.
    unsafe {
        libc::kill(pid as i32, sig);
    }
}

/// Stops a launcher if the test panics before it is finished: a panicking test drops its
/// `Child` without waiting, and the orphaned launcher would go on with closed pipes (its
/// children then fail on every write to stderr, and are restarted, again and again). Hold one
/// while a launcher runs: `let _guard = StopOnPanic::new(&launcher);`.
pub struct StopOnPanic(u32);

impl StopOnPanic {
    pub fn new(launcher: &Child) -> StopOnPanic {
        StopOnPanic(launcher.id())
    }
}

impl Drop for StopOnPanic {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            return;
        }
        // SIGINT: the launcher stops its hunt and removes the swarm's resources; SIGKILL if
        // it is still there after a while (nothing here may panic again).
        signal(self.0 as i64, libc::SIGINT);
        let start = Instant::now();
        while process_exists(self.0 as i64) && start.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(50));
        }
        signal(self.0 as i64, libc::SIGKILL);
    }
}

/// Start a command in the background with extra environment variables.
pub fn spawn_env(name: &str, args: &[&str], env: &[(&str, &str)]) -> Child {
    let mut cmd = command(name);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.spawn().expect("spawn")
}

/// Write a config file into a fresh temp dir; returns the dir guard and the path.
pub fn config_file(toml: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("config.toml");
    std::fs::write(&path, toml).expect("write config");
    let p = path.to_str().expect("utf8").to_string();
    (dir, p)
}

/// Whether process `pid` still exists (a zombie counts as gone).
pub fn process_exists(pid: i64) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            !s.rsplit(')')
                .next()
                .unwrap_or("")
                .trim_start()
                .starts_with('Z')
        })
        .unwrap_or(false)
}

/// A value of `T` with every byte random (a rogue's message).
pub fn random<T: bytemuck::Pod>(rng: &mut rand_chacha::ChaCha8Rng) -> T {
    use rand::RngCore;
    let mut v = T::zeroed();
    rng.fill_bytes(bytemuck::bytes_of_mut(&mut v));
    v
}

/// Sets a header that claims sender `id` of generation 0, this layout, a random sequence.
pub fn claim(h: &mut shm_layout::Header, id: u32, rng: &mut rand_chacha::ChaCha8Rng) {
    use rand::Rng;
    h.layout_version = shm_layout::LAYOUT_VERSION;
    h.robot_id = id;
    h.generation = 0;
    h.sequence = rng.random();
}

/// The `trajectory_hash` of `swarm sim --seed SEED` with `extra` flags: the in-process
/// reference a multi-process hunt must reproduce.
pub fn sim_hash(seed: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["sim", "--json", "--seed", seed];
    args.extend_from_slice(extra);
    json_of(&run("swarm", &args, Duration::from_secs(180)))["trajectory_hash"].clone()
}
