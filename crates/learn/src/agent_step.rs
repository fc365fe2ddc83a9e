//! The body of Algorithm 1's loop for one agent i: the TD target, the critic-loss gradient
//! and the actor-loss gradient, on a host minibatch, through the hand-written passes of
//! `backprop`.
//!
//! Invariants: the target networks are only ever run forward, so nothing flows back into them
//! or through the TD target y (paper eq. 12); the critic gradient is formed for critic i's
//! parameters only (eq. 11); the actor gradient flows through critic i's weights without
//! forming their gradient and reaches actor i's parameters only (eq. 13, the deterministic
//! policy gradient ∇θ μ_i(o_i) · ∇a_i Q_i); the other agents' actions come from the batch.
//! The `_with` forms take the critic's action block explicitly (`[B, aw]`, the critic's
//! input being `[x | block]`): the joint action for MADDPG, `[a_i | a_j1..a_jk]` for a shared
//! critic that sees its neighbours' actions; the plain forms pass the batch's joint action.

use super::backprop::{backward, forward, sorted_param_grads};
use super::error::{MaddpgError, Result};
use super::layout::{ACTION_DIM, AgentLayout};
use super::replay::Batch;
use super::update::AgentNets;

/// TD target y = r + γ·(1 − done)·Q'(x', a') (eq. 12). `done` is 1.0 at an episode's end:
/// the mask stops bootstrapping from a next observation that belongs to another episode.
pub fn td_target(r: f32, done: f32, q_next: f32, gamma: f32) -> f32 {
    r + gamma * (1.0 - done) * q_next
}

/// Columns `off..off + len` of row-major `rows` with `width` columns.
pub(crate) fn gather_cols(rows: &[f32], width: usize, off: usize, len: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(rows.len() / width * len);
    for row in rows.chunks_exact(width) {
        out.extend_from_slice(&row[off..off + len]);
    }
    out
}

/// Row-wise concatenation `[a | b]` of two row-major matrices with the same number of rows.
pub(crate) fn concat_cols(a: &[f32], wa: usize, b: &[f32], wb: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    for (ra, rb) in a.chunks_exact(wa).zip(b.chunks_exact(wb)) {
        out.extend_from_slice(ra);
        out.extend_from_slice(rb);
    }
    out
}

/// Joint target action μ'_1(o'_1)..μ'_N(o'_N) on the joint next observations `xn`, `[B, 2N]`.
pub(crate) fn target_actions(
    agents: &[AgentNets],
    layout: &AgentLayout,
    xn: &[f32],
    batch: usize,
) -> Result<Vec<f32>> {
    let (d, n) = (layout.joint_obs_dim(), layout.n_agents());
    let mut joint = vec![0.0f32; batch * n * ACTION_DIM];
    for (j, ag) in agents.iter().enumerate() {
        let o = gather_cols(xn, d, layout.obs_offset(j), layout.obs_dim(j));
        let (pre, _) = forward(&ag.target_actor, o, batch, false)?;
        for (row, a) in joint
            .chunks_exact_mut(n * ACTION_DIM)
            .zip(pre.chunks_exact(ACTION_DIM))
        {
            for (dst, &v) in row[j * ACTION_DIM..(j + 1) * ACTION_DIM].iter_mut().zip(a) {
                *dst = v.tanh();
            }
        }
    }
    Ok(joint)
}

/// Loss and gradient of one network, gradient in its sorted parameter order.
pub(crate) type LossGrad = (f32, Vec<(String, Vec<f32>)>);

/// Critic i's loss mean((y − Q_i(x, a))²) and its gradient w.r.t. critic i's parameters.
pub(crate) fn critic_loss_grad(
    ag: &AgentNets,
    i: usize,
    layout: &AgentLayout,
    b: &Batch,
    next_act: &[f32],
    gamma: f64,
) -> Result<LossGrad> {
    let na = layout.n_agents() * ACTION_DIM;
    critic_loss_grad_with(ag, i, layout, b, &b.actions, next_act, na, gamma)
}

/// [`critic_loss_grad`] with the critic's action blocks given: `actions` at x and
/// `next_act` (target actions) at x', `[B, aw]` each.
#[allow(clippy::too_many_arguments)]
pub(crate) fn critic_loss_grad_with(
    ag: &AgentNets,
    i: usize,
    layout: &AgentLayout,
    b: &Batch,
    actions: &[f32],
    next_act: &[f32],
    aw: usize,
    gamma: f64,
) -> Result<LossGrad> {
    let (d, n, bs) = (layout.joint_obs_dim(), layout.n_agents(), b.len);
    let (q_next, _) = forward(
        &ag.target_critic,
        concat_cols(&b.next_obs, d, next_act, aw),
        bs,
        false,
    )?;
    let (q, tape) = forward(&ag.critic, concat_cols(&b.obs, d, actions, aw), bs, true)?;
    let tape = tape.ok_or_else(|| MaddpgError::InvalidLayout("forward kept no tape".into()))?;
    let gamma = gamma as f32;
    let inv_b = 1.0 / bs as f32;
    let mut loss = 0.0f64;
    let mut grad = Vec::with_capacity(bs);
    for k in 0..bs {
        let y = td_target(b.rewards[k * n + i], b.done[k * n + i], q_next[k], gamma);
        let e = q[k] - y;
        loss += (e as f64) * (e as f64);
        grad.push(2.0 * e * inv_b);
    }
    let back = backward(&ag.critic, &tape, grad, true, None)?;
    let layers = back
        .layers
        .ok_or_else(|| MaddpgError::MissingGradient(ag.critic.prefix().into()))?;
    Ok((
        (loss / bs as f64) as f32,
        sorted_param_grads(&ag.critic, layers),
    ))
}

/// Actor i's loss −mean(Q_i(x, a_1..μ_i(o_i)..a_N)) + reg·mean(pre-tanh²) and its gradient
/// w.r.t. actor i's parameters (critic i's current weights are used, not changed).
pub(crate) fn actor_loss_grad(
    ag: &AgentNets,
    i: usize,
    layout: &AgentLayout,
    b: &Batch,
    reg: f64,
) -> Result<LossGrad> {
    let na = layout.n_agents() * ACTION_DIM;
    actor_loss_grad_with(ag, i, layout, b, &b.actions, na, i * ACTION_DIM, reg)
}

/// [`actor_loss_grad`] on the critic's action block `actions` (`[B, aw]`), actor i's own
/// action at columns `own..own + 2` of it: μ_i(o_i) replaces those, the rest is held, and
/// the gradient flows through those columns only.
#[allow(clippy::too_many_arguments)]
pub(crate) fn actor_loss_grad_with(
    ag: &AgentNets,
    i: usize,
    layout: &AgentLayout,
    b: &Batch,
    actions: &[f32],
    aw: usize,
    own: usize,
    reg: f64,
) -> Result<LossGrad> {
    let (d, bs) = (layout.joint_obs_dim(), b.len);
    let na = aw;
    let o = gather_cols(&b.obs, d, layout.obs_offset(i), layout.obs_dim(i));
    let (pre, tape) = forward(&ag.actor, o, bs, true)?;
    let act: Vec<f32> = pre.iter().map(|v| v.tanh()).collect();
    let mut joint = actions.to_vec();
    for (row, a) in joint.chunks_exact_mut(na).zip(act.chunks_exact(ACTION_DIM)) {
        row[own..own + ACTION_DIM].copy_from_slice(a);
    }
    let (q, ctape) = forward(&ag.critic, concat_cols(&b.obs, d, &joint, na), bs, true)?;
    let no_tape = || MaddpgError::InvalidLayout("forward kept no tape".into());
    let (tape, ctape) = (tape.ok_or_else(no_tape)?, ctape.ok_or_else(no_tape)?);

    let inv_b = 1.0 / bs as f32;
    let q_mean = q.iter().map(|&v| v as f64).sum::<f64>() / bs as f64;
    let reg_mean = pre.iter().map(|&v| (v as f64) * (v as f64)).sum::<f64>() / pre.len() as f64;
    let loss = -q_mean + reg * reg_mean;

    let a_cols = d + own..d + own + ACTION_DIM;
    let dq = vec![-inv_b; bs];
    let da = backward(&ag.critic, &ctape, dq, false, Some(a_cols))?
        .input
        .ok_or_else(|| MaddpgError::MissingGradient(format!("{} input", ag.critic.prefix())))?;
    let reg_scale = (2.0 * reg / pre.len() as f64) as f32;
    let dpre: Vec<f32> = da
        .iter()
        .zip(&act)
        .zip(&pre)
        .map(|((&g, &a), &p)| g * (1.0 - a * a) + reg_scale * p)
        .collect();
    let layers = backward(&ag.actor, &tape, dpre, true, None)?
        .layers
        .ok_or_else(|| MaddpgError::MissingGradient(ag.actor.prefix().into()))?;
    Ok((loss as f32, sorted_param_grads(&ag.actor, layers)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn td_target_masks_done() {
        assert_eq!(td_target(1.0, 1.0, 10.0, 0.5), 1.0);
        assert_eq!(td_target(2.0, 0.0, 10.0, 0.5), 7.0);
    }

    #[test]
    fn column_helpers() {
        let m = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(gather_cols(&m, 3, 1, 2), vec![2.0, 3.0, 5.0, 6.0]);
        assert_eq!(
            concat_cols(&m, 3, &[7.0, 8.0], 1),
            vec![1.0, 2.0, 3.0, 7.0, 4.0, 5.0, 6.0, 8.0]
        );
    }
}
