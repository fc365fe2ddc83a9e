//! The MADDPG learner (Lowe et al. 2017, Algorithm 1): per agent an actor μ_i(o_i), a
//! centralized critic Q_i(x, a_1..a_N), their target copies and two Adam optimizers.
//!
//! One [`Maddpg::update`] does, for every agent i, in agent order:
//! 1. draw a minibatch (its own, or one shared by all agents — `MaddpgConfig::minibatch`);
//! 2. TD target y = r_i + γ·(1 − done_i)·Q'_i(x', μ'_1(o'_1)..μ'_N(o'_N)) — computed on
//!    detached target weights, so no gradient ever reaches a target network or flows through y
//!    (paper eq. 12); the (1 − done) mask stops bootstrapping past the end of an episode;
//! 3. critic loss mean((y − Q_i(x, a))²) (eq. 11); its gradient is applied to critic i only;
//! 4. actor loss −mean(Q_i(x, a_1..μ_i(o_i)..a_N)) + `actor_reg`·mean(pre-tanh²) (eq. 13), with
//!    critic i's (just updated) weights detached and the other agents' actions taken from the
//!    batch, so its gradient reaches actor i only;
//!
//! then soft-updates every target network, θ' ← θ' + τ(θ − θ'), after all agents stepped, as
//! the paper's algorithm does. Within one update agent i's steps read no parameter that agent
//! j ≠ i changes, so agent order changes nothing but the order of minibatch draws.
//! Everything random comes from seeded generators; the learner holds no hidden state besides
//! parameters, Adam state and the update counter, all of which a checkpoint stores.

use candle_core::{D, Device, Tensor, Var};

use super::adam::{Adam, AdamParams};
use super::config::{MaddpgConfig, Minibatch};
use super::error::{MaddpgError, Result};
use super::layout::{ACTION_DIM, AgentLayout};
use super::network::{Mlp, OutputActivation};
use super::policy::Actor;
use super::replay::{Batch, ReplayBuffer};
use super::rng_state::seeded_rng;

/// RNG stream of weight initialisation.
const INIT_STREAM: u64 = 0;

/// Networks and optimizers of one agent.
#[derive(Debug, Clone)]
pub struct AgentNets {
    pub(crate) actor: Mlp,
    pub(crate) critic: Mlp,
    pub(crate) target_actor: Mlp,
    pub(crate) target_critic: Mlp,
    pub(crate) actor_opt: Adam,
    pub(crate) critic_opt: Adam,
    actor_vars: Vec<(String, Var)>,
    critic_vars: Vec<(String, Var)>,
}

impl AgentNets {
    /// The four networks, online first: actor, critic, target actor, target critic.
    pub fn networks(&self) -> [&Mlp; 4] {
        [
            &self.actor,
            &self.critic,
            &self.target_actor,
            &self.target_critic,
        ]
    }

    /// Adam state of the actor and of the critic.
    pub fn optimizers(&self) -> (&Adam, &Adam) {
        (&self.actor_opt, &self.critic_opt)
    }

    /// Mutable Adam state of the actor and of the critic (checkpoint restore).
    pub(crate) fn optimizers_mut(&mut self) -> (&mut Adam, &mut Adam) {
        (&mut self.actor_opt, &mut self.critic_opt)
    }
}

/// Losses and gradient norms of one update, per agent.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateStats {
    /// Critic loss mean((y − Q)²) before the step.
    pub critic_loss: Vec<f32>,
    /// Actor loss −mean(Q) + regulariser, before the step.
    pub actor_loss: Vec<f32>,
    /// Critic gradient global norm before clipping.
    pub critic_grad_norm: Vec<f64>,
    /// Actor gradient global norm before clipping.
    pub actor_grad_norm: Vec<f64>,
}

/// A minibatch as tensors: `x [B, D]`, `a [B, 2N]`, `r [B, N]`, `x' [B, D]`, `done [B, N]`.
pub(crate) struct BatchTensors {
    pub x: Tensor,
    pub a: Tensor,
    pub r: Tensor,
    pub xn: Tensor,
    pub done: Tensor,
}

impl BatchTensors {
    pub(crate) fn from_batch(b: &Batch, layout: &AgentLayout, dev: &Device) -> Result<Self> {
        let (d, n) = (layout.joint_obs_dim(), layout.n_agents());
        Ok(Self {
            x: Tensor::from_slice(&b.obs, (b.len, d), dev)?,
            a: Tensor::from_slice(&b.actions, (b.len, n * ACTION_DIM), dev)?,
            r: Tensor::from_slice(&b.rewards, (b.len, n), dev)?,
            xn: Tensor::from_slice(&b.next_obs, (b.len, d), dev)?,
            done: Tensor::from_slice(&b.done, (b.len, n), dev)?,
        })
    }
}

/// TD target y = r + γ·(1 − done)·q_next (eq. 12), detached. All inputs `[B, 1]` (or the same
/// shape); `done` is 1.0 where the episode ended, which removes the bootstrapped term.
pub fn td_target(r: &Tensor, done: &Tensor, q_next: &Tensor, gamma: f64) -> Result<Tensor> {
    // The (1 − done) mask: without it, values leak across episode ends.
    let not_done = done.affine(-1.0, 1.0)?;
    let boot = (not_done * q_next.detach())?.affine(gamma, 0.0)?;
    Ok((r + boot)?.detach())
}

/// The MADDPG learner for N agents.
#[derive(Debug, Clone)]
pub struct Maddpg {
    config: MaddpgConfig,
    layout: AgentLayout,
    seed: u64,
    agents: Vec<AgentNets>,
    updates: u64,
    device: Device,
    scratch: Vec<Batch>,
}

impl Maddpg {
    /// Fresh networks for `layout`, initialised from `seed` (targets start as copies of the
    /// online networks). Validates `config`.
    pub fn new(config: MaddpgConfig, layout: AgentLayout, seed: u64) -> Result<Self> {
        config.validate()?;
        let device = Device::Cpu;
        let mut rng = seeded_rng(seed, INIT_STREAM);
        let actor_adam = AdamParams {
            lr: config.actor_lr,
            beta1: config.adam_beta1,
            beta2: config.adam_beta2,
            eps: config.adam_eps,
            clip: config.grad_clip,
        };
        let critic_adam = AdamParams {
            lr: config.critic_lr,
            ..actor_adam
        };
        let mut agents = Vec::with_capacity(layout.n_agents());
        for i in 0..layout.n_agents() {
            let mut a_sizes = vec![layout.obs_dim(i)];
            a_sizes.extend(&config.actor_hidden);
            a_sizes.push(ACTION_DIM);
            let mut c_sizes = vec![layout.critic_input_dim()];
            c_sizes.extend(&config.critic_hidden);
            c_sizes.push(1);
            let actor = Mlp::new(
                &format!("agent{i}.actor"),
                &a_sizes,
                OutputActivation::Tanh,
                &mut rng,
                &device,
            )?;
            let critic = Mlp::new(
                &format!("agent{i}.critic"),
                &c_sizes,
                OutputActivation::Linear,
                &mut rng,
                &device,
            )?;
            let target_actor = actor.duplicate(&format!("agent{i}.target_actor"))?;
            let target_critic = critic.duplicate(&format!("agent{i}.target_critic"))?;
            let actor_vars = actor.named_vars();
            let critic_vars = critic.named_vars();
            agents.push(AgentNets {
                actor_opt: Adam::new(actor_adam, &actor_vars),
                critic_opt: Adam::new(critic_adam, &critic_vars),
                actor,
                critic,
                target_actor,
                target_critic,
                actor_vars,
                critic_vars,
            });
        }
        Ok(Self {
            config,
            layout,
            seed,
            agents,
            updates: 0,
            device,
            scratch: Vec::new(),
        })
    }

    /// Hyperparameters.
    pub fn config(&self) -> &MaddpgConfig {
        &self.config
    }

    /// Agent layout.
    pub fn layout(&self) -> &AgentLayout {
        &self.layout
    }

    /// Seed the networks were initialised from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    pub(crate) fn set_updates(&mut self, updates: u64) {
        self.updates = updates;
    }

    /// Networks and optimizers of every agent.
    pub fn agents(&self) -> &[AgentNets] {
        &self.agents
    }

    pub(crate) fn agents_mut(&mut self) -> &mut [AgentNets] {
        &mut self.agents
    }

    /// Every parameter of every network, `(name, var)` sorted by name.
    pub fn all_vars(&self) -> Vec<(String, Var)> {
        let mut v: Vec<(String, Var)> = self
            .agents
            .iter()
            .flat_map(|a| a.networks().into_iter().flat_map(|n| n.named_vars()))
            .collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// A host copy of actor i's current weights, for batch-1 inference.
    pub fn actor(&self, i: usize) -> Result<Actor> {
        self.layout.check_agent(i)?;
        Actor::from_mlp(&self.agents[i].actor)
    }

    /// Actor i's trainable network.
    pub fn actor_net(&self, i: usize) -> Result<&Mlp> {
        self.layout.check_agent(i)?;
        Ok(&self.agents[i].actor)
    }

    /// Agent i's observation columns of a joint observation tensor `[B, D]`.
    fn agent_obs(&self, x: &Tensor, i: usize) -> Result<Tensor> {
        let (off, d) = (self.layout.obs_offset(i), self.layout.obs_dim(i));
        Ok(x.narrow(1, off, d)?.contiguous()?)
    }

    /// Joint target action μ'_1(o'_1)..μ'_N(o'_N) on `x'`, `[B, 2N]`, detached.
    pub(crate) fn target_actions(&self, xn: &Tensor) -> Result<Tensor> {
        let mut parts = Vec::with_capacity(self.agents.len());
        for (j, ag) in self.agents.iter().enumerate() {
            parts.push(
                ag.target_actor
                    .forward_detached(&self.agent_obs(xn, j)?)?
                    .out,
            );
        }
        Ok(Tensor::cat(&parts, 1)?.detach())
    }

    /// Critic i's loss mean((y − Q_i(x, a))²) given the joint target action on x'.
    pub(crate) fn critic_loss(
        &self,
        i: usize,
        b: &BatchTensors,
        next_act: &Tensor,
    ) -> Result<Tensor> {
        let ag = &self.agents[i];
        let q_next = ag
            .target_critic
            .forward_detached(&Tensor::cat(&[&b.xn, next_act], 1)?)?
            .out;
        let y = td_target(
            &b.r.narrow(1, i, 1)?,
            &b.done.narrow(1, i, 1)?,
            &q_next,
            self.config.gamma,
        )?;
        let q = ag.critic.forward(&Tensor::cat(&[&b.x, &b.a], 1)?)?.out;
        Ok((q - y)?.sqr()?.mean_all()?)
    }

    /// Actor i's loss −mean(Q_i(x, a with a_i = μ_i(o_i))) + reg·mean(pre²), critic detached.
    pub(crate) fn actor_loss(&self, i: usize, b: &BatchTensors) -> Result<Tensor> {
        let ag = &self.agents[i];
        let n = self.agents.len();
        let f = ag.actor.forward(&self.agent_obs(&b.x, i)?)?;
        let mut parts: Vec<Tensor> = Vec::with_capacity(4);
        parts.push(b.x.clone());
        if i > 0 {
            parts.push(b.a.narrow(1, 0, ACTION_DIM * i)?);
        }
        parts.push(f.out.clone());
        if i + 1 < n {
            parts.push(b.a.narrow(1, ACTION_DIM * (i + 1), ACTION_DIM * (n - i - 1))?);
        }
        let q = ag.critic.forward_detached(&Tensor::cat(&parts, 1)?)?.out;
        let pg = q.mean_all()?.neg()?;
        if self.config.actor_reg > 0.0 {
            let reg = f
                .pre
                .sqr()?
                .mean_all()?
                .affine(self.config.actor_reg, 0.0)?;
            Ok((pg + reg)?)
        } else {
            Ok(pg)
        }
    }

    /// One MADDPG update of every agent from minibatches of `replay` (see the module doc).
    pub fn update(&mut self, replay: &mut ReplayBuffer) -> Result<UpdateStats> {
        if replay.layout() != &self.layout {
            return Err(MaddpgError::InvalidLayout(format!(
                "replay buffer holds agents {:?}, learner has {:?}",
                replay.layout().obs_dims(),
                self.layout.obs_dims()
            )));
        }
        let n = self.agents.len();
        let n_batches = match self.config.minibatch {
            Minibatch::PerAgent => n,
            Minibatch::Shared => 1,
        };
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize_with(n_batches, Batch::default);
        let result = self.update_with(replay, &mut scratch);
        self.scratch = scratch;
        result
    }

    fn update_with(
        &mut self,
        replay: &mut ReplayBuffer,
        scratch: &mut [Batch],
    ) -> Result<UpdateStats> {
        for b in scratch.iter_mut() {
            replay.sample_into(self.config.batch_size, b)?;
        }
        let mut stats = UpdateStats::default();
        let mut tensors: Option<(BatchTensors, Tensor)> = None;
        for i in 0..self.agents.len() {
            let k = i.min(scratch.len() - 1);
            if tensors.is_none() || scratch.len() > 1 {
                let bt = BatchTensors::from_batch(&scratch[k], &self.layout, &self.device)?;
                let next_act = self.target_actions(&bt.xn)?;
                tensors = Some((bt, next_act));
            }
            let Some((bt, next_act)) = tensors.as_ref() else {
                continue;
            };

            let lc = self.critic_loss(i, bt, next_act)?;
            let grads = lc.backward()?;
            let ag = &mut self.agents[i];
            let info = ag.critic_opt.step(&ag.critic_vars, &grads)?;
            stats.critic_loss.push(lc.to_scalar::<f32>()?);
            stats.critic_grad_norm.push(info.grad_norm);

            let la = self.actor_loss(i, bt)?;
            let grads = la.backward()?;
            let ag = &mut self.agents[i];
            let info = ag.actor_opt.step(&ag.actor_vars, &grads)?;
            stats.actor_loss.push(la.to_scalar::<f32>()?);
            stats.actor_grad_norm.push(info.grad_norm);
        }
        let tau = self.config.tau;
        for ag in &self.agents {
            ag.target_actor.soft_update_from(&ag.actor, tau)?;
            ag.target_critic.soft_update_from(&ag.critic, tau)?;
        }
        self.updates += 1;
        Ok(stats)
    }

    /// Actor i's actions for a batch of its observations `[B, obs_dim]` through candle.
    pub fn act_batch(&self, i: usize, obs: &Tensor) -> Result<Tensor> {
        self.layout.check_agent(i)?;
        Ok(self.agents[i].actor.forward_detached(obs)?.out)
    }

    /// Critic i's Q for joint observations `[B, D]` and joint actions `[B, 2N]`.
    pub fn q_values(&self, i: usize, x: &Tensor, a: &Tensor) -> Result<Tensor> {
        self.layout.check_agent(i)?;
        let input = Tensor::cat(&[x, a], D::Minus1)?;
        Ok(self.agents[i].critic.forward_detached(&input)?.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maddpg::bench::random_replay;

    fn small(minibatch: Minibatch) -> (Maddpg, ReplayBuffer) {
        let cfg = MaddpgConfig {
            batch_size: 16,
            actor_hidden: vec![8, 8],
            critic_hidden: vec![8, 8],
            buffer_capacity: 64,
            learning_starts: 16,
            minibatch,
            ..MaddpgConfig::default()
        };
        let layout = AgentLayout::new(vec![3, 4, 2]).unwrap();
        let replay = random_replay(&layout, 64, 5).unwrap();
        (Maddpg::new(cfg, layout, 11).unwrap(), replay)
    }

    fn batch(m: &Maddpg, replay: &mut ReplayBuffer) -> BatchTensors {
        let mut b = Batch::default();
        replay.sample_into(16, &mut b).unwrap();
        BatchTensors::from_batch(&b, m.layout(), &Device::Cpu).unwrap()
    }

    /// Asserts that `grads` holds a non-zero gradient for exactly the parameters under `owner`.
    fn assert_grads_only_under(m: &Maddpg, grads: &candle_core::backprop::GradStore, owner: &str) {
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
                assert!(
                    norm > 0.0 || name.contains("bias"),
                    "zero gradient for {name}"
                );
                reached += 1;
            } else {
                assert!(g.is_none(), "gradient leaked to {name} (owner {owner})");
            }
        }
        assert_eq!(reached, 6, "{owner}");
    }

    #[test]
    fn critic_loss_gradient_reaches_only_that_critic() {
        let (m, mut replay) = small(Minibatch::PerAgent);
        for i in 0..3 {
            let bt = batch(&m, &mut replay);
            let next = m.target_actions(&bt.xn).unwrap();
            let grads = m.critic_loss(i, &bt, &next).unwrap().backward().unwrap();
            assert_grads_only_under(&m, &grads, &format!("agent{i}.critic."));
        }
    }

    #[test]
    fn actor_loss_gradient_reaches_only_that_actor() {
        let (m, mut replay) = small(Minibatch::PerAgent);
        for i in 0..3 {
            let bt = batch(&m, &mut replay);
            let grads = m.actor_loss(i, &bt).unwrap().backward().unwrap();
            assert_grads_only_under(&m, &grads, &format!("agent{i}.actor."));
        }
    }

    #[test]
    fn td_target_masks_done() {
        let dev = Device::Cpu;
        let r = Tensor::new(&[[1.0f32], [2.0]], &dev).unwrap();
        let done = Tensor::new(&[[1.0f32], [0.0]], &dev).unwrap();
        let q = Tensor::new(&[[10.0f32], [10.0]], &dev).unwrap();
        let y = td_target(&r, &done, &q, 0.5)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>();
        assert_eq!(y.unwrap(), vec![1.0, 7.0]);
    }

    #[test]
    fn update_moves_online_and_targets_by_tau() {
        for mb in [Minibatch::PerAgent, Minibatch::Shared] {
            let (mut m, mut replay) = small(mb);
            let before: Vec<Vec<f32>> = m
                .all_vars()
                .iter()
                .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
                .collect();
            let stats = m.update(&mut replay).unwrap();
            assert_eq!(stats.critic_loss.len(), 3);
            assert!(
                stats
                    .critic_loss
                    .iter()
                    .chain(&stats.actor_loss)
                    .all(|v| v.is_finite())
            );
            assert_eq!(m.updates(), 1);
            let vars = m.all_vars();
            // Every online network changed, and each target moved by exactly τ towards the
            // online network's new value (targets started equal to the online networks).
            for ag in m.agents() {
                assert_eq!(ag.optimizers().0.step_count(), 1);
                for (online, target) in [
                    (&ag.actor, &ag.target_actor),
                    (&ag.critic, &ag.target_critic),
                ] {
                    for ((_, o), (name, t)) in online.named_vars().iter().zip(target.named_vars()) {
                        let k = vars.iter().position(|(n, _)| *n == name).unwrap();
                        let t0 = &before[k];
                        let o1: Vec<f32> = o.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                        let t1: Vec<f32> = t.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                        for ((&a, &b), &c) in t0.iter().zip(&o1).zip(&t1) {
                            assert_eq!(c, a + 0.01f32 * (b - a), "{name}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn layout_mismatch_rejected() {
        let (mut m, _) = small(Minibatch::PerAgent);
        let mut other = random_replay(&AgentLayout::uniform(3, 3).unwrap(), 32, 1).unwrap();
        assert!(matches!(
            m.update(&mut other),
            Err(MaddpgError::InvalidLayout(_))
        ));
    }
}
