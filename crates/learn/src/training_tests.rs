//! Whole-learner tests: the update learns a one-step task, and a checkpointed, resumed run is
//! bit-identical to an uninterrupted one.

use rand::Rng;

use super::checkpoint::{load_latest, save_checkpoint};
use super::config::{MaddpgConfig, Minibatch};
use super::layout::AgentLayout;
use super::replay::{ReplayBuffer, Transition};
use super::rng_state::{MaddpgRng, seeded_rng};
use super::update::Maddpg;

/// A standard normal sample (Box–Muller), for exploration noise.
fn gaussian(rng: &mut MaddpgRng) -> f32 {
    let u1: f32 = rng.random::<f32>().max(1e-7);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

fn uniform_obs(rng: &mut MaddpgRng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect()
}

/// Toy task: each agent observes 3 values; reward −‖a + 0.5·o[0..2]‖²; every step ends the
/// episode. The best action is −o[0..2]/2, with return 0.
fn reward(obs: &[f32], act: &[f32]) -> f32 {
    -(0..2).map(|k| (act[k] + 0.5 * obs[k]).powi(2)).sum::<f32>()
}

/// Mean return of the deterministic policies over fixed evaluation observations.
fn eval(m: &Maddpg) -> f32 {
    let mut rng = seeded_rng(999, 0);
    let actors: Vec<_> = (0..2).map(|i| m.actor(i).unwrap()).collect();
    let mut total = 0.0;
    let trials = 200;
    for _ in 0..trials {
        for actor in &actors {
            let o = uniform_obs(&mut rng, 3);
            total += reward(&o, &actor.act(&o).unwrap());
        }
    }
    total / (2 * trials) as f32
}

#[test]
fn update_learns_one_step_task() {
    learns_one_step_task(false);
}

/// The shared learner (one actor and one critic Q(o_i, a_i) for both agents) learns the same
/// task from both agents' rows.
#[test]
fn shared_update_learns_one_step_task() {
    learns_one_step_task(true);
}

fn learns_one_step_task(shared: bool) {
    let cfg = MaddpgConfig {
        batch_size: 64,
        buffer_capacity: 4096,
        learning_starts: 256,
        shared,
        ..MaddpgConfig::default()
    };
    let layout = AgentLayout::uniform(2, 3).unwrap();
    let mut m = Maddpg::new(cfg, layout.clone(), 3).unwrap();
    let mut replay = ReplayBuffer::new(layout, 4096, 4).unwrap();
    let mut env = seeded_rng(5, 9);
    let before = eval(&m);
    let mut updates = 0;
    for step in 0..2000 {
        let obs = uniform_obs(&mut env, 6);
        let mut actions = Vec::with_capacity(4);
        let mut rewards = Vec::with_capacity(2);
        for i in 0..2 {
            let o = &obs[3 * i..3 * i + 3];
            let mut a = m.actor(i).unwrap().act(o).unwrap();
            for v in &mut a {
                *v = (*v + 0.3 * gaussian(&mut env)).clamp(-1.0, 1.0);
            }
            rewards.push(reward(o, &a));
            actions.extend(a);
        }
        let next_obs = uniform_obs(&mut env, 6);
        replay
            .push(&Transition {
                obs: &obs,
                actions: &actions,
                rewards: &rewards,
                next_obs: &next_obs,
                done: &[true, true],
            })
            .unwrap();
        if replay.len() >= 256 && step % 4 == 0 {
            m.update(&mut replay).unwrap();
            updates += 1;
        }
    }
    let after = eval(&m);
    println!("toy task: mean return {before:.4} -> {after:.4} after {updates} updates");
    assert!(
        after > -0.02,
        "mean return {after} (before {before}) after {updates} updates"
    );
    assert!(after > before);
}

/// Pushes `per_update` transitions from `data` then updates, `updates` times.
fn run(m: &mut Maddpg, replay: &mut ReplayBuffer, data: &mut MaddpgRng, updates: usize) {
    let (d, n) = (m.layout().joint_obs_dim(), m.layout().n_agents());
    for _ in 0..updates {
        for _ in 0..7 {
            let obs = uniform_obs(data, d);
            let actions = uniform_obs(data, 2 * n);
            let rewards = uniform_obs(data, n);
            let next_obs = uniform_obs(data, d);
            let done: Vec<bool> = (0..n).map(|_| data.random::<f32>() < 0.2).collect();
            let t = Transition {
                obs: &obs,
                actions: &actions,
                rewards: &rewards,
                next_obs: &next_obs,
                done: &done,
            };
            replay.push(&t).unwrap();
        }
        m.update(replay).unwrap();
    }
}

fn all_bits(m: &Maddpg) -> Vec<(String, Vec<u32>)> {
    m.all_vars()
        .into_iter()
        .map(|(n, v)| {
            let vals: Vec<f32> = v.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
            (n, vals.into_iter().map(f32::to_bits).collect())
        })
        .collect()
}

#[test]
fn resume_is_bit_exact() {
    for minibatch in [Minibatch::PerAgent, Minibatch::Shared] {
        let cfg = MaddpgConfig {
            batch_size: 16,
            actor_hidden: vec![16, 16],
            critic_hidden: vec![16, 16],
            buffer_capacity: 60,
            learning_starts: 16,
            minibatch,
            ..MaddpgConfig::default()
        };
        let layout = AgentLayout::new(vec![3, 5, 4]).unwrap();
        let (n_first, m_more) = (6, 5);

        let mut a = Maddpg::new(cfg.clone(), layout.clone(), 21).unwrap();
        let mut ra = ReplayBuffer::new(layout.clone(), 60, 22).unwrap();
        let mut data_a = seeded_rng(23, 0);
        run(&mut a, &mut ra, &mut data_a, n_first + m_more);

        let mut b = Maddpg::new(cfg, layout.clone(), 21).unwrap();
        let mut rb = ReplayBuffer::new(layout, 60, 22).unwrap();
        let mut data_b = seeded_rng(23, 0);
        run(&mut b, &mut rb, &mut data_b, n_first);
        let dir = tempfile::tempdir().unwrap();
        save_checkpoint(dir.path(), &b, Some(&rb), 600, 7, 3).unwrap();
        drop((b, rb));
        let loaded = load_latest(dir.path(), 7).unwrap();
        let (mut b, mut rb) = (loaded.learner, loaded.replay.unwrap());
        assert_eq!(b.updates(), n_first as u64);
        run(&mut b, &mut rb, &mut data_b, m_more);

        assert_eq!(all_bits(&a), all_bits(&b), "{minibatch:?}");
        assert_eq!(ra.contents(), rb.contents());
        for (x, y) in a.agents().iter().zip(b.agents()) {
            assert_eq!(x.optimizers(), y.optimizers());
        }
    }
}

#[test]
fn shared_resume_is_bit_exact() {
    let cfg = MaddpgConfig {
        batch_size: 16,
        actor_hidden: vec![16, 16],
        critic_hidden: vec![16, 16],
        buffer_capacity: 60,
        learning_starts: 16,
        shared: true,
        ..MaddpgConfig::default()
    };
    let layout = AgentLayout::uniform(3, 4).unwrap();
    let mut a = Maddpg::new(cfg.clone(), layout.clone(), 21).unwrap();
    let mut ra = ReplayBuffer::new(layout.clone(), 60, 22).unwrap();
    let mut data_a = seeded_rng(23, 0);
    run(&mut a, &mut ra, &mut data_a, 11);

    let mut b = Maddpg::new(cfg, layout.clone(), 21).unwrap();
    let mut rb = ReplayBuffer::new(layout, 60, 22).unwrap();
    let mut data_b = seeded_rng(23, 0);
    run(&mut b, &mut rb, &mut data_b, 6);
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &b, Some(&rb), 600, 7, 3).unwrap();
    drop((b, rb));
    let loaded = load_latest(dir.path(), 7).unwrap();
    let (mut b, mut rb) = (loaded.learner, loaded.replay.unwrap());
    assert!(b.is_shared());
    assert_eq!(b.agents().len(), 1);
    run(&mut b, &mut rb, &mut data_b, 5);
    assert_eq!(all_bits(&a), all_bits(&b));
    assert_eq!(a.agents()[0].optimizers(), b.agents()[0].optimizers());
}

/// Prints the planner learner's update time (4 agents, observation 36, batch 1024, 64-64
/// networks) per agent (MADDPG) and shared (one actor and critic on 4 × 1024 rows), median of
/// 15 after 3 warm-up updates, alternating; run with
/// `RAYON_NUM_THREADS=1 cargo test --release -p hfc-learn --lib update_timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn print_shared_update_timing() {
    super::tune_allocator_for_training();
    let layout = AgentLayout::uniform(4, 36).unwrap();
    for shared in [false, true, false, true] {
        let cfg = MaddpgConfig {
            shared,
            buffer_capacity: 4096,
            learning_starts: 1024,
            ..MaddpgConfig::default()
        };
        let mut m = Maddpg::new(cfg, layout.clone(), 1).unwrap();
        let mut replay = ReplayBuffer::random(&layout, 4096, 2).unwrap();
        for _ in 0..3 {
            m.update(&mut replay).unwrap();
        }
        let mut ms: Vec<f64> = (0..15)
            .map(|_| {
                let t0 = std::time::Instant::now();
                m.update(&mut replay).unwrap();
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        ms.sort_by(f64::total_cmp);
        println!(
            "update 4 agents obs 36 batch 1024 64-64 shared {shared}: median {:.2} ms (min {:.2}, max {:.2})",
            ms[7], ms[0], ms[14]
        );
    }
}
