//! The hunt env driven by its own HFC brains replays `swarm sim` bit for bit
//! (`HuntEnv::hfc_commands` → `HuntEnv::step` against `hfc_core::sim::run_hunt`), for every
//! shipped policy: the learned planner's commands pass through the env exactly as a brain's
//! command passes to the world in the in-process loop, safety filter or not.

use hfc_core::config::{Config, PlannerKind};
use hfc_python::hunt::{HuntEnv, RewardWeights};
use std::path::PathBuf;

fn policy(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../policies")
        .join(name)
}

/// The env's summary hash after driving every hunter with its brain's command, and the
/// in-process hunt's.
fn replay(cfg: &Config, seed: u64) -> (String, String) {
    let mut env = HuntEnv::new(cfg.clone(), RewardWeights::default(), seed).expect("env");
    let mut actions = Vec::new();
    while !env.is_done() {
        actions.clear();
        for c in env.hfc_commands() {
            actions.extend_from_slice(&[c.velocity.x, c.velocity.y]);
        }
        env.step(&actions).expect("step");
    }
    let sim = hfc_core::sim::run_hunt(cfg, seed).expect("sim");
    (env.summary().trajectory_hash, sim.trajectory_hash)
}

#[test]
fn hfc_commands_replay_swarm_sim_with_every_shipped_policy() {
    for file in [
        "planner.safetensors",
        "planner-safe.safetensors",
        "planner-shared.safetensors",
        "planner-path.safetensors",
        "planner-lateral.safetensors",
    ] {
        for (hunters, targets, seed) in [(4, 1, 3), (8, 2, 1)] {
            let mut cfg = Config {
                planner: PlannerKind::Maddpg,
                hunters,
                ..Config::default()
            };
            cfg.maddpg.policy = Some(policy(file));
            cfg.target.count = targets;
            cfg.validate().expect("config");
            let (env, sim) = replay(&cfg, seed);
            assert_eq!(
                env, sim,
                "{file}, {hunters} hunters, {targets} targets, seed {seed}"
            );
        }
    }
}
