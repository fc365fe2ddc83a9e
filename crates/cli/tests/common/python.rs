//! Python virtual environments under `target/` for the tests that run Python code: created on
//! first use from a pinned requirements file (`python3 -m venv`, then `pip install -r`), kept
//! while the requirements are the same, rebuilt when they change. Concurrent tests (and test
//! binaries) creating the same environment wait for each other on a lock file. A failure to
//! create one fails the test with pip's output: these tests are part of the suite, not optional.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The directory under which the environments live: `<target>/python/`.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("target dir")
        .join("python")
}

/// The Python interpreter of environment `name` built from `requirements` (created or
/// updated now if needed).
pub fn venv(name: &str, requirements: &Path) -> PathBuf {
    let root = root();
    std::fs::create_dir_all(&root).expect("create target/python");
    let dir = root.join(name);
    let python = dir.join("bin").join("python");
    let wanted = std::fs::read(requirements)
        .unwrap_or_else(|e| panic!("read {}: {e}", requirements.display()));
    let stamp = dir.join(".hfc-requirements");
    let lock = std::fs::File::create(root.join(format!("{name}.lock"))).expect("lock file");
    // SAFETY: flock(2) on a descriptor this function owns; released when `lock` is dropped.
    unsafe {
        libc::flock(std::os::fd::AsRawFd::as_raw_fd(&lock), libc::LOCK_EX);
    }
    if python.exists() && std::fs::read(&stamp).is_ok_and(|s| s == wanted) {
        return python;
    }
    let _ = std::fs::remove_dir_all(&dir);
    let interpreter = std::env::var("HFC_PYTHON").unwrap_or_else(|_| "python3".into());
    run(
        Command::new(&interpreter).args(["-m", "venv"]).arg(&dir),
        "create the venv",
    );
    run(
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(requirements),
        "pip install",
    );
    let tmp = dir.join(".hfc-requirements.tmp");
    std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(&wanted))
        .expect("write stamp");
    std::fs::rename(&tmp, &stamp).expect("stamp");
    drop(lock);
    python
}

fn run(cmd: &mut Command, what: &str) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run {cmd:?}: {e} (set HFC_PYTHON?)"));
    assert!(
        out.status.success(),
        "{what} failed ({:?}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
