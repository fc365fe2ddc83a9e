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
//!
//! A buffer made [`ReplayBuffer::with_neighbours`] also holds, per row, each agent's observed
//! neighbours at x and at x' (`k` slots per agent, in the order of the observation's
//! neighbour entries, −1.0 for an absent one; `critic_neighbour_actions`): pushed with
//! [`ReplayBuffer::push_with_neighbours`], sampled with the same draws as the row
//! ([`ReplayBuffer::sample_with_neighbours`]). Every stored slot is −1 or another agent's
//! index. A buffer without them (k = 0) stores, samples and saves exactly what it did before.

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

/// The neighbour slots of a minibatch's rows (`[len, N·k]` each, −1.0 = absent), drawn with
/// the rows of a [`Batch`]; empty when the buffer holds none.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NeighbourBatch {
    /// Each agent's neighbours at x.
    pub neighbours: Vec<f32>,
    /// Each agent's neighbours at x'.
    pub next_neighbours: Vec<f32>,
}

/// Ring buffer of joint transitions with its own sampling generator.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    layout: AgentLayout,
    /// Neighbour slots per agent (0: none stored).
    k: usize,
    /// `[len, N·k]`: each agent's neighbours at x.
    nbr: Vec<f32>,
    /// `[len, N·k]`: each agent's neighbours at x'.
    next_nbr: Vec<f32>,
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
            k: 0,
            nbr: Vec::new(),
            next_nbr: Vec::new(),
            layout,
        })
    }

    /// An empty buffer that also stores `k` neighbour slots per agent at x and x' (module
    /// doc). `k` = 0 is [`ReplayBuffer::new`].
    pub fn with_neighbours(
        layout: AgentLayout,
        capacity: usize,
        seed: u64,
        k: usize,
    ) -> Result<Self> {
        let mut buf = Self::new(layout, capacity, seed)?;
        buf.k = k;
        Ok(buf)
    }

    /// [`ReplayBuffer::random`] with `k` random neighbour slots per agent (another agent's
    /// index or −1), for the learner's tests and benchmarks.
    pub fn random_with_neighbours(
        layout: &AgentLayout,
        rows: usize,
        seed: u64,
        k: usize,
    ) -> Result<ReplayBuffer> {
        let plain = Self::random(layout, rows, seed)?;
        let mut buf = Self::with_neighbours(layout.clone(), rows.max(1), seed, k)?;
        let n = layout.n_agents();
        let mut rng = seeded_rng(seed, 8);
        let mut draw = |i: usize| -> f32 {
            let j = rng.random_range(0..n + 1);
            if j == n || j == i { -1.0 } else { j as f32 }
        };
        let c = plain.contents().rows;
        let (d, a) = (layout.joint_obs_dim(), n * ACTION_DIM);
        for r in 0..rows {
            let nbr: Vec<f32> = (0..n * k).map(|s| draw(s / k)).collect();
            let next: Vec<f32> = (0..n * k).map(|s| draw(s / k)).collect();
            let done: Vec<bool> = c.done[r * n..(r + 1) * n]
                .iter()
                .map(|&v| v == 1.0)
                .collect();
            buf.push_with_neighbours(
                &Transition {
                    obs: &c.obs[r * d..(r + 1) * d],
                    actions: &c.actions[r * a..(r + 1) * a],
                    rewards: &c.rewards[r * n..(r + 1) * n],
                    next_obs: &c.next_obs[r * d..(r + 1) * d],
                    done: &done,
                },
                &nbr,
                &next,
            )?;
        }
        Ok(buf)
    }

    /// Neighbour slots stored per agent (0: none).
    pub fn neighbours_per_agent(&self) -> usize {
        self.k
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
    /// every value is finite; on error nothing is stored. A buffer that stores neighbours
    /// takes [`ReplayBuffer::push_with_neighbours`] only.
    pub fn push(&mut self, t: &Transition<'_>) -> Result<()> {
        if self.k > 0 {
            return Err(MaddpgError::InputLength {
                what: "neighbour slots (this buffer stores them: push_with_neighbours)".into(),
                expected: self.layout.n_agents() * self.k,
                got: 0,
            });
        }
        self.push_rows(t)
    }

    /// [`ReplayBuffer::push`] with each agent's `k` neighbour slots at x (`neighbours`) and at
    /// x' (`next_neighbours`), `N·k` values each, agent by agent: −1.0 (absent) or another
    /// agent's index. On error nothing is stored.
    pub fn push_with_neighbours(
        &mut self,
        t: &Transition<'_>,
        neighbours: &[f32],
        next_neighbours: &[f32],
    ) -> Result<()> {
        let (n, k) = (self.layout.n_agents(), self.k);
        for (what, v) in [
            ("neighbours", neighbours),
            ("next neighbours", next_neighbours),
        ] {
            if v.len() != n * k {
                return Err(MaddpgError::InputLength {
                    what: what.into(),
                    expected: n * k,
                    got: v.len(),
                });
            }
            if let Some(index) = v.iter().enumerate().position(|(s, &j)| {
                !(j == -1.0
                    || (j >= 0.0 && j < n as f32 && j.fract() == 0.0 && j as usize != s / k))
            }) {
                return Err(MaddpgError::InvalidLayout(format!(
                    "{what}: slot {index} holds {}, not −1 nor another agent's index",
                    v[index]
                )));
            }
        }
        let (len, cursor) = (self.len, self.cursor);
        self.push_rows(t)?;
        if len < self.capacity {
            self.nbr.extend_from_slice(neighbours);
            self.next_nbr.extend_from_slice(next_neighbours);
        } else {
            let w = n * k;
            self.nbr[cursor * w..(cursor + 1) * w].copy_from_slice(neighbours);
            self.next_nbr[cursor * w..(cursor + 1) * w].copy_from_slice(next_neighbours);
        }
        Ok(())
    }

    fn push_rows(&mut self, t: &Transition<'_>) -> Result<()> {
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
        self.sample_rows(batch_size, out, None)
    }

    /// [`ReplayBuffer::sample_into`] (the same draws) with the rows' neighbour slots in `nb`.
    pub fn sample_with_neighbours(
        &mut self,
        batch_size: usize,
        out: &mut Batch,
        nb: &mut NeighbourBatch,
    ) -> Result<()> {
        self.sample_rows(batch_size, out, Some(nb))
    }

    fn sample_rows(
        &mut self,
        batch_size: usize,
        out: &mut Batch,
        mut nb: Option<&mut NeighbourBatch>,
    ) -> Result<()> {
        if let Some(nb) = nb.as_deref_mut() {
            nb.neighbours.clear();
            nb.next_neighbours.clear();
        }
        let w = self.layout.n_agents() * self.k;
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
            if let Some(nb) = nb.as_deref_mut() {
                nb.neighbours
                    .extend_from_slice(&self.nbr[k * w..(k + 1) * w]);
                nb.next_neighbours
                    .extend_from_slice(&self.next_nbr[k * w..(k + 1) * w]);
            }
        }
        Ok(())
    }

    /// The stored rows' neighbour slots, in row order 0..len (what a checkpoint stores with
    /// [`ReplayBuffer::contents`]); `None` for a buffer without them.
    pub fn neighbour_contents(&self) -> Option<NeighbourBatch> {
        (self.k > 0).then(|| NeighbourBatch {
            neighbours: self.nbr.clone(),
            next_neighbours: self.next_nbr.clone(),
        })
    }

    /// [`ReplayBuffer::from_contents`] of a buffer with `k` neighbour slots per agent, and
    /// those slots ([`ReplayBuffer::neighbour_contents`]), checking their lengths and values.
    pub fn from_contents_with_neighbours(
        layout: AgentLayout,
        c: ReplayContents,
        k: usize,
        nb: NeighbourBatch,
    ) -> Result<Self> {
        let rows = c.rows.len;
        let n = layout.n_agents();
        let mut buf = Self::from_contents(layout, c)?;
        let w = n * k;
        if nb.neighbours.len() != rows * w || nb.next_neighbours.len() != rows * w {
            return Err(MaddpgError::InvalidLayout(
                "replay contents: the neighbour slots have the wrong length".into(),
            ));
        }
        let valid = |s: usize, j: f32| {
            j == -1.0
                || (j >= 0.0 && j < n as f32 && j.fract() == 0.0 && j as usize != s % w / k.max(1))
        };
        for v in [&nb.neighbours, &nb.next_neighbours] {
            if v.iter().enumerate().any(|(s, &j)| !valid(s, j)) {
                return Err(MaddpgError::InvalidLayout(
                    "replay contents: a neighbour slot is not −1 nor another agent's index".into(),
                ));
            }
        }
        buf.k = k;
        buf.nbr = nb.neighbours;
        buf.next_nbr = nb.next_neighbours;
        Ok(buf)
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
    fn neighbour_slots_ride_with_their_rows() {
        let layout = AgentLayout::uniform(2, 3).unwrap();
        let mut buf = ReplayBuffer::with_neighbours(layout.clone(), 3, 9, 1).unwrap();
        let row = |k: f32| (vec![k; 6], vec![k; 4], vec![k; 2], vec![k + 0.5; 6]);
        let done = [false, false];
        for k in 0..5 {
            let (o, a, r, x) = row(k as f32);
            let t = Transition {
                obs: &o,
                actions: &a,
                rewards: &r,
                next_obs: &x,
                done: &done,
            };
            assert!(
                buf.push(&t).is_err(),
                "a plain push into a buffer of neighbours"
            );
            // Agent 0 sees agent 1 on even rows, nobody on odd ones; agent 1 sees agent 0.
            let nb = if k % 2 == 0 { [1.0, 0.0] } else { [-1.0, 0.0] };
            buf.push_with_neighbours(&t, &nb, &[-1.0, -1.0]).unwrap();
            for bad in [[0.0, 0.0], [1.0, 2.0], [0.5, 0.0], [f32::NAN, 0.0]] {
                assert!(buf.push_with_neighbours(&t, &bad, &nb).is_err(), "{bad:?}");
            }
            assert!(buf.push_with_neighbours(&t, &[1.0], &nb).is_err());
        }
        // Rows 0 and 1 were overwritten by transitions 3 and 4.
        let nb = buf.neighbour_contents().unwrap();
        assert_eq!(nb.neighbours, vec![-1.0, 0.0, 1.0, 0.0, 1.0, 0.0]);
        let (mut b, mut s) = (Batch::default(), NeighbourBatch::default());
        buf.sample_with_neighbours(8, &mut b, &mut s).unwrap();
        for (reward, slots) in b.rewards.chunks_exact(2).zip(s.neighbours.chunks_exact(2)) {
            let even = reward[0] as i32 % 2 == 0;
            assert_eq!(slots, if even { [1.0, 0.0] } else { [-1.0, 0.0] });
        }
        let mut c = ReplayBuffer::from_contents_with_neighbours(
            layout,
            buf.contents(),
            1,
            buf.neighbour_contents().unwrap(),
        )
        .unwrap();
        let (mut b2, mut s2) = (Batch::default(), NeighbourBatch::default());
        buf.sample_with_neighbours(8, &mut b, &mut s).unwrap();
        c.sample_with_neighbours(8, &mut b2, &mut s2).unwrap();
        assert_eq!((b, s), (b2, s2));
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
