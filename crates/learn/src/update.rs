//! The MADDPG learner (Lowe et al. 2017, Algorithm 1): per agent an actor μ_i(o_i), a
//! centralized critic Q_i(x, a_1..a_N), their target copies and two Adam optimizers.
//!
//! One [`Maddpg::update`] does, for every agent i, in agent order:
//! 1. draw a minibatch (its own, or one shared by all agents — `MaddpgConfig::minibatch`);
//! 2. TD target y = r_i + γ·(1 − done_i)·Q'_i(x', μ'_1(o'_1)..μ'_N(o'_N)) (eq. 12) — the
//!    target networks are only run forward, so no gradient reaches them or flows through y;
//!    the (1 − done) mask stops bootstrapping past the end of an episode;
//! 3. critic loss mean((y − Q_i(x, a))²) (eq. 11); its gradient is formed for, and applied
//!    to, critic i only (clipped Adam step);
//! 4. actor loss −mean(Q_i(x, a_1..μ_i(o_i)..a_N)) + `actor_reg`·mean(pre-tanh²) (eq. 13) on
//!    critic i as just updated, the other agents' actions taken from the batch; the gradient
//!    flows through critic i without changing it and is applied to actor i only;
//!
//! (during the first `MaddpgConfig::critic_warmup` updates step 4 is left out: the critics
//! learn while the actors hold, and the actor entries of [`UpdateStats`] are 0;)
//! then soft-updates every target network, θ' ← θ' + τ(θ − θ'), after all agents stepped, as
//! the paper's algorithm does. Within one update agent i's steps read no parameter that agent
//! j ≠ i changes, so agent order changes nothing but the order of minibatch draws.
//! The gradients are formed by the hand-written passes of `agent_step`/`backprop` (faster than
//! candle's autodiff at these sizes); `autodiff_check` tests them against candle's autodiff.
//! Everything random comes from seeded generators; the learner holds no hidden state besides
//! parameters, Adam state and the update counter, all of which a checkpoint stores.
//!
//! **Shared** (`MaddpgConfig::shared`): the agents are identical robots, so there is one
//! actor μ(o) and one critic Q(o_i, a_i) (`AgentNets` named `shared.*`) for all of them. An
//! update draws `batch_size` joint transitions and treats each as N rows (o_i, a_i, r_i, o'_i)
//! — the joint row `[o_1 | … | o_N]` of a uniform layout *is* N agent rows in memory, so no
//! copy is made — then runs the same critic and actor steps as above on those rows with
//! the TD target r_i + γ·Q'(o'_i, μ'(o'_i)). Nothing in either network's input depends on N,
//! so a shared learner and its actor fit any team size; `actor(i)` is the same actor for
//! every i.
//!
//! **Neighbour actions** (`MaddpgConfig::critic_neighbour_actions`, shared only;
//! [`Maddpg::with_neighbours`]): the critic is Q(o_i, a_i, a_j1..a_jk) — besides its own
//! action, the actions of the k robots agent i observes as neighbours, in the order of
//! o_i's neighbour entries, (0, 0) for an absent entry. The replay buffer holds each
//! agent's neighbour slots at x and at x' (`ReplayBuffer::with_neighbours`); a_j at x comes
//! from the batch, and the TD target is r_i + γ·Q'(o'_i, μ'(o'_i), μ'(o'_j'1)..μ'(o'_j'k))
//! with j' the neighbours observed at x' (the target actor run on every agent's o'). The
//! actor loss −mean(Q(o_i, μ(o_i), a_j1..a_jk)) takes the neighbours' actions from the batch
//! and its gradient flows through agent i's own action only. The input is still
//! N-independent (k is the observation's neighbour count). Without it nothing changes.

use crate::tensor::TensorResult;
use candle_core::{D, Device, Tensor, Var};

use super::adam::{Adam, AdamParams};
use super::agent_step::{
    actor_loss_grad, actor_loss_grad_with, critic_loss_grad, critic_loss_grad_with, target_actions,
};
use super::config::{MaddpgConfig, Minibatch};
use super::error::{MaddpgError, Result};
use super::layout::{ACTION_DIM, AgentLayout};
use super::network::{Mlp, OutputActivation};
use super::policy::Actor;
use super::replay::{Batch, NeighbourBatch, ReplayBuffer};
use super::rng_state::seeded_rng;

/// RNG stream of weight initialisation.
const INIT_STREAM: u64 = 0;

/// Networks and optimizers of one agent.
#[derive(Debug)]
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

/// The MADDPG learner for N agents.
#[derive(Debug)]
pub struct Maddpg {
    config: MaddpgConfig,
    layout: AgentLayout,
    seed: u64,
    agents: Vec<AgentNets>,
    updates: u64,
    scratch: Vec<Batch>,
    /// The layout of one agent's rows (`shared` only): one agent of the common obs size.
    row_layout: Option<AgentLayout>,
    /// Neighbours whose actions the critic sees (`critic_neighbour_actions`; 0: none).
    neighbours: usize,
    /// The neighbour slots of the last minibatch (when `neighbours` > 0).
    nb_scratch: NeighbourBatch,
}

impl Maddpg {
    /// Fresh networks for `layout`, initialised from `seed` (targets start as copies of the
    /// online networks). Validates `config`.
    pub fn new(config: MaddpgConfig, layout: AgentLayout, seed: u64) -> Result<Self> {
        Self::with_neighbours(config, layout, seed, 0)
    }

    /// [`Maddpg::new`] for a critic that sees the actions of `neighbours` observed
    /// neighbours (module doc, "Neighbour actions"): `config.critic_neighbour_actions` needs
    /// `neighbours` ≥ 1; without that key `neighbours` is ignored.
    pub fn with_neighbours(
        config: MaddpgConfig,
        layout: AgentLayout,
        seed: u64,
        neighbours: usize,
    ) -> Result<Self> {
        config.validate()?;
        let neighbours = if config.critic_neighbour_actions {
            if neighbours == 0 {
                return Err(MaddpgError::InvalidConfig {
                    key: "critic_neighbour_actions",
                    reason: "the observation holds no neighbours".into(),
                });
            }
            neighbours
        } else {
            0
        };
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
        let row_layout = if config.shared {
            let d = layout.obs_dim(0);
            if layout.obs_dims().iter().any(|&o| o != d) {
                return Err(MaddpgError::InvalidLayout(format!(
                    "a shared actor needs one observation size for every agent, not {:?}",
                    layout.obs_dims()
                )));
            }
            Some(AgentLayout::uniform(1, d)?)
        } else {
            None
        };
        // Shared: one set of networks, for an agent of the row layout.
        let (net_layout, names): (&AgentLayout, Vec<String>) = match &row_layout {
            Some(rows) => (rows, vec!["shared".to_string()]),
            None => (
                &layout,
                (0..layout.n_agents())
                    .map(|i| format!("agent{i}"))
                    .collect(),
            ),
        };
        let mut agents = Vec::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            let mut a_sizes = vec![net_layout.obs_dim(i)];
            a_sizes.extend(&config.actor_hidden);
            a_sizes.push(ACTION_DIM);
            let mut c_sizes = vec![net_layout.critic_input_dim() + neighbours * ACTION_DIM];
            c_sizes.extend(&config.critic_hidden);
            c_sizes.push(1);
            let actor = Mlp::new(
                &format!("{name}.actor"),
                &a_sizes,
                OutputActivation::Tanh,
                &mut rng,
                &device,
            )?;
            let critic = Mlp::new(
                &format!("{name}.critic"),
                &c_sizes,
                OutputActivation::Linear,
                &mut rng,
                &device,
            )?;
            let target_actor = actor.duplicate(&format!("{name}.target_actor"))?;
            let target_critic = critic.duplicate(&format!("{name}.target_critic"))?;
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
            scratch: Vec::new(),
            row_layout,
            neighbours,
            nb_scratch: NeighbourBatch::default(),
        })
    }

    /// Neighbours whose actions the critic sees (0 unless `critic_neighbour_actions`).
    pub fn neighbours(&self) -> usize {
        self.neighbours
    }

    /// Whether one actor and one critic serve every agent (`MaddpgConfig::shared`).
    pub fn is_shared(&self) -> bool {
        self.row_layout.is_some()
    }

    /// The networks agent `i` uses (checked against the layout).
    fn net_index(&self, i: usize) -> Result<usize> {
        self.layout.check_agent(i)?;
        Ok(if self.is_shared() { 0 } else { i })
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

    /// Networks and optimizers of every agent (one entry when shared).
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
        let k = self.net_index(i)?;
        self.agents[k].actor.to_actor()
    }

    /// Sets actor i and its target copy to `actor`'s weights (e.g. an online trainer that
    /// starts from the policy the robots run). The shapes must equal the learner's; the Adam
    /// state is left as is.
    pub fn load_actor(&mut self, i: usize, actor: &Actor) -> Result<()> {
        let k = self.net_index(i)?;
        let ag = &self.agents[k];
        let sizes = ag.actor.sizes();
        let layers = actor.layers();
        let matches = layers.len() + 1 == sizes.len()
            && layers
                .iter()
                .zip(sizes.windows(2))
                .all(|(l, w)| l.fan_in == w[0] && l.fan_out == w[1]);
        if !matches {
            return Err(MaddpgError::InvalidLayout(format!(
                "actor of agent {i} has sizes {sizes:?}; the weights given do not fit them"
            )));
        }
        for net in [&ag.actor, &ag.target_actor] {
            for (k, l) in layers.iter().enumerate() {
                let (w, b) = net.layer(k);
                w.set(
                    &Tensor::from_vec(l.weight.clone(), (l.fan_in, l.fan_out), &Device::Cpu)
                        .tensor()?,
                )
                .tensor()?;
                b.set(&Tensor::from_vec(l.bias.clone(), l.fan_out, &Device::Cpu).tensor()?)
                    .tensor()?;
            }
        }
        Ok(())
    }

    /// Actor i's trainable network.
    pub fn actor_net(&self, i: usize) -> Result<&Mlp> {
        let k = self.net_index(i)?;
        Ok(&self.agents[k].actor)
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
        if replay.neighbours_per_agent() != self.neighbours {
            return Err(MaddpgError::InvalidLayout(format!(
                "replay buffer holds {} neighbour slots per agent, the critic sees {}",
                replay.neighbours_per_agent(),
                self.neighbours
            )));
        }
        let n = self.agents.len();
        let n_batches = match self.config.minibatch {
            _ if self.is_shared() => 1,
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
        if self.neighbours > 0 {
            replay.sample_with_neighbours(
                self.config.batch_size,
                &mut scratch[0],
                &mut self.nb_scratch,
            )?;
        } else {
            for b in scratch.iter_mut() {
                replay.sample_into(self.config.batch_size, b)?;
            }
        }
        if let Some(rows) = self.row_layout.clone() {
            return self.shared_update(&rows, &mut scratch[0]);
        }
        let actor_steps = self.actor_steps();
        let mut stats = UpdateStats::default();
        let mut shared_next_act: Option<Vec<f32>> = None;
        for i in 0..self.agents.len() {
            let batch = &scratch[i.min(scratch.len() - 1)];
            // Target actions of a shared minibatch are the same for every agent: compute once.
            let next_act = match (&shared_next_act, scratch.len()) {
                (Some(a), 1) => a.clone(),
                _ => target_actions(&self.agents, &self.layout, &batch.next_obs, batch.len)?,
            };
            let (loss, grads) = critic_loss_grad(
                &self.agents[i],
                i,
                &self.layout,
                batch,
                &next_act,
                self.config.gamma,
            )?;
            let ag = &mut self.agents[i];
            let info = ag.critic_opt.step(&ag.critic_vars, &grads)?;
            stats.critic_loss.push(loss);
            stats.critic_grad_norm.push(info.grad_norm);

            if actor_steps {
                // The actor step sees critic i as just updated (as the reference
                // implementation).
                let (loss, grads) = actor_loss_grad(
                    &self.agents[i],
                    i,
                    &self.layout,
                    batch,
                    self.config.actor_reg,
                )?;
                let ag = &mut self.agents[i];
                let info = ag.actor_opt.step(&ag.actor_vars, &grads)?;
                stats.actor_loss.push(loss);
                stats.actor_grad_norm.push(info.grad_norm);
            } else {
                stats.actor_loss.push(0.0);
                stats.actor_grad_norm.push(0.0);
            }
            if scratch.len() == 1 {
                shared_next_act = Some(next_act);
            }
        }
        let tau = self.config.tau;
        for ag in &self.agents {
            ag.target_actor.soft_update_from(&ag.actor, tau)?;
            ag.target_critic.soft_update_from(&ag.critic, tau)?;
        }
        self.updates += 1;
        Ok(stats)
    }

    /// The shared update (module doc, "Shared") on a minibatch of joint transitions: its
    /// `len × N` agent rows, in place.
    fn shared_update(&mut self, rows: &AgentLayout, batch: &mut Batch) -> Result<UpdateStats> {
        let joint = batch.len;
        batch.len = joint * self.layout.n_agents();
        let result = self.shared_step(rows, batch);
        batch.len = joint;
        result
    }

    fn shared_step(&mut self, rows: &AgentLayout, batch: &Batch) -> Result<UpdateStats> {
        let next_act = target_actions(&self.agents, rows, &batch.next_obs, batch.len)?;
        let ag = &self.agents[0];
        // With neighbour actions: the critic's action blocks [a_i | a_j1..a_jk] at x (from
        // the batch) and at x' (target actions).
        let k = self.neighbours;
        let blocks = (k > 0).then(|| {
            let n = self.layout.n_agents();
            (
                neighbour_block(&batch.actions, &self.nb_scratch.neighbours, n, k),
                neighbour_block(&next_act, &self.nb_scratch.next_neighbours, n, k),
            )
        });
        let aw = (k + 1) * ACTION_DIM;
        let (critic_loss, grads) = match &blocks {
            None => critic_loss_grad(ag, 0, rows, batch, &next_act, self.config.gamma)?,
            Some((cur, next)) => {
                critic_loss_grad_with(ag, 0, rows, batch, cur, next, aw, self.config.gamma)?
            }
        };
        let ag = &mut self.agents[0];
        let critic_info = ag.critic_opt.step(&ag.critic_vars, &grads)?;
        let (actor_loss, actor_grad_norm) = if self.actor_steps() {
            let reg = self.config.actor_reg;
            let (loss, grads) = match &blocks {
                None => actor_loss_grad(&self.agents[0], 0, rows, batch, reg)?,
                Some((cur, _)) => {
                    actor_loss_grad_with(&self.agents[0], 0, rows, batch, cur, aw, 0, reg)?
                }
            };
            let ag = &mut self.agents[0];
            (loss, ag.actor_opt.step(&ag.actor_vars, &grads)?.grad_norm)
        } else {
            (0.0, 0.0)
        };
        let ag = &mut self.agents[0];
        let tau = self.config.tau;
        ag.target_actor.soft_update_from(&ag.actor, tau)?;
        ag.target_critic.soft_update_from(&ag.critic, tau)?;
        self.updates += 1;
        Ok(UpdateStats {
            critic_loss: vec![critic_loss],
            actor_loss: vec![actor_loss],
            critic_grad_norm: vec![critic_info.grad_norm],
            actor_grad_norm: vec![actor_grad_norm],
        })
    }

    /// Whether the update about to run steps the actors: the critic warm-up
    /// (`MaddpgConfig::critic_warmup`) is over.
    pub fn actor_steps(&self) -> bool {
        self.updates >= self.config.warmup()
    }

    /// Actor i's actions for a batch of its observations `[B, obs_dim]` through candle.
    pub fn act_batch(&self, i: usize, obs: &Tensor) -> Result<Tensor> {
        let k = self.net_index(i)?;
        Ok(self.agents[k].actor.forward_detached(obs)?.out)
    }

    /// Critic i's Q for joint observations `[B, D]` and joint actions `[B, 2N]` — when shared,
    /// for agent rows: observations `[B, obs_dim]` and actions `[B, 2]` (with neighbour
    /// actions `[B, 2 + 2k]`: own action, then the neighbours' in observation order).
    pub fn q_values(&self, i: usize, x: &Tensor, a: &Tensor) -> Result<Tensor> {
        let k = self.net_index(i)?;
        let input = Tensor::cat(&[x, a], D::Minus1).tensor()?;
        Ok(self.agents[k].critic.forward_detached(&input)?.out)
    }
}

/// The critic's action blocks `[B·N, 2 + 2k]` of agent rows: row b·N + i is agent i's action
/// (`own`, `[B·N, 2]`) followed by the actions of its neighbour slots (`slots`, `[B, N·k]`,
/// indices into the same joint row b; −1 gives (0, 0)).
pub(crate) fn neighbour_block(own: &[f32], slots: &[f32], n: usize, k: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(own.len() * (k + 1));
    for (r, (a, js)) in own
        .chunks_exact(ACTION_DIM)
        .zip(slots.chunks_exact(k))
        .enumerate()
    {
        out.extend_from_slice(a);
        let base = r / n * n;
        for &j in js {
            if j >= 0.0 {
                let q = (base + j as usize) * ACTION_DIM;
                out.extend_from_slice(&own[q..q + ACTION_DIM]);
            } else {
                out.extend_from_slice(&[0.0; ACTION_DIM]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let replay = ReplayBuffer::random(&layout, 64, 5).unwrap();
        (Maddpg::new(cfg, layout, 11).unwrap(), replay)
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
    fn shared_learner_serves_every_agent_with_one_actor_of_obs_input() {
        let cfg = MaddpgConfig {
            batch_size: 16,
            actor_hidden: vec![8, 8],
            critic_hidden: vec![8, 8],
            buffer_capacity: 64,
            learning_starts: 16,
            shared: true,
            ..MaddpgConfig::default()
        };
        let layout = AgentLayout::uniform(3, 4).unwrap();
        let mut replay = ReplayBuffer::random(&layout, 64, 5).unwrap();
        let mut m = Maddpg::new(cfg.clone(), layout, 11).unwrap();
        assert!(m.is_shared());
        assert_eq!(m.agents().len(), 1);
        // The critic's input is one agent's observation and action, whatever N.
        assert_eq!(m.agents()[0].critic.sizes()[0], 4 + ACTION_DIM);
        let before = m.actor(0).unwrap();
        let stats = m.update(&mut replay).unwrap();
        assert_eq!(stats.critic_loss.len(), 1);
        assert!(stats.critic_loss[0].is_finite() && stats.actor_loss[0].is_finite());
        let after = m.actor(0).unwrap();
        assert_ne!(before, after, "the shared actor did not move");
        for i in 1..3 {
            assert_eq!(m.actor(i).unwrap(), after);
        }
        assert!(m.actor(3).is_err());
        // Unequal observation sizes cannot share an actor.
        let mixed = AgentLayout::new(vec![3, 4]).unwrap();
        assert!(matches!(
            Maddpg::new(cfg, mixed, 1),
            Err(MaddpgError::InvalidLayout(_))
        ));
    }

    #[test]
    fn critic_warmup_holds_the_actors_then_releases_them() {
        for shared in [false, true] {
            let cfg = MaddpgConfig {
                batch_size: 16,
                actor_hidden: vec![8, 8],
                critic_hidden: vec![8, 8],
                buffer_capacity: 64,
                learning_starts: 16,
                shared,
                critic_warmup: Some(2),
                ..MaddpgConfig::default()
            };
            let layout = AgentLayout::uniform(3, 4).unwrap();
            let mut replay = ReplayBuffer::random(&layout, 64, 5).unwrap();
            let mut m = Maddpg::new(cfg, layout, 11).unwrap();
            let actors = |m: &Maddpg| (0..3).map(|i| m.actor(i).unwrap()).collect::<Vec<_>>();
            let critic = |m: &Maddpg| -> Vec<f32> {
                m.agents()[0].critic.named_vars()[0]
                    .1
                    .as_tensor()
                    .flatten_all()
                    .unwrap()
                    .to_vec1()
                    .unwrap()
            };
            let (a0, mut c) = (actors(&m), critic(&m));
            for u in 0..2 {
                assert!(!m.actor_steps());
                let stats = m.update(&mut replay).unwrap();
                assert_eq!(
                    actors(&m),
                    a0,
                    "update {u}: the actors held (shared {shared})"
                );
                assert!(stats.actor_loss.iter().all(|&l| l == 0.0));
                assert_eq!(m.agents()[0].optimizers().0.step_count(), 0);
                let c1 = critic(&m);
                assert_ne!(c1, c, "update {u}: the critic learned (shared {shared})");
                c = c1;
            }
            assert!(m.actor_steps());
            let stats = m.update(&mut replay).unwrap();
            assert!(stats.actor_loss.iter().all(|&l| l != 0.0 && l.is_finite()));
            let a1 = actors(&m);
            for i in 0..3 {
                assert_ne!(
                    a1[i], a0[i],
                    "actor {i} moves after the warm-up (shared {shared})"
                );
            }
        }
    }

    #[test]
    fn neighbour_block_puts_the_neighbours_actions_after_the_own() {
        // Two joint rows of N = 3 agents, k = 2 slots each.
        let own: Vec<f32> = (0..12).map(|v| v as f32).collect();
        let slots = [
            1.0, 2.0, /* agent 1 */ -1.0, 0.0, /* agent 2 */ 0.0, -1.0, // row 0
            2.0, -1.0, /* */ -1.0, -1.0, /* */ 1.0, 0.0, // row 1
        ];
        let b = neighbour_block(&own, &slots, 3, 2);
        #[rustfmt::skip]
        let want = [
            0.0, 1.0, 2.0, 3.0, 4.0, 5.0,
            2.0, 3.0, 0.0, 0.0, 0.0, 1.0,
            4.0, 5.0, 0.0, 1.0, 0.0, 0.0,
            6.0, 7.0, 10.0, 11.0, 0.0, 0.0,
            8.0, 9.0, 0.0, 0.0, 0.0, 0.0,
            10.0, 11.0, 8.0, 9.0, 6.0, 7.0,
        ];
        assert_eq!(b, want);
    }

    #[test]
    fn neighbour_critic_sees_k_more_actions_and_needs_its_buffer() {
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
        let mut m = Maddpg::with_neighbours(cfg.clone(), layout.clone(), 11, 2).unwrap();
        assert_eq!(m.neighbours(), 2);
        assert_eq!(m.agents()[0].critic.sizes()[0], 4 + 3 * ACTION_DIM);
        let mut plain = ReplayBuffer::random(&layout, 64, 5).unwrap();
        assert!(matches!(
            m.update(&mut plain),
            Err(MaddpgError::InvalidLayout(_))
        ));
        let mut replay = ReplayBuffer::random_with_neighbours(&layout, 64, 5, 2).unwrap();
        let before = m.actor(0).unwrap();
        let stats = m.update(&mut replay).unwrap();
        assert!(stats.critic_loss[0].is_finite() && stats.actor_loss[0].is_finite());
        assert_ne!(m.actor(0).unwrap(), before);
        // The key needs neighbours and a shared learner; without it k is ignored.
        assert!(Maddpg::new(cfg.clone(), layout.clone(), 1).is_err());
        let unshared = MaddpgConfig {
            shared: false,
            ..cfg.clone()
        };
        assert!(Maddpg::with_neighbours(unshared, layout.clone(), 1, 2).is_err());
        let off = MaddpgConfig {
            critic_neighbour_actions: false,
            ..cfg
        };
        let m = Maddpg::with_neighbours(off, layout, 1, 2).unwrap();
        assert_eq!((m.neighbours(), m.agents()[0].critic.sizes()[0]), (0, 6));
    }

    #[test]
    fn layout_mismatch_rejected() {
        let (mut m, _) = small(Minibatch::PerAgent);
        let mut other = ReplayBuffer::random(&AgentLayout::uniform(3, 3).unwrap(), 32, 1).unwrap();
        assert!(matches!(
            m.update(&mut other),
            Err(MaddpgError::InvalidLayout(_))
        ));
    }
}
