//! Test-only reference: the MADDPG losses written plainly with candle's autodiff, and tests
//! that (a) their graphs reach only the intended parameters and (b) the hand-written
//! gradients of `agent_step` equal candle's autodiff gradients to rounding.

use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor};

use super::adam::grads_from_store;
use super::agent_step::{actor_loss_grad, critic_loss_grad, target_actions};
use super::config::{MaddpgConfig, Minibatch};
use super::layout::{ACTION_DIM, AgentLayout};
use super::replay::{Batch, ReplayBuffer};
use super::update::Maddpg;

/// Minibatch tensors: `x [B, D]`, `a [B, 2N]`, `r [B, N]`, `x' [B, D]`, `done [B, N]`.
struct BatchTensors {
    x: Tensor,
    a: Tensor,
    r: Tensor,
    xn: Tensor,
    done: Tensor,
}

fn tensors(b: &Batch, layout: &AgentLayout) -> BatchTensors {
    let (d, n, dev) = (layout.joint_obs_dim(), layout.n_agents(), &Device::Cpu);
    let t = |v: &[f32], w: usize| Tensor::from_slice(v, (b.len, w), dev).unwrap();
    BatchTensors {
        x: t(&b.obs, d),
        a: t(&b.actions, n * ACTION_DIM),
        r: t(&b.rewards, n),
        xn: t(&b.next_obs, d),
        done: t(&b.done, n),
    }
}

fn agent_obs(m: &Maddpg, x: &Tensor, i: usize) -> Tensor {
    x.narrow(1, m.layout().obs_offset(i), m.layout().obs_dim(i))
        .unwrap()
        .contiguous()
        .unwrap()
}

/// Critic i's loss mean((y − Q_i(x, a))²), y = r + γ(1 − done)Q'_i(x', μ'(o')) detached.
fn critic_loss(m: &Maddpg, i: usize, b: &BatchTensors) -> Tensor {
    let parts: Vec<Tensor> = m
        .agents()
        .iter()
        .enumerate()
        .map(|(j, ag)| {
            ag.target_actor
                .forward_detached(&agent_obs(m, &b.xn, j))
                .unwrap()
                .out
        })
        .collect();
    let next_act = Tensor::cat(&parts, 1).unwrap();
    let ag = &m.agents()[i];
    let q_next = ag
        .target_critic
        .forward_detached(&Tensor::cat(&[&b.xn, &next_act], 1).unwrap())
        .unwrap()
        .out;
    let not_done = b.done.narrow(1, i, 1).unwrap().affine(-1.0, 1.0).unwrap();
    let y = (b.r.narrow(1, i, 1).unwrap()
        + (not_done * q_next).unwrap().affine(m.config().gamma, 0.0))
    .unwrap()
    .detach();
    let q = ag
        .critic
        .forward(&Tensor::cat(&[&b.x, &b.a], 1).unwrap())
        .unwrap()
        .out;
    (q - y).unwrap().sqr().unwrap().mean_all().unwrap()
}

/// Actor i's loss −mean(Q_i(x, a with a_i = μ_i(o_i))) + reg·mean(pre²), critic detached.
fn actor_loss(m: &Maddpg, i: usize, b: &BatchTensors) -> Tensor {
    let n = m.layout().n_agents();
    let ag = &m.agents()[i];
    let f = ag.actor.forward(&agent_obs(m, &b.x, i)).unwrap();
    let mut parts = vec![b.x.clone()];
    if i > 0 {
        parts.push(b.a.narrow(1, 0, ACTION_DIM * i).unwrap());
    }
    parts.push(f.out.clone());
    if i + 1 < n {
        parts.push(
            b.a.narrow(1, ACTION_DIM * (i + 1), ACTION_DIM * (n - i - 1))
                .unwrap(),
        );
    }
    let q = ag
        .critic
        .forward_detached(&Tensor::cat(&parts, 1).unwrap())
        .unwrap()
        .out;
    let reg = f
        .pre
        .sqr()
        .unwrap()
        .mean_all()
        .unwrap()
        .affine(m.config().actor_reg, 0.0)
        .unwrap();
    (q.mean_all().unwrap().neg().unwrap() + reg).unwrap()
}

fn small() -> (Maddpg, ReplayBuffer) {
    let cfg = MaddpgConfig {
        batch_size: 16,
        actor_hidden: vec![8, 8],
        critic_hidden: vec![8, 8],
        buffer_capacity: 64,
        learning_starts: 16,
        minibatch: Minibatch::PerAgent,
        ..MaddpgConfig::default()
    };
    let layout = AgentLayout::new(vec![3, 4, 2]).unwrap();
    let mut replay = ReplayBuffer::random(&layout, 64, 5).unwrap();
    let mut m = Maddpg::new(cfg, layout, 11).unwrap();
    // A few updates, so targets differ from the online networks and biases are non-zero.
    for _ in 0..3 {
        m.update(&mut replay).unwrap();
    }
    (m, replay)
}

fn sample(replay: &mut ReplayBuffer) -> Batch {
    let mut b = Batch::default();
    replay.sample_into(16, &mut b).unwrap();
    b
}

/// Asserts that `grads` holds a gradient for exactly the parameters under `owner`.
fn assert_grads_only_under(m: &Maddpg, grads: &GradStore, owner: &str) {
    let mut reached = 0;
    for (name, var) in m.all_vars() {
        let g = grads.get(var.as_tensor());
        if name.starts_with(owner) {
            let g = g.unwrap_or_else(|| panic!("no gradient for {name}"));
            let norm = g
                .sqr()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap();
            assert!(norm > 0.0, "zero gradient for {name}");
            reached += 1;
        } else {
            assert!(g.is_none(), "gradient leaked to {name} (owner {owner})");
        }
    }
    assert_eq!(reached, 6, "{owner}");
}

fn assert_close(ours: &[(String, Vec<f32>)], reference: &[(String, Vec<f32>)]) {
    assert_eq!(ours.len(), reference.len());
    for ((na, a), (nb, b)) in ours.iter().zip(reference) {
        assert_eq!(na, nb);
        let scale = b.iter().fold(0.0f32, |s, v| s.max(v.abs())).max(1e-6);
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-4 * scale,
                "{na}: {x} vs {y} (scale {scale})"
            );
        }
    }
}

#[test]
fn critic_loss_graph_reaches_only_that_critic() {
    let (m, mut replay) = small();
    for i in 0..3 {
        let b = tensors(&sample(&mut replay), m.layout());
        let grads = critic_loss(&m, i, &b).backward().unwrap();
        assert_grads_only_under(&m, &grads, &format!("agent{i}.critic."));
    }
}

#[test]
fn actor_loss_graph_reaches_only_that_actor() {
    let (m, mut replay) = small();
    for i in 0..3 {
        let b = tensors(&sample(&mut replay), m.layout());
        let grads = actor_loss(&m, i, &b).backward().unwrap();
        assert_grads_only_under(&m, &grads, &format!("agent{i}.actor."));
    }
}

#[test]
fn hand_written_gradients_equal_autodiff() {
    let (m, mut replay) = small();
    for i in 0..3 {
        let batch = sample(&mut replay);
        let bt = tensors(&batch, m.layout());
        let ag = &m.agents()[i];

        let next = target_actions(m.agents(), m.layout(), &batch.next_obs, batch.len).unwrap();
        let (loss, ours) =
            critic_loss_grad(ag, i, m.layout(), &batch, &next, m.config().gamma).unwrap();
        let reference = critic_loss(&m, i, &bt);
        let vars = ag.critic.named_vars();
        assert_close(
            &ours,
            &grads_from_store(&vars, &reference.backward().unwrap()).unwrap(),
        );
        let want = reference.to_scalar::<f32>().unwrap();
        assert!(
            (loss - want).abs() <= 1e-5 * (1.0 + want.abs()),
            "{loss} vs {want}"
        );

        let (loss, ours) =
            actor_loss_grad(ag, i, m.layout(), &batch, m.config().actor_reg).unwrap();
        let reference = actor_loss(&m, i, &bt);
        let vars = ag.actor.named_vars();
        assert_close(
            &ours,
            &grads_from_store(&vars, &reference.backward().unwrap()).unwrap(),
        );
        let want = reference.to_scalar::<f32>().unwrap();
        assert!(
            (loss - want).abs() <= 1e-5 * (1.0 + want.abs()),
            "{loss} vs {want}"
        );
    }
}

#[test]
fn each_step_changes_only_its_own_network() {
    let (mut m, mut replay) = small();
    let snapshot = |m: &Maddpg| -> Vec<(String, Vec<f32>)> {
        m.all_vars()
            .into_iter()
            .map(|(n, v)| (n, v.as_tensor().flatten_all().unwrap().to_vec1().unwrap()))
            .collect()
    };
    for i in 0..3 {
        let batch = sample(&mut replay);
        let next = target_actions(m.agents(), m.layout(), &batch.next_obs, batch.len).unwrap();
        for owner in ["critic", "actor"] {
            let before = snapshot(&m);
            let ag = &m.agents()[i];
            let (_, grads) = if owner == "critic" {
                critic_loss_grad(ag, i, m.layout(), &batch, &next, 0.95).unwrap()
            } else {
                actor_loss_grad(ag, i, m.layout(), &batch, 1e-3).unwrap()
            };
            let ag = &mut m.agents_mut()[i];
            let (net, opt) = if owner == "critic" {
                (&ag.critic, &mut ag.critic_opt)
            } else {
                (&ag.actor, &mut ag.actor_opt)
            };
            opt.step(&net.named_vars(), &grads).unwrap();
            let prefix = format!("agent{i}.{owner}.");
            for ((name, a), (_, b)) in before.iter().zip(snapshot(&m)) {
                assert_eq!(
                    *a != b,
                    name.starts_with(&prefix),
                    "{name} after {prefix} step"
                );
            }
        }
    }
}

/// A shared learner whose critic sees `K` neighbours' actions, a few updates in, and its
/// buffer (N = 3 agents of 4 observation values).
const K: usize = 2;
fn small_neighbours() -> (Maddpg, ReplayBuffer) {
    let cfg = MaddpgConfig {
        batch_size: 16,
        actor_hidden: vec![8, 8],
        critic_hidden: vec![8, 8],
        buffer_capacity: 64,
        learning_starts: 16,
        shared: true,
        critic_neighbour_actions: true,
        ..MaddpgConfig::default()
    };
    let layout = AgentLayout::uniform(3, 4).unwrap();
    let mut replay = ReplayBuffer::random_with_neighbours(&layout, 64, 5, K).unwrap();
    let mut m = Maddpg::with_neighbours(cfg, layout, 11, K).unwrap();
    for _ in 0..3 {
        m.update(&mut replay).unwrap();
    }
    (m, replay)
}

/// `rows [B·N, 2]` gathered by neighbour slots `[B, N·K]` into `[B·N, 2K]`, written with
/// candle (index_select on the rows plus one zero row for an absent slot).
fn gather_neighbours(rows: &Tensor, slots: &[f32], n: usize) -> Tensor {
    let total = rows.dims()[0];
    let idx: Vec<u32> = slots
        .iter()
        .enumerate()
        .map(|(s, &j)| {
            if j < 0.0 {
                total as u32
            } else {
                ((s / K) / n * n + j as usize) as u32
            }
        })
        .collect();
    let zero = Tensor::zeros((1, ACTION_DIM), candle_core::DType::F32, &Device::Cpu).unwrap();
    let padded = Tensor::cat(&[rows, &zero], 0).unwrap();
    let idx = Tensor::from_vec(idx, slots.len(), &Device::Cpu).unwrap();
    padded
        .index_select(&idx, 0)
        .unwrap()
        .reshape((total, ACTION_DIM * K))
        .unwrap()
}

#[test]
fn neighbour_critic_gradients_equal_autodiff_and_flow_through_the_own_action_only() {
    use super::agent_step::{actor_loss_grad_with, critic_loss_grad_with};
    use super::replay::NeighbourBatch;
    use super::update::neighbour_block;
    let (m, mut replay) = small_neighbours();
    let (n, d, dev) = (3, 4, &Device::Cpu);
    let aw = ACTION_DIM * (K + 1);
    assert_eq!(m.agents()[0].critic.sizes()[0], d + aw);
    let rows = AgentLayout::uniform(1, d).unwrap();
    let ag = &m.agents()[0];
    for _ in 0..3 {
        let (mut batch, mut nb) = (Batch::default(), NeighbourBatch::default());
        replay
            .sample_with_neighbours(16, &mut batch, &mut nb)
            .unwrap();
        assert_eq!(nb.neighbours.len(), 16 * n * K);
        batch.len *= n; // agent rows
        let bl = batch.len;
        let t = |v: &[f32], w: usize| Tensor::from_slice(v, (bl, w), dev).unwrap();
        let (x, a, r, xn) = (
            t(&batch.obs, d),
            t(&batch.actions, ACTION_DIM),
            t(&batch.rewards, 1),
            t(&batch.next_obs, d),
        );
        let not_done = t(&batch.done, 1).affine(-1.0, 1.0).unwrap();

        // Reference critic loss: y from the target actor's actions of the next neighbours.
        let next_act = ag.target_actor.forward_detached(&xn).unwrap().out;
        let next_in = Tensor::cat(
            &[
                &xn,
                &next_act,
                &gather_neighbours(&next_act, &nb.next_neighbours, n),
            ],
            1,
        )
        .unwrap();
        let q_next = ag.target_critic.forward_detached(&next_in).unwrap().out;
        let y = (&r + (not_done * q_next).unwrap().affine(m.config().gamma, 0.0))
            .unwrap()
            .detach();
        let a_nbr = gather_neighbours(&a, &nb.neighbours, n);
        let cur_in = Tensor::cat(&[&x, &a, &a_nbr], 1).unwrap();
        let q = ag.critic.forward(&cur_in).unwrap().out;
        let reference = (q - y).unwrap().sqr().unwrap().mean_all().unwrap();
        let grads = reference.backward().unwrap();
        assert_grads_only_under(&m, &grads, "shared.critic.");

        let next = target_actions(m.agents(), &rows, &batch.next_obs, bl).unwrap();
        let cur = neighbour_block(&batch.actions, &nb.neighbours, n, K);
        let next_block = neighbour_block(&next, &nb.next_neighbours, n, K);
        assert_close(
            &[("block".into(), cur.clone())],
            &[(
                "block".into(),
                cur_in
                    .narrow(1, d, aw)
                    .unwrap()
                    .flatten_all()
                    .unwrap()
                    .to_vec1()
                    .unwrap(),
            )],
        );
        let (loss, ours) = critic_loss_grad_with(
            ag,
            0,
            &rows,
            &batch,
            &cur,
            &next_block,
            aw,
            m.config().gamma,
        )
        .unwrap();
        assert_close(
            &ours,
            &grads_from_store(&ag.critic.named_vars(), &grads).unwrap(),
        );
        let want = reference.to_scalar::<f32>().unwrap();
        assert!(
            (loss - want).abs() <= 1e-5 * (1.0 + want.abs()),
            "{loss} vs {want}"
        );

        // Reference actor loss: μ(o_i) in the own-action columns only, the neighbours'
        // actions from the batch, the critic detached.
        let f = ag.actor.forward(&x).unwrap();
        let q = ag
            .critic
            .forward_detached(&Tensor::cat(&[&x, &f.out, &a_nbr], 1).unwrap())
            .unwrap()
            .out;
        let reg = f.pre.sqr().unwrap().mean_all().unwrap();
        let reference = (q.mean_all().unwrap().neg().unwrap()
            + reg.affine(m.config().actor_reg, 0.0).unwrap())
        .unwrap();
        let grads = reference.backward().unwrap();
        assert_grads_only_under(&m, &grads, "shared.actor.");
        let (loss, ours) =
            actor_loss_grad_with(ag, 0, &rows, &batch, &cur, aw, 0, m.config().actor_reg).unwrap();
        assert_close(
            &ours,
            &grads_from_store(&ag.actor.named_vars(), &grads).unwrap(),
        );
        let want = reference.to_scalar::<f32>().unwrap();
        assert!(
            (loss - want).abs() <= 1e-5 * (1.0 + want.abs()),
            "{loss} vs {want}"
        );
    }
}
