//! The Python package: `pip install ./python` (maturin building crates/python) into a virtual
//! environment under `target/` with pinned packages (`python/requirements-test.txt`: maturin,
//! PettingZoo, Gymnasium, numpy, pytest), then the package's pytest suite (`python/tests`:
//! PettingZoo's `parallel_api_test` and `parallel_seed_test` on `hunt_v0` and `plan_v0`, bad
//! keyword arguments, seeding, `VecHunt` against single envs, the `swarm sim` equivalence).
//! A failing install or test fails this test with pip's or pytest's output.
//!
//! The build reuses this workspace's target directory (`CARGO_TARGET_DIR`) and release
//! profile, so a warm build only compiles and links hfc-python; the package is installed
//! without build isolation (maturin comes from the pinned environment, nothing is fetched).

mod common;

use common::python;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repo root")
}

/// The workspace's target directory (`<target>/tmp` is this test's `CARGO_TARGET_TMPDIR`).
fn target_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("target dir")
        .to_path_buf()
}

fn check(what: &str, out: &Output) {
    assert!(
        out.status.success(),
        "{what} failed ({:?}):\n--- stdout\n{}\n--- stderr\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn with_venv_path(cmd: &mut Command, python: &Path) {
    // maturin's build hook runs the `maturin` executable: the one of the venv.
    let bin = python.parent().expect("venv bin");
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut dirs = vec![bin.to_path_buf()];
    dirs.extend(std::env::split_paths(&path));
    cmd.env("PATH", std::env::join_paths(dirs).expect("PATH"));
}

#[test]
fn pip_install_then_pytest() {
    let repo = repo();
    let t0 = Instant::now();
    let python = python::venv("hfc-package", &repo.join("python/requirements-test.txt"));
    let venv_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let mut pip = Command::new(&python);
    pip.current_dir(&repo)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "--no-build-isolation",
            "--no-deps",
            "--force-reinstall",
            "./python",
        ])
        .env("CARGO_TARGET_DIR", target_dir());
    with_venv_path(&mut pip, &python);
    check("pip install ./python", &pip.output().expect("run pip"));
    let install_s = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let mut pytest = Command::new(&python);
    pytest.current_dir(&repo).args([
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "python/tests",
    ]);
    let out = pytest.output().expect("run pytest");
    check("pytest python/tests", &out);
    let pytest_s = t2.elapsed().as_secs_f64();
    eprintln!(
        "python_package: venv {venv_s:.1} s, pip install ./python {install_s:.1} s, \
         pytest {pytest_s:.1} s: {}",
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .last()
            .unwrap_or("")
    );
}
