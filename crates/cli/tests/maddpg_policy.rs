//! The shipped MADDPG policy as the binaries use it: `swarm sim --planner maddpg` and
//! `swarm-launch --planner maddpg` agree bit for bit; a missing, truncated or mismatched
//! policy file is bad input (exit 2) with the file named; `swarm eval planner` prints its
//! table as JSON next to the unchanged `swarm eval`.

mod common;

use common::*;
use hfc_core::planner::maddpg::{SHIPPED_SIDECAR, SHIPPED_WEIGHTS};
use std::path::{Path, PathBuf};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(180);

#[test]
fn sim_and_launch_give_the_same_hunt_with_maddpg() {
    for seed in ["3", "11"] {
        let args = ["--seed", seed, "--planner", "maddpg"];
        let mut a = vec!["sim", "--json"];
        a.extend_from_slice(&args);
        let sim = json_of(&run("swarm", &a, LONG));
        let id = unique_id(&format!("maddpg{seed}"));
        let mut l = vec!["--swarm-id", &id, "--json", "--quiet", "--hunters", "4"];
        l.extend_from_slice(&args);
        let swarm = json_of(&run("swarm-launch", &l, LONG));
        assert!(
            leftovers(&id).is_empty(),
            "left behind: {:?}",
            leftovers(&id)
        );
        assert_eq!(sim["planner"], "maddpg");
        for key in [
            "captured",
            "capture_iteration",
            "collisions",
            "trajectory_hash",
            "path_length",
        ] {
            assert_eq!(sim[key], swarm[key], "seed {seed}: {key} differs");
        }
    }
}

/// A copy of the shipped policy (weights and sidecar, as embedded) in `dir`.
fn copy_policy(dir: &Path) -> PathBuf {
    let dst = dir.join("copy.safetensors");
    std::fs::write(&dst, SHIPPED_WEIGHTS).unwrap();
    std::fs::write(dst.with_extension("json"), SHIPPED_SIDECAR).unwrap();
    dst
}

fn config_with(dir: &Path, policy: &Path) -> PathBuf {
    let cfg = dir.join("cfg.toml");
    let text = format!(
        "planner = \"maddpg\"\n[world]\nmax_iterations = 5\n[maddpg]\npolicy = {:?}\n",
        policy.to_string_lossy()
    );
    std::fs::write(&cfg, text).unwrap();
    cfg
}

fn refused(bin: &str, cfg: &Path, needle: &[&str]) {
    let cfg = cfg.to_string_lossy();
    let id = unique_id("badpolicy");
    let args: Vec<&str> = match bin {
        "swarm" => vec!["sim", "--config", &cfg],
        _ => vec!["--config", &cfg, "--swarm-id", &id, "--quiet"],
    };
    let out = run(bin, &args, LONG);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{bin}: {stderr}");
    for n in needle {
        assert!(stderr.contains(n), "{bin}: {n:?} not in {stderr}");
    }
}

#[test]
fn missing_truncated_or_mismatched_policy_files_are_bad_input_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    // A copy loads fine.
    let good = copy_policy(tmp.path());
    let out = run(
        "swarm",
        &[
            "sim",
            "--config",
            &config_with(tmp.path(), &good).to_string_lossy(),
        ],
        LONG,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let missing = tmp.path().join("missing.safetensors");
    refused(
        "swarm",
        &config_with(tmp.path(), &missing),
        &["missing.safetensors"],
    );

    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(&good, &bytes[..bytes.len() - 100]).unwrap();
    let cfg = config_with(tmp.path(), &good);
    refused("swarm", &cfg, &["copy.safetensors", "truncated"]);
    refused("swarm-launch", &cfg, &["copy.safetensors", "truncated"]);
    std::fs::write(&good, &bytes).unwrap();

    let sidecar = good.with_extension("json");
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&sidecar).unwrap()).unwrap();
    v["meta"]["layout_version"] = serde_json::json!(999);
    std::fs::write(&sidecar, serde_json::to_vec(&v).unwrap()).unwrap();
    refused("swarm", &cfg, &["copy.json", "layout version 999"]);

    // A policy trained on another observation (fewer rays) than its weights take.
    v["meta"]["layout_version"] = serde_json::json!(hfc_learn::OBS_LAYOUT_VERSION);
    v["meta"]["observation"]["rays"] = serde_json::json!(8);
    std::fs::write(&sidecar, serde_json::to_vec(&v).unwrap()).unwrap();
    refused("swarm", &cfg, &["copy.safetensors", "observation"]);
}

#[test]
fn eval_planner_reports_every_planner_and_plain_eval_still_works() {
    let out = run(
        "swarm",
        &[
            "eval",
            "planner",
            "--episodes",
            "6",
            "--seed",
            "2",
            "--json",
        ],
        LONG,
    );
    let v = json_of(&out);
    let planners = v["planners"].as_array().unwrap();
    let names: Vec<&str> = planners
        .iter()
        .map(|p| p["planner"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["maddpg", "apf", "straight"]);
    for p in planners {
        let s = p["success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&s), "{p}");
        assert!(p["contacts_per_episode"].as_f64().unwrap() >= 0.0);
        assert!(p.get("path_ratio").is_some());
        assert_eq!(p["trips"], 24);
    }
    let only = json_of(&run(
        "swarm",
        &[
            "eval",
            "planner",
            "--episodes",
            "6",
            "--seed",
            "2",
            "--planner",
            "apf",
            "--json",
        ],
        LONG,
    ));
    assert_eq!(only["planners"].as_array().unwrap().len(), 1);
    assert_eq!(
        only["planners"][0], planners[1],
        "the same episodes for every planner"
    );

    let hunts = json_of(&run(
        "swarm",
        &["eval", "--episodes", "3", "--seed", "0", "--json"],
        LONG,
    ));
    assert_eq!(hunts["episodes"], 3);
    assert!(hunts["capture_rate"].as_f64().is_some());
}

/// `policies/planner-residual.safetensors` acts as a residual on driving straight in the
/// simulator and in the robot processes alike, and the mode stored in its sidecar is what
/// makes it so: the same weights read as an absolute-mode policy drive another hunt.
#[test]
fn sim_and_launch_agree_with_a_residual_policy_and_the_mode_matters() {
    let tmp = tempfile::tempdir().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../policies");
    let weights = std::fs::read(shipped.join("planner-residual.safetensors")).unwrap();
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(shipped.join("planner-residual.json")).unwrap())
            .unwrap();
    assert_eq!(sidecar["meta"]["observation"]["action"], "residual");
    let residual = tmp.path().join("residual.safetensors");
    std::fs::write(&residual, &weights).unwrap();
    let mut v = sidecar.clone();
    v["weights_file"] = serde_json::json!("residual.safetensors");
    std::fs::write(
        residual.with_extension("json"),
        serde_json::to_vec(&v).unwrap(),
    )
    .unwrap();
    let cfg = config_with(tmp.path(), &residual);
    let cfg = cfg.to_string_lossy();
    let sim = json_of(&run(
        "swarm",
        &["sim", "--json", "--seed", "3", "--config", &cfg],
        LONG,
    ));
    let id = unique_id("residual3");
    let l = [
        "--swarm-id",
        &id,
        "--json",
        "--quiet",
        "--hunters",
        "4",
        "--seed",
        "3",
        "--config",
        &cfg,
    ];
    let swarm = json_of(&run("swarm-launch", &l, LONG));
    assert!(
        leftovers(&id).is_empty(),
        "left behind: {:?}",
        leftovers(&id)
    );
    for key in ["captured", "collisions", "trajectory_hash", "path_length"] {
        assert_eq!(sim[key], swarm[key], "{key} differs");
    }

    // The same weights without the stored mode: absolute, the default.
    let absolute = tmp.path().join("absolute.safetensors");
    std::fs::write(&absolute, &weights).unwrap();
    let mut v = sidecar;
    v["weights_file"] = serde_json::json!("absolute.safetensors");
    v["meta"]["observation"]
        .as_object_mut()
        .unwrap()
        .remove("action");
    std::fs::write(
        absolute.with_extension("json"),
        serde_json::to_vec(&v).unwrap(),
    )
    .unwrap();
    let sub = tmp.path().join("abs");
    std::fs::create_dir(&sub).unwrap();
    let cfg = config_with(&sub, &absolute);
    let other = json_of(&run(
        "swarm",
        &[
            "sim",
            "--json",
            "--seed",
            "3",
            "--config",
            &cfg.to_string_lossy(),
        ],
        LONG,
    ));
    assert_ne!(other["trajectory_hash"], sim["trajectory_hash"]);
}
