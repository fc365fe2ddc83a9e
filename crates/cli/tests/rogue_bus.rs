//! The bus fuzz suite: while a paced hunt runs, this test process — a stranger to the swarm,
//! not started by its launcher — opens the swarm's services through iceoryx2 like any other
//! program could, and publishes random samples on every service a swarm process subscribes
//! to: fully random bytes, and random bytes under a header that claims a live sender (robot 1
//! of generation 0, the world, the trainer, the launcher). The hunt must end as `swarm sim`
//! ends it (same `trajectory_hash`), with no process lost or restarted, and with the rogue's
//! samples counted as dropped by reason.

mod common;

use common::*;
use hfc_runtime::ipc::{SwarmNode, SwarmScope};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_layout::header::{SENDER_CONTROL, SENDER_LAUNCHER, SENDER_WORLD};
use shm_layout::{
    ControlReply, ControlRequest, MapInfo, Obstacle, OracleTarget, PolicyWeights, RobotSlot,
    RobotState, Service, TargetState, Transition, WorldHealth, WorldTick,
};
use std::time::{Duration, Instant};

const LONG: Duration = Duration::from_secs(180);

/// Most slots in a rogue world tick.
const ROGUE_SLOTS: usize = 64;

/// How long the rogue publishes, and how often (one sample per service per round).
const ROGUE_FOR: Duration = Duration::from_secs(3);
const ROUND: Duration = Duration::from_millis(4);
/// How long the rogue of the long runs (`--ignored`) publishes.
const LONG_ROGUE_FOR: Duration = Duration::from_secs(120);
/// The long runs' hunt: 1500 iterations (15,000 ticks) without a capture, which at 100 ticks/s
/// outlasts [`LONG_ROGUE_FOR`].
const LONG_HUNT: &str = "[world]\nmax_iterations = 1500\n[capture]\nradius = 0.001\n";

/// A hunt of `seed` paced at `rate` ticks per second, with `extra` flags.
fn launch(id: &str, seed: &str, rate: &str, extra: &[&str]) -> std::process::Child {
    let mut a = vec![
        "--swarm-id",
        id,
        "--json",
        "--quiet",
        "--seed",
        seed,
        "--rate",
        rate,
    ];
    a.extend_from_slice(extra);
    spawn("swarm-launch", &a)
}

/// Which services the rogue floods.
#[derive(Clone, Copy)]
struct Targets {
    hunt: bool,
    oracle: bool,
    training: bool,
}

/// Publishes random samples on the chosen services of swarm `id` for `duration`; returns
/// the number sent per service.
fn flood(id: &str, targets: Targets, seed: u64, duration: Duration) -> Vec<(&'static str, u64)> {
    let scope = SwarmScope::new(id).expect("scope");
    let node = SwarmNode::create(&scope, "rogue").expect("rogue node");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut counts: Vec<(&'static str, u64)> = Vec::new();
    let count = |counts: &mut Vec<(&'static str, u64)>, name: &'static str| match counts
        .iter_mut()
        .find(|(n, _)| *n == name)
    {
        Some((_, c)) => *c += 1,
        None => counts.push((name, 1)),
    };
    // Slices of up to ROGUE_SLOTS: longer than the hunt's four, without making the rogue's
    // tick segment as large as a 1024-robot world's.
    let tick = node
        .slice_publisher_sized::<RobotSlot, WorldTick>(Service::WorldTick, ROGUE_SLOTS)
        .expect("tick");
    let state = node
        .publisher::<RobotState>(Service::RobotState)
        .expect("state");
    let map = node
        .slice_publisher_sized::<Obstacle, MapInfo>(Service::Map, 8)
        .expect("map");
    let target = node
        .publisher::<TargetState>(Service::TargetState)
        .expect("target");
    let health = node
        .publisher::<WorldHealth>(Service::WorldHealth)
        .expect("health");
    let request = node
        .publisher::<ControlRequest>(Service::ControlRequest)
        .expect("request");
    let reply = node
        .publisher::<ControlReply>(Service::ControlReply)
        .expect("reply");
    let oracle = targets.oracle.then(|| {
        node.publisher::<OracleTarget>(Service::OracleTarget)
            .expect("oracle")
    });
    let transition = targets.training.then(|| {
        node.publisher::<Transition>(Service::Transition)
            .expect("transition")
    });
    let weights = targets.training.then(|| {
        node.slice_publisher::<f32, PolicyWeights>(Service::PolicyWeights { robot_id: 1 })
            .expect("weights")
    });
    let start = Instant::now();
    let mut round = 0u64;
    while start.elapsed() < duration {
        round += 1;
        // Odd rounds: all bytes random; even rounds: a header claiming a live sender.
        let claims = round.is_multiple_of(2);
        if targets.hunt {
            let mut t: WorldTick = random(&mut rng);
            let mut s: RobotState = random(&mut rng);
            let mut m: MapInfo = random(&mut rng);
            let mut g: TargetState = random(&mut rng);
            let mut h: WorldHealth = random(&mut rng);
            let mut q: ControlRequest = random(&mut rng);
            let mut r: ControlReply = random(&mut rng);
            if claims {
                claim(&mut t.header, SENDER_WORLD, &mut rng);
                claim(&mut s.header, 1, &mut rng);
                claim(&mut m.header, SENDER_WORLD, &mut rng);
                claim(&mut g.header, SENDER_WORLD, &mut rng);
                claim(&mut h.header, SENDER_WORLD, &mut rng);
                claim(&mut q.header, SENDER_CONTROL, &mut rng);
                claim(&mut r.header, SENDER_LAUNCHER, &mut rng);
                // Every kind of request, with a guessed token.
                q.kind = rng.random_range(0..4);
                q.robot_id = rng.random_range(0..4);
                t.done = 1;
            }
            let obstacles: Vec<Obstacle> = (0..rng.random_range(0..8))
                .map(|_| random(&mut rng))
                .collect();
            // As many slots as the tick claims, or a random count (a malformed tick).
            let slot_count = if rng.random_bool(0.5) {
                (t.robot_count as usize).min(ROGUE_SLOTS)
            } else {
                rng.random_range(0..ROGUE_SLOTS)
            };
            let slots: Vec<RobotSlot> = (0..slot_count).map(|_| random(&mut rng)).collect();
            tick.send(&t, &slots).expect("send");
            state.send(&s).expect("send");
            map.send(&m, &obstacles).expect("send");
            target.send(&g).expect("send");
            health.send(&h).expect("send");
            request.send(&q).expect("send");
            reply.send(&r).expect("send");
            for name in [
                "world/tick",
                "robot/state",
                "map",
                "target",
                "health",
                "control/request",
                "control/reply",
            ] {
                count(&mut counts, name);
            }
        }
        if let Some(p) = &oracle {
            let mut o: OracleTarget = random(&mut rng);
            if claims {
                claim(&mut o.header, SENDER_WORLD, &mut rng);
            }
            p.send(&o).expect("send");
            count(&mut counts, "oracle");
        }
        if let (Some(tp), Some(wp)) = (&transition, &weights) {
            let mut x: Transition = random(&mut rng);
            let mut w: PolicyWeights = random(&mut rng);
            if claims {
                claim(&mut x.header, 1, &mut rng);
                claim(&mut w.header, 1, &mut rng);
                w.version = rng.random_range(1..1_000_000);
            }
            let flat: Vec<f32> = (0..rng.random_range(0..4096))
                .map(|_| f32::from_bits(rng.random()))
                .collect();
            tp.send(&x).expect("send");
            wp.send(&w, &flat).expect("send");
            count(&mut counts, "transition");
            count(&mut counts, "weights");
        }
        std::thread::sleep(ROUND);
    }
    counts
}

/// Waits until the world of swarm `id` is past tick `n`.
fn wait_for_tick(id: &str, n: u64) {
    assert!(
        wait_until(LONG, || entry(&status(id), "world", 0)["last_tick"]
            .as_u64()
            > Some(n)),
        "the hunt never reached tick {n}"
    );
}

fn finish(child: std::process::Child, id: &str) -> (serde_json::Value, String) {
    finish_launch(child, id, LONG)
}

fn assert_nothing_lost(v: &serde_json::Value, stderr: &str) {
    assert_eq!(v["finished"], true, "{v}; stderr: {stderr}");
    assert_eq!(v["restarts"], serde_json::json!([0, 0, 0, 0]), "{v}");
    assert_eq!(v["world_restarts"], 0, "{v}");
    assert_eq!(v["early_exits"], serde_json::json!([0, 0, 0, 0]), "{v}");
    assert_eq!(v["given_up"], serde_json::json!([]), "{v}");
}

#[test]
fn random_samples_on_every_hunt_service_change_nothing() {
    let id = unique_id("rogue-hunt");
    let child = launch(&id, "0", "30", &[]);
    wait_for_tick(&id, 10);
    let sent = flood(
        &id,
        Targets {
            hunt: true,
            oracle: true,
            training: false,
        },
        1,
        ROGUE_FOR,
    );
    eprintln!("rogue samples sent per service: {sent:?}");
    // While the hunt goes on, status shows what the world refused.
    let live = status(&id);
    assert!(
        live["world"]["drops"]["Impostor"].as_u64() > Some(0),
        "{live}"
    );
    // ... and what every robot and the launcher refused.
    let refused = live["refused"].as_array().cloned().unwrap_or_default();
    for sender in ["robot 0", "robot 1", "robot 2", "robot 3", "launcher"] {
        let r = refused
            .iter()
            .find(|r| r["sender"] == sender)
            .unwrap_or_else(|| panic!("no refusals of {sender} in {live}"));
        assert!(r["drops"]["Impostor"].as_u64() > Some(0), "{r}");
    }
    let (v, stderr) = finish(child, &id);
    assert_nothing_lost(&v, &stderr);
    assert!(v["drops"]["Impostor"].as_u64() > Some(0), "{}", v["drops"]);
    assert!(
        stderr.contains("refused a control request without this launcher's token"),
        "{stderr}"
    );
    assert_eq!(
        v["trajectory_hash"],
        sim_hash("0", &[]),
        "the rogue changed the hunt"
    );
}

#[test]
fn random_oracle_messages_do_not_bend_the_reference_strategy() {
    let id = unique_id("rogue-oracle");
    let child = launch(&id, "3", "10", &["--strategy", "greedy-oracle"]);
    wait_for_tick(&id, 5);
    flood(
        &id,
        Targets {
            hunt: false,
            oracle: true,
            training: false,
        },
        2,
        ROGUE_FOR,
    );
    let (v, stderr) = finish(child, &id);
    assert_nothing_lost(&v, &stderr);
    assert_eq!(
        v["trajectory_hash"],
        sim_hash("3", &["--strategy", "greedy-oracle"])
    );
}

#[test]
fn random_transitions_and_weights_reach_neither_trainer_nor_robot() {
    let id = unique_id("rogue-train");
    let dir = tempfile::tempdir().expect("tempdir");
    let train_dir = dir.path().join("train");
    let child = launch(
        &id,
        "0",
        "30",
        &["--train", "--train-dir", train_dir.to_str().expect("utf8")],
    );
    wait_for_tick(&id, 10);
    flood(
        &id,
        Targets {
            hunt: false,
            oracle: false,
            training: true,
        },
        3,
        ROGUE_FOR,
    );
    let (v, stderr) = finish(child, &id);
    assert_nothing_lost(&v, &stderr);
    assert_eq!(v["trainer_restarts"], 0, "{v}");
    let drops = &v["trainer"]["drops"];
    assert!(
        drops["Impostor"].as_u64() > Some(0),
        "trainer drops: {drops}"
    );
    assert!(
        !stderr.contains("weights version"),
        "a robot looked at the rogue's weights: {stderr}"
    );
}

/// The long-run config, then `extra`, in the test's temporary directory.
fn long_hunt_config(id: &str, extra: &str) -> std::path::PathBuf {
    let path = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{id}.toml"));
    std::fs::write(&path, format!("{LONG_HUNT}{extra}")).expect("config");
    path
}

/// Minutes of every hunt service and the oracle at once, on a hunt of the reference strategy
/// paced at 100 ticks/s (`cargo test --release --test rogue_bus -- --ignored`; figures in
/// RELIABILITY.md).
#[test]
#[ignore = "two and a half minutes; run for RELIABILITY.md"]
fn a_long_flood_of_every_hunt_service_changes_nothing() {
    let id = unique_id("rogue-long");
    let cfg = long_hunt_config(&id, "");
    let cfg = cfg.to_str().expect("utf8");
    let strategy = ["--strategy", "greedy-oracle", "--config", cfg];
    let started = Instant::now();
    let child = launch(&id, "4", "100", &strategy);
    wait_for_tick(&id, 10);
    let sent = flood(
        &id,
        Targets {
            hunt: true,
            oracle: true,
            training: false,
        },
        4,
        LONG_ROGUE_FOR,
    );
    eprintln!("rogue samples sent per service: {sent:?}");
    let live = status(&id);
    eprintln!("world drops: {}", live["world"]["drops"]);
    eprintln!("refused: {}", live["refused"]);
    let (v, stderr) = finish(child, &id);
    eprintln!(
        "hunt of {} ticks in {:.1} s",
        v["ticks"],
        started.elapsed().as_secs_f64()
    );
    assert_nothing_lost(&v, &stderr);
    assert_eq!(v["deadline_misses"], 0, "{v}");
    assert_eq!(
        v["trajectory_hash"],
        sim_hash("4", &strategy),
        "the rogue changed the hunt"
    );
}

/// Minutes of transitions and weights from a stranger during online training.
#[test]
#[ignore = "two and a half minutes; run for RELIABILITY.md"]
fn a_long_flood_of_the_training_services_reaches_neither_trainer_nor_robot() {
    let id = unique_id("rogue-longtrain");
    // A learner small enough to update, and so to publish weights, within seconds.
    let learner = "[train.learner]\nbatch_size = 32\nlearning_starts = 64\nupdate_every = 2\n";
    let cfg = long_hunt_config(&id, learner);
    let dir = tempfile::tempdir().expect("tempdir");
    let train_dir = dir.path().join("train");
    let child = launch(
        &id,
        "4",
        "100",
        &[
            "--config",
            cfg.to_str().expect("utf8"),
            "--train",
            "--train-dir",
            train_dir.to_str().expect("utf8"),
        ],
    );
    wait_for_tick(&id, 10);
    let sent = flood(
        &id,
        Targets {
            hunt: false,
            oracle: false,
            training: true,
        },
        5,
        LONG_ROGUE_FOR,
    );
    eprintln!("rogue samples sent per service: {sent:?}");
    let (v, stderr) = finish(child, &id);
    assert_nothing_lost(&v, &stderr);
    assert_eq!(v["trainer_restarts"], 0, "{v}");
    eprintln!("trainer drops: {}", v["trainer"]["drops"]);
    eprintln!(
        "trainer: {} updates, {} joint transitions, weights version {}",
        v["trainer"]["updates"], v["trainer"]["joints"], v["trainer"]["weights_version"]
    );
    assert!(v["trainer"]["drops"]["Impostor"].as_u64() > Some(0), "{v}");
    // The real trainer's weights kept flowing meanwhile.
    assert!(v["trainer"]["weights_version"].as_u64() > Some(0), "{v}");
    assert!(
        !stderr.contains("weights version"),
        "a robot looked at the rogue's weights: {stderr}"
    );
}
