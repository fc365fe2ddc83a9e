//! `swarm train` as a real binary: a resumed run equals an uninterrupted one bit for bit, a
//! truncated newest checkpoint is skipped and the previous one resumes, and misuse of the
//! checkpoint directory is bad input (exit 2). Small networks and few environments keep each
//! run to a second or two.

mod common;

use common::*;
use hfc_learn::{OBS_LAYOUT_VERSION, list_checkpoints, load_latest};
use std::path::Path;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(300);

const TINY: &str = r#"
[world]
max_iterations = 20

[train]
envs = 3
hunts = 2
select_episodes = 4
checkpoint_every = 2
keep_checkpoints = 3

[train.learner]
batch_size = 16
buffer_capacity = 400
learning_starts = 64
update_every = 10
actor_hidden = [16]
critic_hidden = [16]
"#;

fn tiny_config(dir: &Path) -> String {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, TINY).unwrap();
    path.to_string_lossy().into_owned()
}

fn train(args: &[&str]) -> std::process::Output {
    let mut a = vec!["train", "--progress-every", "1000"];
    a.extend_from_slice(args);
    run("swarm", &a, LONG)
}

/// Every parameter of the newest checkpoint in `dir`, bit for bit, and its replay rows.
fn state_bits(dir: &Path) -> (Vec<(String, Vec<u32>)>, Vec<u32>) {
    let loaded = load_latest(dir, OBS_LAYOUT_VERSION).unwrap();
    let vars = loaded
        .learner
        .all_vars()
        .into_iter()
        .map(|(n, v)| {
            let vals: Vec<f32> = v.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
            (n, vals.into_iter().map(f32::to_bits).collect())
        })
        .collect();
    let rows = loaded.replay.unwrap().contents().rows;
    let replay = rows
        .obs
        .iter()
        .chain(&rows.rewards)
        .map(|v| v.to_bits())
        .collect();
    (vars, replay)
}

#[test]
fn n_updates_then_resume_to_n_plus_m_equals_n_plus_m_in_one_go() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path());
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let (a_s, b_s) = (a.to_string_lossy(), b.to_string_lossy());
    let whole = json_of(&train(&[
        "--config",
        &cfg,
        "--seed",
        "3",
        "--updates",
        "14",
        "--out",
        &a_s,
        "--json",
    ]));
    let first = json_of(&train(&[
        "--config",
        &cfg,
        "--seed",
        "3",
        "--updates",
        "6",
        "--out",
        &b_s,
        "--json",
        "--threads",
        "1",
    ]));
    assert!(first["updates"].as_u64().unwrap() < whole["updates"].as_u64().unwrap());
    let resumed = json_of(&train(&[
        "--resume",
        "--updates",
        "14",
        "--out",
        &b_s,
        "--json",
    ]));
    for key in ["updates", "env_steps", "rounds", "seed", "agent"] {
        assert_eq!(whole[key], resumed[key], "{key}");
    }
    assert_eq!(state_bits(&a), state_bits(&b), "weights or replay differ");
    // The policy file loads and matches across the two runs.
    let pa = hfc_core::planner::maddpg::load(&a.join("planner.safetensors")).unwrap();
    let pb = hfc_core::planner::maddpg::load(&b.join("planner.safetensors")).unwrap();
    assert_eq!(pa.actor, pb.actor);
    assert!(pb.meta.source.unwrap().contains("--resume"));
}

#[test]
fn a_truncated_newest_checkpoint_is_skipped_and_the_previous_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path());
    let out = tmp.path().join("run");
    let out_s = out.to_string_lossy();
    let o = train(&[
        "--config",
        &cfg,
        "--seed",
        "4",
        "--updates",
        "8",
        "--out",
        &out_s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cps = list_checkpoints(&out).unwrap();
    assert!(cps.len() >= 2, "{cps:?}");
    let (newest_step, newest) = cps[0].clone();
    let weights = newest.with_extension("safetensors");
    let bytes = std::fs::read(&weights).unwrap();
    std::fs::write(&weights, &bytes[..bytes.len() / 3]).unwrap();

    let o = train(&["--resume", "--updates", "12", "--out", &out_s, "--json"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let report = json_of(&o);
    let name = weights.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        stderr.contains("skipped") && stderr.contains(&name) && stderr.contains("truncated"),
        "{stderr}"
    );
    assert!(report["updates"].as_u64().unwrap() >= 12);
    // Training went on from the previous checkpoint and wrote newer ones.
    assert!(list_checkpoints(&out).unwrap()[0].0 > newest_step);
}

#[test]
fn misuse_of_the_checkpoint_directory_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path());
    let out = tmp.path().join("run");
    let out_s = out.to_string_lossy();
    // Nothing to resume.
    let o = train(&["--resume", "--out", &out_s]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = train(&[
        "--config",
        &cfg,
        "--seed",
        "1",
        "--updates",
        "2",
        "--out",
        &out_s,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A fresh run into a used directory, and a resume with another seed, are refused.
    let o = train(&[
        "--config",
        &cfg,
        "--seed",
        "1",
        "--updates",
        "2",
        "--out",
        &out_s,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    let o = train(&["--resume", "--seed", "2", "--updates", "4", "--out", &out_s]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seed"));
    // A bad [train] value names its key.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "[train.learner]\ngamma = 1.5\n").unwrap();
    let o = train(&["--config", &bad.to_string_lossy(), "--out", &out_s]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("train.learner.gamma"));
}
