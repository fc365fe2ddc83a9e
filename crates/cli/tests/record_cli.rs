//! The recording commands of the real `swarm` binary: `sim --record`, `eval --record-dir` (one
//! verified recording per seed), `replay` (summary with the keys of `sim --json`, `--verify`
//! passes on a fresh recording and fails with exit 1 on one whose config was edited), and bad
//! input (exit 2, no panic).

mod common;

use common::{json_of, run};
use hfc_record::{self as record, RecordOptions};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

const T: Duration = Duration::from_secs(60);

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 temp path")
}

#[test]
fn replay_prints_the_same_summary_as_sim_and_verify_passes() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let sim = run(
        "swarm",
        &[
            "sim",
            "--seed",
            "5",
            "--scenario",
            "paper",
            "--json",
            "--record",
            p(&file),
        ],
        T,
    );
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let out = run("swarm", &["replay", p(&file), "--json", "--verify"], T);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sim_text = String::from_utf8_lossy(&sim.stdout).trim().to_string();
    let replay_text = String::from_utf8_lossy(&out.stdout).trim().to_string();
    // The summary part is the same text, byte for byte (keys and float text).
    assert!(
        replay_text.starts_with(&sim_text[..sim_text.len() - 1]),
        "{sim_text}\n{replay_text}"
    );
    let v = json_of(&out);
    assert_eq!(v["verify"]["matches"], true);
    assert_eq!(v["recording"]["complete"], true);
    assert_eq!(v["trajectory_hash"], json_of(&sim)["trajectory_hash"]);
}

/// Rewrite a recording with `edit` applied to its config (everything else as recorded).
fn with_edited_config(src: &Path, dst: &Path, edit: impl Fn(&mut hfc_core::config::Config)) {
    let rec = record::read(src).expect("read");
    let mut cfg = rec.config.clone();
    edit(&mut cfg);
    let mut meta: BTreeMap<String, String> = rec.metadata.clone();
    meta.insert("config".into(), toml::to_string(&cfg).unwrap());
    record::rewrite(&rec, meta, dst, RecordOptions::default()).expect("rewrite");
}

#[test]
fn verify_fails_on_a_recording_whose_config_was_edited() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let edited = dir.path().join("edited.mcap");
    let untouched = dir.path().join("copy.mcap");
    let sim = run("swarm", &["sim", "--seed", "8", "--record", p(&file)], T);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    // A faithful copy through the same path still verifies: the edit is what fails it.
    with_edited_config(&file, &untouched, |_| {});
    let ok = run("swarm", &["replay", p(&untouched), "--verify"], T);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    with_edited_config(&file, &edited, |c| c.target.step = 1.4);
    let out = run("swarm", &["replay", p(&edited), "--verify"], T);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not reproduce"), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("MISMATCH"));
}

#[test]
fn a_cut_short_recording_replays_with_a_warning_and_verifies_its_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let cfgfile = dir.path().join("long.toml");
    std::fs::write(
        &cfgfile,
        "[capture]\nmin_hunters = 4\nradius = 0.01\n[world]\nmax_iterations = 80\n",
    )
    .unwrap();
    let sim = run(
        "swarm",
        &[
            "sim",
            "--seed",
            "2",
            "--config",
            p(&cfgfile),
            "--record",
            p(&file),
        ],
        T,
    );
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let bytes = std::fs::read(&file).unwrap();
    let cut = dir.path().join("cut.mcap.partial");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = run("swarm", &["replay", p(&cut), "--json", "--verify"], T);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning") && err.contains("cut short"),
        "{err}"
    );
    let v = json_of(&out);
    assert_eq!(v["recording"]["complete"], false);
    assert_eq!(v["recording"]["final"], false);
    assert_eq!(v["verify"]["matches"], true);
    assert_eq!(v["verify"]["at_end"], false);
}

#[test]
fn bad_files_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    for args in [
        vec!["replay", p(&junk)],
        vec!["replay", "/nonexistent/file.mcap"],
        vec!["plot", p(&junk), "--out", p(dir.path())],
        vec!["plot", "--eval", p(&junk), "--out", p(dir.path())],
    ] {
        let out = run("swarm", &args, T);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    }
    let bad_dir = dir.path().join("file-not-dir");
    std::fs::write(&bad_dir, b"x").unwrap();
    let out = run("swarm", &["sim", "--record", p(&bad_dir.join("x.mcap"))], T);
    assert_ne!(out.status.code(), Some(0));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

#[test]
fn eval_record_dir_writes_one_verified_recording_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let rd = dir.path().join("recs");
    let eval = run(
        "swarm",
        &[
            "eval",
            "--episodes",
            "3",
            "--seed",
            "5",
            "--json",
            "--record-dir",
            p(&rd),
        ],
        T,
    );
    assert!(
        eval.status.success(),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let e = json_of(&eval);
    let mut names: Vec<String> = std::fs::read_dir(&rd)
        .unwrap()
        .map(|f| f.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["seed-5.mcap", "seed-6.mcap", "seed-7.mcap"]);
    let mut captured = 0;
    for seed in 5..8u64 {
        let file = rd.join(format!("seed-{seed}.mcap"));
        let out = run("swarm", &["replay", p(&file), "--json", "--verify"], T);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v = json_of(&out);
        assert_eq!(v["seed"], seed);
        assert_eq!(v["recording"]["complete"], true);
        assert_eq!(v["verify"]["matches"], true);
        // The recorded hunt is the hunt `swarm sim` runs for that seed.
        let sim = run("swarm", &["sim", "--seed", &seed.to_string(), "--json"], T);
        assert_eq!(v["trajectory_hash"], json_of(&sim)["trajectory_hash"]);
        captured += u64::from(v["captured"] == true);
    }
    assert_eq!(e["captured"], captured, "{e}");
}

/// `tests/data/format1-seed4.mcap` was written by format 1 (every channel JSON; made with
/// `swarm sim --seed 4 --scenario paper --record FILE` and `[world] max_iterations = 8` at
/// commit 493c828). The reader still reads it whole, and `swarm replay` prints its summary.
#[test]
fn a_format_1_recording_still_reads_and_replays() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/format1-seed4.mcap");
    let rec = record::read(&file).expect("a format-1 recording reads");
    assert_eq!(rec.format_version, 1);
    assert!(rec.complete, "{:?}", rec.warnings);
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    assert_eq!(rec.seed, 4);
    assert_eq!(rec.frames.len(), 45);
    for (i, f) in rec.frames.iter().enumerate() {
        assert_eq!(f.world.tick, i as u64);
        assert_eq!(f.world.slots.len(), 4);
        assert!(f.target.is_some(), "tick {i}");
        // Four decisions per tick, none for the final one (the hunt was over).
        let robots = f.robots.as_ref().expect("robot states").robots.len();
        assert_eq!(robots, if i < 44 { 4 } else { 0 }, "tick {i}");
    }
    let last = rec.final_summary().expect("final summary");
    assert_eq!(last.summary.trajectory_hash, "f4aa1ed67b665659");
    let out = run("swarm", &["replay", p(&file), "--json"], T);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    assert_eq!(v["trajectory_hash"], "f4aa1ed67b665659");
    assert_eq!(v["recording"]["ticks_recorded"], 45);
}
