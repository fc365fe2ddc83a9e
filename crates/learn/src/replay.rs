//! The replay buffer D of MADDPG: a ring of joint transitions in flat `Vec<f32>` arrays.
//!
//! Row k holds one joint transition (x, a_1..a_N, r_1..r_N, x', done_1..done_N): the joint
//! observation and next observation (agents' observations concatenated in agent order), the
//! joint action, and each agent's reward and done flag (1.0 = the episode ended for that
//! agent, so no value is bootstrapped from x'). Arrays reserve `capacity` rows up front but
//! grow as rows are written, so untouched capacity costs no physical memory. Once full, the
//! oldest row is overwritten. Minibatch indices are drawn uniformly with replacement (as the
//! reference implementation) from the buffer's own seeded ChaCha generator, whose position is
//! part of the buffer's saved state: a restored buffer samples exactly what the original would.
//! Non-finite values are rejected at `push`, so the buffer never holds NaN or infinity.

use rand::Rng;

use super::error::{MaddpgError, Result};
use super::layout::{ACTION_DIM, AgentLayout, check_input};
use super::rng_state::{MaddpgRng, RngState, seeded_rng};

/// RNG stream of replay sampling (weight init uses another stream of the same seed).
pub(crate) const REPLAY_STREAM: u64 = 1;

/// One joint transition, borrowed from the caller. All slices are in agent order.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// Joint observation x (length = sum of observation sizes).
    pub obs: &'a [f32],
    /// Joint action (length = 2·N), as executed (with exploration noise).
    pub actions: &'a [f32],
    /// Each agent's reward (length N).
    pub rewards: &'a [f32],
    /// Joint next observation x'.
    pub next_obs: &'a [f32],
    /// Each agent's terminal flag (length N): true when no value follows x'.
    pub done: &'a [bool],
}

/// A minibatch in host memory, row-major `[batch, width]`; reused between updates.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    /// Rows in the batch.
    pub len: usize,
    /// `[len, joint_obs_dim]`.
    pub obs: Vec<f32>,
    /// `[len, 2N]`.
    pub actions: Vec<f32>,
    /// `[len, N]`.
    pub rewards: Vec<f32>,
    /// `[len, joint_obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[len, N]`, 1.0 where done.
    pub done: Vec<f32>,
}

/// Ring buffer of joint transitions with its own sampling generator.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    layout: AgentLayout,
    capacity: usize,
    /// Rows written so far, capped at `capacity`.
    len: usize,
    /// Row the next push writes.
    cursor: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    done: Vec<f32>,
    rng: MaddpgRng,
}

/// Full contents of a buffer, in row order 0..len (what a checkpoint stores).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayContents {
    /// Ring capacity.
    pub capacity: usize,
    /// Row the next push writes.
    pub cursor: usize,
    /// Sampling generator position.
    pub rng: RngState,
    /// Stored rows, `len` of them.
    pub rows: Batch,
}

impl ReplayBuffer {
    /// A buffer of `rows` random transitions for `layout` (values in [−1, 1]), seeded: the
    /// workload of the learner's benchmarks and tests.
    pub fn random(layout: &AgentLayout, rows: usize, seed: u64) -> Result<ReplayBuffer> {
        let mut buf = ReplayBuffer::new(layout.clone(), rows.max(1), seed)?;
        let mut rng = seeded_rng(seed, 7);
        let (d, n) = (layout.joint_obs_dim(), layout.n_agents());
        let mut draw =
            |k: usize| -> Vec<f32> { (0..k).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect() };
        for k in 0..rows {
            let (obs, actions, rewards, next_obs) =
                (draw(d), draw(n * ACTION_DIM), draw(n), draw(d));
            let done: Vec<bool> = (0..n).map(|_| k % 25 == 24).collect();
            buf.push(&Transition {
                obs: &obs,
                actions: &actions,
                rewards: &rewards,
                next_obs: &next_obs,
                done: &done,
            })?;
        }
        Ok(buf)
    }

    /// An empty buffer of `capacity` rows (≥ 1) for `layout`, sampling from a generator
    /// seeded by `seed`.
    pub fn new(layout: AgentLayout, capacity: usize, seed: u64) -> Result<Self> {
        if capacity == 0 {
            return Err(MaddpgError::InvalidConfig {
                key: "buffer_capacity",
                reason: "must be at least 1".into(),
            });
        }
        let (d, n) = (layout.joint_obs_dim(), layout.n_agents());
        // Reserve address space for every array up front (pages are touched only when rows are
        // written); a capacity that cannot be reserved is a config error, not an abort.
        let reserve = |width: usize| -> Result<Vec<f32>> {
            let mut v = Vec::new();
            capacity
                .checked_mul(width)
                .ok_or(())
                .and_then(|len| v.try_reserve_exact(len).map_err(|_| ()))
                .map_err(|()| MaddpgError::InvalidConfig {
                    key: "buffer_capacity",
                    reason: format!("cannot reserve {capacity} rows of {width} values"),
                })?;
            Ok(v)
        };
        Ok(Self {
            capacity,
            len: 0,
            cursor: 0,
            obs: reserve(d)?,
            actions: reserve(n * ACTION_DIM)?,
            rewards: reserve(n)?,
            next_obs: reserve(d)?,
            done: reserve(n)?,
            rng: seeded_rng(seed, REPLAY_STREAM),
            layout,
        })
    }

    /// The agent layout of stored rows.
    pub fn layout(&self) -> &AgentLayout {
        &self.layout
    }

    /// Transitions stored (≤ capacity).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Ring capacity in transitions.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Stores one transition, overwriting the oldest when full. Checks every length and that
    /// every value is finite; on error nothing is stored.
    pub fn push(&mut self, t: &Transition<'_>) -> Result<()> {
        let (d, n) = (self.layout.joint_obs_dim(), self.layout.n_agents());
        check_input(|| "joint observation".into(), t.obs, d)?;
        check_input(|| "joint action".into(), t.actions, n * ACTION_DIM)?;
        check_input(|| "rewards".into(), t.rewards, n)?;
        check_input(|| "joint next observation".into(), t.next_obs, d)?;
        if t.done.len() != n {
            return Err(MaddpgError::InputLength {
                what: "done flags".into(),
                expected: n,
                got: t.done.len(),
            });
        }
        let done = t.done.iter().map(|&b| if b { 1.0 } else { 0.0 });
        if self.len < self.capacity {
            self.obs.extend_from_slice(t.obs);
            self.actions.extend_from_slice(t.actions);
            self.rewards.extend_from_slice(t.rewards);
            self.next_obs.extend_from_slice(t.next_obs);
            self.done.extend(done);
            self.len += 1;
        } else {
            let k = self.cursor;
            let a = n * ACTION_DIM;
            self.obs[k * d..(k + 1) * d].copy_from_slice(t.obs);
            self.actions[k * a..(k + 1) * a].copy_from_slice(t.actions);
            self.rewards[k * n..(k + 1) * n].copy_from_slice(t.rewards);
            self.next_obs[k * d..(k + 1) * d].copy_from_slice(t.next_obs);
            for (dst, src) in self.done[k * n..(k + 1) * n].iter_mut().zip(done) {
                *dst = src;
            }
        }
        self.cursor = (self.cursor + 1) % self.capacity;
        Ok(())
    }

    /// Draws `batch_size` rows uniformly with replacement into `out` (reusing its storage).
    pub fn sample_into(&mut self, batch_size: usize, out: &mut Batch) -> Result<()> {
        if self.len == 0 {
            return Err(MaddpgError::EmptyReplay);
        }
        let (d, n) = (self.layout.joint_obs_dim(), self.layout.n_agents());
        let a = n * ACTION_DIM;
        out.len = batch_size;
        for v in [
            &mut out.obs,
            &mut out.actions,
            &mut out.rewards,
            &mut out.next_obs,
            &mut out.done,
        ] {
            v.clear();
        }
        for _ in 0..batch_size {
            let k = self.rng.random_range(0..self.len);
            out.obs.extend_from_slice(&self.obs[k * d..(k + 1) * d]);
            out.actions
                .extend_from_slice(&self.actions[k * a..(k + 1) * a]);
            out.rewards
                .extend_from_slice(&self.rewards[k * n..(k + 1) * n]);
            out.next_obs
                .extend_from_slice(&self.next_obs[k * d..(k + 1) * d]);
            out.done.extend_from_slice(&self.done[k * n..(k + 1) * n]);
        }
        Ok(())
    }

    /// Row the next push writes.
    pub fn cursor(&self) -> usize {
        self.cursor
    }

    /// The sampling generator's position (what [`ReplayBuffer::contents`] records, without
    /// copying the rows): for callers that store the rows themselves.
    pub fn rng_state(&self) -> RngState {
        RngState::capture(&self.rng)
    }

    /// Everything needed to rebuild this buffer exactly.
    pub fn contents(&self) -> ReplayContents {
        ReplayContents {
            capacity: self.capacity,
            cursor: self.cursor,
            rng: RngState::capture(&self.rng),
            rows: Batch {
                len: self.len,
                obs: self.obs.clone(),
                actions: self.actions.clone(),
                rewards: self.rewards.clone(),
                next_obs: self.next_obs.clone(),
                done: self.done.clone(),
            },
        }
    }

    /// Rebuilds a buffer from [`ReplayBuffer::contents`], checking every array's length.
    pub fn from_contents(layout: AgentLayout, c: ReplayContents) -> Result<Self> {
        let (d, n) = (layout.joint_obs_dim(), layout.n_agents());
        let rows = c.rows.len;
        let bad = |what: &str| MaddpgError::InvalidLayout(format!("replay contents: {what}"));
        if c.capacity == 0 || rows > c.capacity || c.cursor >= c.capacity {
            return Err(bad("capacity, length and cursor disagree"));
        }
        if rows < c.capacity && c.cursor != rows {
            return Err(bad(
                "cursor of a buffer that is not full must equal its length",
            ));
        }
        let sizes = [
            (c.rows.obs.len(), rows * d, "obs"),
            (c.rows.actions.len(), rows * n * ACTION_DIM, "actions"),
            (c.rows.rewards.len(), rows * n, "rewards"),
            (c.rows.next_obs.len(), rows * d, "next_obs"),
            (c.rows.done.len(), rows * n, "done"),
        ];
        if let Some((_, _, what)) = sizes.iter().find(|(got, want, _)| got != want) {
            return Err(bad(&format!("`{what}` has the wrong length")));
        }
        let mut buf = Self::new(layout, c.capacity, 0)?;
        buf.len = rows;
        buf.cursor = c.cursor;
        buf.obs.extend_from_slice(&c.rows.obs);
        buf.actions.extend_from_slice(&c.rows.actions);
        buf.rewards.extend_from_slice(&c.rows.rewards);
        buf.next_obs.extend_from_slice(&c.rows.next_obs);
        buf.done.extend_from_slice(&c.rows.done);
        buf.rng = c.rng.restore()?;
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push_k(buf: &mut ReplayBuffer, k: f32) {
        let obs = [k, k, k];
        let next = [k + 0.5; 3];
        buf.push(&Transition {
            obs: &obs,
            actions: &[k, -k],
            rewards: &[k],
            next_obs: &next,
            done: &[k as i32 % 2 == 0],
        })
        .unwrap();
    }

    #[test]
    fn ring_overwrites_oldest() {
        let layout = AgentLayout::uniform(1, 3).unwrap();
        let mut buf = ReplayBuffer::new(layout, 3, 0).unwrap();
        for k in 0..5 {
            push_k(&mut buf, k as f32);
        }
        assert_eq!(buf.len(), 3);
        // Rows 0 and 1 were overwritten by transitions 3 and 4.
        assert_eq!(buf.contents().rows.rewards, vec![3.0, 4.0, 2.0]);
        assert_eq!(buf.contents().rows.done, vec![0.0, 1.0, 1.0]);
    }

    #[test]
    fn bad_input_rejected_and_nothing_stored() {
        let layout = AgentLayout::uniform(1, 3).unwrap();
        let mut buf = ReplayBuffer::new(layout, 3, 0).unwrap();
        let t = Transition {
            obs: &[0.0, f32::NAN, 0.0],
            actions: &[0.0, 0.0],
            rewards: &[0.0],
            next_obs: &[0.0; 3],
            done: &[false],
        };
        assert!(matches!(
            buf.push(&t),
            Err(MaddpgError::NonFinite { index: 1, .. })
        ));
        let t = Transition {
            obs: &[0.0; 2],
            ..t
        };
        assert!(matches!(buf.push(&t), Err(MaddpgError::InputLength { .. })));
        assert!(buf.is_empty());
        let huge = ReplayBuffer::new(AgentLayout::uniform(1, 3).unwrap(), usize::MAX / 2, 0);
        assert!(matches!(
            huge,
            Err(MaddpgError::InvalidConfig {
                key: "buffer_capacity",
                ..
            })
        ));
        assert!(matches!(
            buf.sample_into(2, &mut Batch::default()),
            Err(MaddpgError::EmptyReplay)
        ));
    }

    #[test]
    fn restored_buffer_samples_identically() {
        let layout = AgentLayout::uniform(1, 3).unwrap();
        let mut a = ReplayBuffer::new(layout.clone(), 4, 9).unwrap();
        for k in 0..6 {
            push_k(&mut a, k as f32);
        }
        let mut scratch = Batch::default();
        a.sample_into(3, &mut scratch).unwrap();
        let mut b = ReplayBuffer::from_contents(layout, a.contents()).unwrap();
        let (mut x, mut y) = (Batch::default(), Batch::default());
        for _ in 0..5 {
            a.sample_into(7, &mut x).unwrap();
            b.sample_into(7, &mut y).unwrap();
            assert_eq!(x, y);
        }
        push_k(&mut a, 10.0);
        push_k(&mut b, 10.0);
        assert_eq!(a.contents(), b.contents());
    }
}
