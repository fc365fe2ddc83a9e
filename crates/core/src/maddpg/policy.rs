//! The shipped actor μ_i: weights copied out of candle into plain vectors, and a batch-1
//! forward pass written by hand for the robot processes.
//!
//! Guarantees: `act` runs on the calling thread only (no rayon, no candle), allocates nothing
//! (scratch lives on the stack, widths ≤ [`MAX_ACTOR_WIDTH`]), and sums in a fixed order, so
//! the same weights and observation give bit-identical actions on every call. The output of
//! each component is in [−1, 1] (tanh). Observations with the wrong length or a non-finite
//! value are rejected rather than propagated into an action.

use super::config::MAX_ACTOR_WIDTH;
use super::error::{MaddpgError, Result};
use super::layout::{ACTION_DIM, check_input};

/// One dense layer in host memory: `weight[i * out + j]` connects input i to output j.
#[derive(Debug, Clone, PartialEq)]
pub struct HostLayer {
    /// Input width.
    pub fan_in: usize,
    /// Output width.
    pub fan_out: usize,
    /// Row-major `[fan_in, fan_out]`.
    pub weight: Vec<f32>,
    /// `[fan_out]`.
    pub bias: Vec<f32>,
}

/// A deterministic policy: local observation → 2-D action in [−1, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Actor {
    layers: Vec<HostLayer>,
}

impl Actor {
    /// Builds an actor from host layers, checking that widths chain, the output has
    /// [`ACTION_DIM`] components, no layer is wider than [`MAX_ACTOR_WIDTH`] and every weight is
    /// finite.
    pub fn from_layers(layers: Vec<HostLayer>) -> Result<Self> {
        let bad = |m: String| MaddpgError::InvalidLayout(format!("actor: {m}"));
        let last = layers.last().ok_or_else(|| bad("no layers".into()))?;
        if last.fan_out != ACTION_DIM {
            return Err(bad(format!(
                "output width {} is not {ACTION_DIM}",
                last.fan_out
            )));
        }
        for (k, l) in layers.iter().enumerate() {
            if l.fan_in == 0 || l.weight.len() != l.fan_in * l.fan_out || l.bias.len() != l.fan_out
            {
                return Err(bad(format!("layer {k} has inconsistent sizes")));
            }
            if k > 0 && l.fan_in > MAX_ACTOR_WIDTH {
                return Err(bad(format!("layer {k} is wider than {MAX_ACTOR_WIDTH}")));
            }
            if k + 1 < layers.len() && layers[k + 1].fan_in != l.fan_out {
                return Err(bad(format!(
                    "layer {k} output does not match layer {} input",
                    k + 1
                )));
            }
            if l.weight.iter().chain(&l.bias).any(|v| !v.is_finite()) {
                return Err(bad(format!("layer {k} holds a non-finite weight")));
            }
        }
        Ok(Self { layers })
    }

    /// An actor of layer widths `sizes` (input first, ending with [`ACTION_DIM`]) with weights
    /// drawn uniformly from ±1/√fan_in by a generator seeded with `seed`: an untrained policy,
    /// for tests and for learners that start from scratch.
    pub fn random(sizes: &[usize], seed: u64) -> Result<Self> {
        use rand::Rng;
        let mut rng = super::rng_state::seeded_rng(seed, 0);
        let layers = sizes
            .windows(2)
            .map(|w| {
                let (fan_in, fan_out) = (w[0], w[1]);
                let bound = 1.0 / (fan_in.max(1) as f32).sqrt();
                let mut draw = |n: usize| -> Vec<f32> {
                    (0..n)
                        .map(|_| (rng.random::<f32>() * 2.0 - 1.0) * bound)
                        .collect()
                };
                HostLayer {
                    fan_in,
                    fan_out,
                    weight: draw(fan_in * fan_out),
                    bias: draw(fan_out),
                }
            })
            .collect();
        Self::from_layers(layers)
    }

    /// The layer widths, input first, ending with [`ACTION_DIM`].
    pub fn layer_sizes(&self) -> Vec<usize> {
        std::iter::once(self.obs_dim())
            .chain(self.layers.iter().map(|l| l.fan_out))
            .collect()
    }

    /// Length of the observation the actor expects.
    pub fn obs_dim(&self) -> usize {
        self.layers[0].fan_in
    }

    /// The layers, input first.
    pub fn layers(&self) -> &[HostLayer] {
        &self.layers
    }

    /// μ(obs): the action for one observation. Bit-identical on every call.
    pub fn act(&self, obs: &[f32]) -> Result<[f32; ACTION_DIM]> {
        check_input(|| "actor observation".into(), obs, self.obs_dim())?;
        // Two ping-pong scratch rows on the stack: layer k reads one and writes the other.
        let mut a = [0.0f32; MAX_ACTOR_WIDTH];
        let mut b = [0.0f32; MAX_ACTOR_WIDTH];
        let last = self.layers.len() - 1;
        let mut out = [0.0f32; ACTION_DIM];
        for (k, l) in self.layers.iter().enumerate() {
            let (src, scratch) = if k % 2 == 1 {
                (&a, &mut b)
            } else {
                (&b, &mut a)
            };
            let input: &[f32] = if k == 0 { obs } else { &src[..l.fan_in] };
            let dst: &mut [f32] = if k == last {
                &mut out
            } else {
                &mut scratch[..l.fan_out]
            };
            dense(l, input, dst);
            if k < last {
                for v in dst.iter_mut() {
                    *v = v.max(0.0);
                }
            }
        }
        for v in &mut out {
            *v = v.tanh();
        }
        Ok(out)
    }
}

/// `dst = bias + input · weight`, accumulated input by input (a fixed order that the compiler
/// vectorises across outputs).
#[inline]
fn dense(l: &HostLayer, input: &[f32], dst: &mut [f32]) {
    dst.copy_from_slice(&l.bias);
    for (row, &x) in l.weight.chunks_exact(l.fan_out).zip(input) {
        for (d, &w) in dst.iter_mut().zip(row) {
            *d += x * w;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_actors_are_seeded_and_act_repeatably() {
        let a = Actor::random(&[7, 16, 2], 4).unwrap();
        assert_eq!(a, Actor::random(&[7, 16, 2], 4).unwrap());
        assert_ne!(a, Actor::random(&[7, 16, 2], 5).unwrap());
        assert_eq!(a.layer_sizes(), vec![7, 16, 2]);
        let obs: Vec<f32> = (0..7).map(|k| (k as f32 * 1.3).sin() * 3.0).collect();
        let first = a.act(&obs).unwrap();
        for _ in 0..100 {
            assert_eq!(
                a.act(&obs).unwrap().map(f32::to_bits),
                first.map(f32::to_bits)
            );
        }
        assert!(a.act(&obs[..6]).is_err());
        let mut nan = obs.clone();
        nan[3] = f32::NAN;
        assert!(matches!(
            a.act(&nan),
            Err(MaddpgError::NonFinite { index: 3, .. })
        ));
        assert!(Actor::random(&[7, 16, 3], 4).is_err());
    }
}
