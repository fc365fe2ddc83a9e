//! The planning env driving a policy plays what the policy plays as a planner: stepping
//! `PlanEnv` with `PlanEnv::policy_actions` on its own observations, with the env's
//! `train.observation` set to the policy's (safety filter included), moves every robot
//! exactly as the same policy's `MaddpgPlanner`s do on the same episode (the loop of
//! `swarm eval planner` and of a hunt), bit for bit.

use glam::Vec2;
use hfc_core::config::Config;
use hfc_core::planner::Planner;
use hfc_core::planner::maddpg::{MaddpgPlanner, shared_policy};
use hfc_python::plan::PlanEnv;
use std::path::PathBuf;

fn policy(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../policies")
        .join(name)
}

fn bits(v: &[Vec2]) -> Vec<(u32, u32)> {
    v.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect()
}

#[test]
fn policy_actions_in_the_env_move_robots_as_the_planner_does() {
    for file in [
        "planner.safetensors",
        "planner-path.safetensors",
        "planner-lateral.safetensors",
    ] {
        let mut cfg = Config::default();
        cfg.maddpg.policy = Some(policy(file));
        cfg.train.hunts = 4;
        cfg.train.observation = shared_policy(&cfg).expect("policy").spec.clone();
        cfg.validate().expect("config");
        for draw in 0..6 {
            let mut env = PlanEnv::new(cfg.clone(), 0, draw).expect("env");
            let mut reference = env.episode().clone();
            let n = env.n_agents();
            let mut planners: Vec<_> = (0..n).map(|_| MaddpgPlanner::from_config(&cfg)).collect();
            let (mut obs, mut act) = (vec![0.0; n * env.obs_dim()], vec![0.0; 2 * n]);
            let mut velocities = vec![Vec2::ZERO; n];
            while !env.episode().is_over() {
                env.observe_into(&mut obs);
                env.policy_actions(&obs, &mut act).expect("actions");
                env.step(&act).expect("step");
                for (i, v) in velocities.iter_mut().enumerate() {
                    *v = planners[i].velocity(&reference.planner_input(i));
                }
                reference.step(&velocities, &cfg.train.reward);
                assert_eq!(
                    bits(env.episode().poses()),
                    bits(reference.poses()),
                    "{file}, draw {draw}, tick {}",
                    reference.tick()
                );
            }
            assert_eq!(env.episode().contacts(), reference.contacts());
        }
    }
}
