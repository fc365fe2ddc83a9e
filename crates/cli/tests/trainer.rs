//! Online training in a real swarm: `swarm-launch --train` runs the world, the robots and
//! `swarm-trainer` as processes. The trainer's status file (in `--train-dir`) and the
//! launcher's JSON say what it joined, dropped, learned and which weights each robot runs;
//! its checkpoints are read back through the library. Every test uses its own swarm id and
//! temp dir and ends by checking that nothing of the swarm is left in shared memory.

mod common;

use common::*;
use hfc_learn::list_checkpoints;
use hfc_runtime::trainer::status::{TrainerStatus, read_status};
use std::path::Path;
use std::time::Duration;

const LONG: Duration = Duration::from_secs(120);

/// A hunt that never ends by itself (a capture radius nobody reaches, no iteration limit to
/// speak of) and a learner small enough to update within a second of transitions.
const CONFIG: &str = r#"
[world]
max_iterations = 100000
[capture]
radius = 0.01
[train.learner]
batch_size = 32
learning_starts = 64
update_every = 2
buffer_capacity = 100000
"#;

fn launch(id: &str, cfg: &str, train_dir: &Path, env: &[(&str, &str)]) -> std::process::Child {
    launch_at(id, cfg, train_dir, "100", env)
}

fn launch_at(
    id: &str,
    cfg: &str,
    train_dir: &Path,
    rate: &str,
    env: &[(&str, &str)],
) -> std::process::Child {
    let dir = train_dir.to_str().expect("utf8");
    spawn_env(
        "swarm-launch",
        &[
            "--swarm-id",
            id,
            "--json",
            "--quiet",
            "--config",
            cfg,
            "--rate",
            rate,
            "--train",
            "--train-dir",
            dir,
            "--publish-every",
            "2",
            "--checkpoint-every",
            "10",
        ],
        env,
    )
}

fn trainer_status(dir: &Path) -> Option<TrainerStatus> {
    read_status(dir).ok()
}

/// Stops the swarm; returns the launcher's JSON and its stderr (the children's too).
fn stop(child: std::process::Child, id: &str) -> (serde_json::Value, String) {
    let out = run("swarm-ctl", &["--swarm-id", id, "stop"], LONG);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = wait_output(child, LONG);
    let v = json_of(&out);
    assert!(leftovers(id).is_empty(), "left behind: {:?}", leftovers(id));
    (v, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The step in a checkpoint name `maddpg-SSSS.json`.
fn step_of(path: &Path) -> u64 {
    let name = path
        .file_name()
        .expect("name")
        .to_string_lossy()
        .into_owned();
    name.trim_start_matches("maddpg-")
        .trim_end_matches(".json")
        .parse()
        .expect("step")
}

/// Every row of the newest checkpoint's replay buffer is a whole, finite joint transition,
/// and there are as many as the trainer joined.
fn assert_buffer_sound(dir: &Path, joints: u64) {
    // The buffer is in the replay log's files beside the checkpoint (hfc_trainer::replay_log).
    let replay = hfc_trainer::learner::newest_replay(dir).expect("a checkpoint's buffer loads");
    assert_eq!(replay.len() as u64, joints, "one row per joint transition");
    let rows = replay.contents().rows;
    let layout = replay.layout();
    assert_eq!(rows.obs.len(), rows.len * layout.joint_obs_dim());
    assert_eq!(rows.rewards.len(), rows.len * layout.n_agents());
    for v in [&rows.obs, &rows.actions, &rows.rewards, &rows.next_obs] {
        assert!(v.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn launch_train_joins_transitions_and_weights_reach_every_robot_even_a_restarted_one() {
    let id = unique_id("trjoin");
    let (tmp, cfg) = config_file(CONFIG);
    let train_dir = tmp.path().join("trainer");
    let child = launch(&id, &cfg, &train_dir, &[]);
    // Weights trained online reach every robot (versions > 0 are made by updates only).
    assert!(
        wait_until(LONG, || trainer_status(&train_dir).is_some_and(|s| s
            .robot_versions
            .len()
            == 4
            && s.robot_versions.iter().all(|&v| v >= 1))),
        "every robot runs trained weights: {:?}",
        trainer_status(&train_dir)
    );
    let victim = entry(&status(&id), "robot", 1);
    signal(victim["pid"].as_i64().expect("pid"), libc::SIGKILL);
    // The restarted robot (generation 1) gets the current weights from the history and runs
    // them from its next iteration on.
    assert!(
        wait_until(LONG, || trainer_status(&train_dir).is_some_and(|s| {
            s.robot_generations.get(1) == Some(&Some(1)) && s.robot_versions[1] >= 1
        })),
        "restarted robot 1 runs trained weights: {:?}",
        trainer_status(&train_dir)
    );
    let (v, stderr) = stop(child, &id);
    assert_eq!(v["restarts"][1], 1, "{v}");
    assert_eq!(v["trainer_restarts"], 0, "{v}");
    let t: TrainerStatus = serde_json::from_value(v["trainer"].clone()).expect("trainer status");
    assert!(
        t.finished,
        "clean stop with a final checkpoint: {t:?}\nstderr:\n{stderr}"
    );
    assert!(t.joints_this_run > 0 && t.updates_this_run > 0, "{t:?}");
    assert!(t.published_this_run > 0 && t.weights_version >= 1, "{t:?}");
    // The kill left ticks without robot 1: dropped as incomplete, never padded or rejected.
    assert!(t.join.dropped_incomplete >= 1, "{t:?}");
    assert_eq!(t.join.rejected, 0, "{t:?}");
    assert_eq!(t.join.joints, t.joints, "{t:?}");
    assert_buffer_sound(&train_dir, t.joints);
}

#[test]
fn trainer_sigkill_resumes_from_its_checkpoint_while_the_robots_keep_acting() {
    let id = unique_id("trkill");
    let (tmp, cfg) = config_file(CONFIG);
    let train_dir = tmp.path().join("trainer");
    let child = launch(&id, &cfg, &train_dir, &[]);
    assert!(
        wait_until(LONG, || trainer_status(&train_dir).is_some_and(|s| {
            s.checkpoints_this_run >= 2 && s.robot_versions.iter().all(|&v| v >= 1)
        })),
        "checkpoints written: {:?}",
        trainer_status(&train_dir)
    );
    let before = trainer_status(&train_dir).expect("status");
    let trainer = entry(&status(&id), "trainer", 0);
    signal(trainer["pid"].as_i64().expect("pid"), libc::SIGKILL);
    // Listed after the kill: the trainer may have completed one more checkpoint in between,
    // never fewer, so the restarted one must load this one or a newer one.
    let newest_before = step_of(&list_checkpoints(&train_dir).expect("list")[0].1);
    // The robots keep acting while the trainer is down or restarting.
    let t0 = entry(&status(&id), "world", 0)["last_tick"]
        .as_u64()
        .unwrap_or(0);
    assert!(wait_until(
        LONG,
        || entry(&status(&id), "world", 0)["last_tick"].as_u64() > Some(t0 + 20)
    ));
    assert!(
        wait_until(LONG, || trainer_status(&train_dir)
            .is_some_and(|s| s.generation == 1 && s.joints_this_run > 0)),
        "the restarted trainer runs: {:?}",
        trainer_status(&train_dir)
    );
    let after = trainer_status(&train_dir).expect("status");
    let from = after
        .start
        .resumed_from
        .clone()
        .expect("resumed, not fresh");
    assert!(after.start.skipped.is_empty(), "{after:?}");
    assert!(after.start.resumed_updates > 0, "{after:?}");
    assert!(
        step_of(&from) >= newest_before,
        "{from:?} older than {newest_before}"
    );
    assert_eq!(step_of(&from), after.start.resumed_joints);
    // Robots never went back to older weights.
    for (a, b) in after.robot_versions.iter().zip(&before.robot_versions) {
        assert!(a >= b, "{after:?} vs {before:?}");
    }
    let (v, _) = stop(child, &id);
    assert_eq!(v["trainer_restarts"], 1, "{v}");
    assert_eq!(v["restarts"], serde_json::json!([0, 0, 0, 0]), "{v}");
    let t: TrainerStatus = serde_json::from_value(v["trainer"].clone()).expect("trainer status");
    assert!(t.updates > t.updates_this_run, "updates continued: {t:?}");
    assert_buffer_sound(&train_dir, t.joints);
}

#[test]
fn trainer_killed_mid_checkpoint_loads_the_newest_complete_one() {
    let id = unique_id("trckpt");
    let (tmp, cfg) = config_file(CONFIG);
    let train_dir = tmp.path().join("trainer");
    // Generation 0 dies writing its second checkpoint.
    let child = launch(
        &id,
        &cfg,
        &train_dir,
        &[("HFC_FAULT_TRAINER", "0:crash-in-checkpoint=2")],
    );
    assert!(
        wait_until(LONG, || trainer_status(&train_dir)
            .is_some_and(|s| s.generation == 1 && s.joints_this_run > 0)),
        "the restarted trainer runs: {:?}",
        trainer_status(&train_dir)
    );
    let s = trainer_status(&train_dir).expect("status");
    let from = s.start.resumed_from.clone().expect("resumed, not fresh");
    assert_eq!(step_of(&from), s.start.resumed_joints);
    assert!(s.start.resumed_updates > 0, "{s:?}");
    assert!(
        s.start.skipped.is_empty(),
        "the partial one is not even listed: {s:?}"
    );
    let (v, stderr) = stop(child, &id);
    assert_eq!(v["trainer_restarts"], 1, "{v}");
    assert_eq!(v["restarts"], serde_json::json!([0, 0, 0, 0]), "{v}");
    // The checkpoint being written when it died is newer than the one resumed from.
    let killed_at: u64 = stderr
        .lines()
        .find_map(|l| l.split("checkpoint of step ").nth(1))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no fault report in {stderr}"));
    assert!(killed_at > step_of(&from), "{killed_at} vs {from:?}");
}

/// Regression test of issue 19: an update ran inside the receive loop, so the transitions
/// that arrived during it waited in the subscriber's buffer and those beyond it were lost.
/// Here every update is made a second slower than the machine makes it (`slow-update`) while
/// the swarm sends 500 ticks a second: an update inside the receive loop would lose about half
/// a second of every robot's transitions per update, ~25 % of them (an update is due every
/// 1000 joint transitions). Beside the receive loop nothing is lost.
#[test]
fn trainer_keeps_receiving_while_it_updates() {
    let id = unique_id("trslow");
    // The shared hunt and learner, with an update due only every 1000 joint transitions.
    let (tmp, cfg) = config_file(&CONFIG.replace("update_every = 2", "update_every = 1000"));
    let train_dir = tmp.path().join("trainer");
    let child = launch_at(
        &id,
        &cfg,
        &train_dir,
        "500",
        &[("HFC_FAULT_TRAINER", "*:slow-update=1000")],
    );
    assert!(
        wait_until(LONG, || trainer_status(&train_dir)
            .is_some_and(|s| s.updates_this_run >= 3)),
        "three slow updates: {:?}",
        trainer_status(&train_dir)
    );
    let (_, stderr) = stop(child, &id);
    let t = trainer_status(&train_dir).expect("final status");
    assert!(t.finished, "{t:?}\nstderr:\n{stderr}");
    assert!(t.updates_this_run >= 3, "{t:?}");
    let lost = t.lost_parts + 4 * t.learner_overflow;
    let fraction = lost as f64 / (t.received_parts + t.lost_parts).max(1) as f64;
    assert!(
        fraction < 0.01,
        "lost {lost} of {} transitions ({:.2} %): {t:?}",
        t.received_parts + t.lost_parts,
        100.0 * fraction
    );
    assert_eq!(t.learner_overflow, 0, "{t:?}");
    assert!(
        t.join.dropped_incomplete <= 4 + t.join.joints / 100,
        "{t:?}"
    );
    assert_buffer_sound(&train_dir, t.joints);
}

/// The robots' stored actions against what the actor they run does on the stored
/// observations: (agent rows, rows whose action is the actor's bit for bit).
fn actions_against_the_actor(dir: &Path) -> (usize, usize) {
    let actor = hfc_core::planner::maddpg::load_shipped()
        .expect("shipped policy")
        .actor;
    let replay = hfc_trainer::learner::newest_replay(dir).expect("a checkpoint's buffer loads");
    let rows = replay.contents().rows;
    let d = actor.obs_dim();
    let n = replay.layout().n_agents();
    let mut same = 0;
    for r in 0..rows.len {
        for i in 0..n {
            let obs = &rows.obs[(r * n + i) * d..(r * n + i + 1) * d];
            let a = actor.act(obs).expect("act");
            same += usize::from(rows.actions[(r * n + i) * 2..(r * n + i) * 2 + 2] == a[..]);
        }
    }
    (rows.len * n, same)
}

/// While they train, the robots add seeded exploration noise to their actor's actions
/// (`hfc_core::maddpg::exploration`), and only then: with σ = 0 every stored action is the
/// actor's own.
#[test]
fn training_robots_explore_with_the_noise_schedule_and_only_with_it() {
    for (name, noise, explores) in [
        (
            "trnoise0",
            "[train]\nnoise_start = 0.0\nnoise_end = 0.0\n",
            false,
        ),
        (
            "trnoise",
            "[train]\nnoise_start = 0.3\nnoise_end = 0.1\n",
            true,
        ),
    ] {
        let id = unique_id(name);
        // The actors held throughout: every robot runs the shipped actor.
        let (tmp, cfg) = config_file(&format!("{noise}{CONFIG}critic_warmup = 1000000\n"));
        let train_dir = tmp.path().join("trainer");
        let child = launch(&id, &cfg, &train_dir, &[]);
        assert!(
            wait_until(LONG, || trainer_status(&train_dir)
                .is_some_and(|s| s.joints_this_run >= 200)),
            "transitions joined: {:?}",
            trainer_status(&train_dir)
        );
        let (v, stderr) = stop(child, &id);
        let t: TrainerStatus =
            serde_json::from_value(v["trainer"].clone()).expect("trainer status");
        assert!(t.finished, "{t:?}\nstderr:\n{stderr}");
        assert!(t.updates_this_run > 0, "{t:?}");
        let (rows, same) = actions_against_the_actor(&train_dir);
        assert!(rows >= 800, "{rows}");
        if explores {
            assert!(
                same * 100 < rows,
                "{same} of {rows} actions are the actor's"
            );
        } else {
            assert_eq!(same, rows, "without noise every action is the actor's");
        }
    }
}
