//! The trainable multilayer perceptron behind every actor and critic, on candle `Var`s.
//!
//! Layer k holds `{prefix}.l{k}.weight`, shape `[in, out]` (so `y = x·W + b` needs no
//! transpose), and `{prefix}.l{k}.bias`, shape `[out]`. Hidden layers use ReLU; the output is
//! tanh (actors, bounding actions to [−1, 1]) or linear (critics). Weights are Glorot-uniform
//! and biases zero, as in the reference implementation, drawn from the caller's seeded RNG.
//! Parameters are always listed sorted by name, so iteration order never depends on a hash.

use crate::tensor::TensorResult;
use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;

use super::error::{MaddpgError, Result};
use super::policy::{Actor, HostLayer};
use super::rng_state::MaddpgRng;

/// What the last layer applies to its pre-activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputActivation {
    /// `tanh`, for actions bounded to [−1, 1].
    Tanh,
    /// No activation, for Q values.
    Linear,
}

/// One dense layer: weight `[in, out]`, bias `[out]`.
#[derive(Debug)]
struct Dense {
    weight: Var,
    bias: Var,
}

/// A multilayer perceptron whose parameters are candle `Var`s named under one prefix.
/// Not `Clone`: a clone would share the `Var` storage; [`Mlp::duplicate`] makes a deep copy.
#[derive(Debug)]
pub struct Mlp {
    prefix: String,
    sizes: Vec<usize>,
    layers: Vec<Dense>,
    output: OutputActivation,
}

/// Output of a forward pass: the pre-activation of the last layer and the activated output.
pub struct Forward {
    /// Last layer before tanh (equal to `out` for a linear output).
    pub pre: Tensor,
    /// Network output.
    pub out: Tensor,
}

impl Mlp {
    /// The batch-1 [`Actor`] of this network's current weights (it must have a tanh output).
    pub fn to_actor(&self) -> Result<Actor> {
        if self.output() != OutputActivation::Tanh {
            return Err(MaddpgError::InvalidLayout(format!(
                "`{}` is not an actor (linear output)",
                self.prefix()
            )));
        }
        let layers = self
            .host_layers()?
            .into_iter()
            .zip(self.sizes().windows(2))
            .map(|((weight, bias), w)| HostLayer {
                fan_in: w[0],
                fan_out: w[1],
                weight,
                bias,
            })
            .collect();
        Actor::from_layers(layers)
    }

    /// A network with layer widths `sizes` (input first, output last), Glorot-uniform weights
    /// from `rng` and zero biases.
    pub fn new(
        prefix: &str,
        sizes: &[usize],
        output: OutputActivation,
        rng: &mut MaddpgRng,
        device: &Device,
    ) -> Result<Self> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(MaddpgError::InvalidLayout(format!(
                "network `{prefix}` has layer sizes {sizes:?}"
            )));
        }
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        for w in sizes.windows(2) {
            let (fan_in, fan_out) = (w[0], w[1]);
            let limit = (6.0 / (fan_in + fan_out) as f64).sqrt() as f32;
            let values: Vec<f32> = (0..fan_in * fan_out)
                .map(|_| (rng.random::<f32>() * 2.0 - 1.0) * limit)
                .collect();
            let weight = Var::from_vec(values, (fan_in, fan_out), device).tensor()?;
            let bias = Var::zeros(fan_out, DType::F32, device).tensor()?;
            layers.push(Dense { weight, bias });
        }
        Ok(Self {
            prefix: prefix.to_string(),
            sizes: sizes.to_vec(),
            layers,
            output,
        })
    }

    /// A network with the same shapes as `self`, new storage, and a copy of `self`'s values,
    /// named under `prefix`.
    pub fn duplicate(&self, prefix: &str) -> Result<Self> {
        let mut layers = Vec::with_capacity(self.layers.len());
        for l in &self.layers {
            layers.push(Dense {
                weight: Var::from_tensor(&l.weight.as_tensor().copy().tensor()?).tensor()?,
                bias: Var::from_tensor(&l.bias.as_tensor().copy().tensor()?).tensor()?,
            });
        }
        Ok(Self {
            prefix: prefix.to_string(),
            sizes: self.sizes.clone(),
            layers,
            output: self.output,
        })
    }

    /// Name prefix of every parameter.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Layer widths, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The output activation.
    pub fn output(&self) -> OutputActivation {
        self.output
    }

    /// Forward pass that records the graph, so a loss built on it sends gradients here.
    pub fn forward(&self, x: &Tensor) -> Result<Forward> {
        self.forward_impl(x, false)
    }

    /// Forward pass on detached weights: no gradient ever reaches this network through it
    /// (gradients still flow to `x` if `x` is tracked).
    pub fn forward_detached(&self, x: &Tensor) -> Result<Forward> {
        self.forward_impl(x, true)
    }

    fn forward_impl(&self, x: &Tensor, detach: bool) -> Result<Forward> {
        let last = self.layers.len() - 1;
        let mut h = x.clone();
        for (k, l) in self.layers.iter().enumerate() {
            let (w, b) = if detach {
                (l.weight.as_detached_tensor(), l.bias.as_detached_tensor())
            } else {
                (l.weight.as_tensor().clone(), l.bias.as_tensor().clone())
            };
            h = h.matmul(&w).tensor()?.broadcast_add(&b).tensor()?;
            if k < last {
                h = h.relu().tensor()?;
            }
        }
        let out = match self.output {
            OutputActivation::Tanh => h.tanh().tensor()?,
            OutputActivation::Linear => h.clone(),
        };
        Ok(Forward { pre: h, out })
    }

    /// Weight `[in, out]` and bias `[out]` of layer `k` (panics if `k` is not a layer).
    pub fn layer(&self, k: usize) -> (&Var, &Var) {
        (&self.layers[k].weight, &self.layers[k].bias)
    }

    /// `(name, var)` of every parameter, sorted by name.
    pub fn named_vars(&self) -> Vec<(String, Var)> {
        let mut v = Vec::with_capacity(2 * self.layers.len());
        for (k, l) in self.layers.iter().enumerate() {
            v.push((self.param_name(k, "bias"), l.bias.clone()));
            v.push((self.param_name(k, "weight"), l.weight.clone()));
        }
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// Name of layer `k`'s `kind` ("weight" or "bias").
    pub fn param_name(&self, k: usize, kind: &str) -> String {
        format!("{}.l{k}.{kind}", self.prefix)
    }

    /// `(name, shape)` of every parameter, sorted by name.
    pub fn param_shapes(&self) -> Vec<(String, Vec<usize>)> {
        self.named_vars()
            .into_iter()
            .map(|(n, v)| (n, v.as_tensor().dims().to_vec()))
            .collect()
    }

    /// Number of scalar parameters.
    pub fn n_params(&self) -> usize {
        self.sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }

    /// Weights and biases as host vectors, layer by layer: `(weight [in*out] row-major, bias)`.
    pub fn host_layers(&self) -> Result<Vec<(Vec<f32>, Vec<f32>)>> {
        self.layers
            .iter()
            .map(|l| {
                Ok((
                    l.weight
                        .as_tensor()
                        .flatten_all()
                        .tensor()?
                        .to_vec1::<f32>()
                        .tensor()?,
                    l.bias.as_tensor().to_vec1::<f32>().tensor()?,
                ))
            })
            .collect()
    }

    /// Soft update θ' ← θ' + τ(θ − θ') of `self` (the target) towards `source`, parameter by
    /// parameter matched by layer name. Shapes must match.
    pub fn soft_update_from(&self, source: &Mlp, tau: f64) -> Result<()> {
        if self.sizes != source.sizes {
            return Err(MaddpgError::InvalidLayout(format!(
                "soft update of `{}` {:?} from `{}` {:?}",
                self.prefix, self.sizes, source.prefix, source.sizes
            )));
        }
        let tau = tau as f32;
        let src = source.named_vars();
        for (name, target) in self.named_vars() {
            // Names differ only by prefix; the suffix (".lK.kind") pairs the parameters.
            let suffix = &name[self.prefix.len()..];
            let s = src
                .iter()
                .find(|(n, _)| &n[source.prefix.len()..] == suffix)
                .map(|(_, v)| v)
                .ok_or_else(|| {
                    MaddpgError::InvalidLayout(format!("`{}{suffix}` not found", source.prefix))
                })?;
            let t_vals = target
                .as_tensor()
                .flatten_all()
                .tensor()?
                .to_vec1::<f32>()
                .tensor()?;
            let s_vals = s
                .as_tensor()
                .flatten_all()
                .tensor()?
                .to_vec1::<f32>()
                .tensor()?;
            let new: Vec<f32> = t_vals
                .iter()
                .zip(&s_vals)
                .map(|(&t, &s)| t + tau * (s - t))
                .collect();
            target
                .set(&Tensor::from_vec(new, target.as_tensor().shape(), target.device()).tensor()?)
                .tensor()?;
        }
        Ok(())
    }

    /// Current parameter tensors by full name (detached copies sharing no graph).
    pub fn tensors(&self) -> Vec<(String, Tensor)> {
        self.named_vars()
            .into_iter()
            .map(|(n, v)| (n, v.as_detached_tensor()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng_state::seeded_rng;

    // The batch-1 actor (`policy`) computes what candle computes for the same weights.
    #[test]
    fn matches_candle_forward_and_is_repeatable() {
        let dev = Device::Cpu;
        let net = Mlp::new(
            "a",
            &[7, 64, 64, 2],
            OutputActivation::Tanh,
            &mut seeded_rng(4, 0),
            &dev,
        )
        .unwrap();
        let actor = net.to_actor().unwrap();
        let obs: Vec<f32> = (0..7).map(|k| (k as f32 * 1.3).sin() * 3.0).collect();
        let ours = actor.act(&obs).unwrap();
        let x = Tensor::from_slice(&obs, (1, 7), &dev).unwrap();
        let theirs = net
            .forward(&x)
            .unwrap()
            .out
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        for (o, t) in ours.iter().zip(&theirs) {
            assert!((o - t).abs() < 1e-5, "{ours:?} vs {theirs:?}");
        }
        for _ in 0..100 {
            assert_eq!(
                actor.act(&obs).unwrap().map(f32::to_bits),
                ours.map(f32::to_bits)
            );
        }
        assert!(actor.act(&obs[..6]).is_err());
        let mut nan = obs.clone();
        nan[3] = f32::NAN;
        assert!(matches!(
            actor.act(&nan),
            Err(MaddpgError::NonFinite { index: 3, .. })
        ));
    }

    #[test]
    fn single_hidden_layer_and_three_layers_work() {
        let dev = Device::Cpu;
        for sizes in [vec![3, 5, 2], vec![3, 5, 6, 4, 2]] {
            let net = Mlp::new(
                "a",
                &sizes,
                OutputActivation::Tanh,
                &mut seeded_rng(5, 0),
                &dev,
            )
            .unwrap();
            let actor = net.to_actor().unwrap();
            let x = Tensor::from_slice(&[0.3f32, -0.2, 0.9], (1, 3), &dev).unwrap();
            let want = net
                .forward(&x)
                .unwrap()
                .out
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let got = actor.act(&[0.3, -0.2, 0.9]).unwrap();
            assert!((got[0] - want[0]).abs() < 1e-5 && (got[1] - want[1]).abs() < 1e-5);
        }
    }

    #[test]
    fn init_is_seeded_and_names_sorted() {
        let dev = Device::Cpu;
        let a = Mlp::new(
            "a",
            &[3, 4, 2],
            OutputActivation::Tanh,
            &mut seeded_rng(1, 0),
            &dev,
        )
        .unwrap();
        let b = Mlp::new(
            "a",
            &[3, 4, 2],
            OutputActivation::Tanh,
            &mut seeded_rng(1, 0),
            &dev,
        )
        .unwrap();
        assert_eq!(a.host_layers().unwrap(), b.host_layers().unwrap());
        let names: Vec<String> = a.named_vars().into_iter().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            ["a.l0.bias", "a.l0.weight", "a.l1.bias", "a.l1.weight"]
        );
        assert_eq!(a.n_params(), 3 * 4 + 4 + 4 * 2 + 2);
    }

    #[test]
    fn soft_update_moves_by_tau_of_difference() {
        let dev = Device::Cpu;
        let mut rng = seeded_rng(2, 0);
        let online = Mlp::new("on", &[5, 8, 2], OutputActivation::Tanh, &mut rng, &dev).unwrap();
        let target = Mlp::new("tg", &[5, 8, 2], OutputActivation::Tanh, &mut rng, &dev).unwrap();
        // Non-zero biases too, so every parameter has a difference to move along.
        for (_, v) in online.named_vars() {
            let n = v.as_tensor().elem_count();
            let vals: Vec<f32> = (0..n).map(|k| (k as f32 * 0.37).sin()).collect();
            if v.as_tensor().dims().len() == 1 {
                v.set(&Tensor::from_vec(vals, n, &dev).unwrap()).unwrap();
            }
        }
        let before_t = target.host_layers().unwrap();
        let src = online.host_layers().unwrap();
        let tau = 0.01;
        target.soft_update_from(&online, tau).unwrap();
        let after = target.host_layers().unwrap();
        for ((bt, s), at) in before_t.iter().zip(&src).zip(&after) {
            for (part_b, (part_s, part_a)) in [(&bt.0, (&s.0, &at.0)), (&bt.1, (&s.1, &at.1))] {
                for ((&t0, &s0), &t1) in part_b.iter().zip(part_s).zip(part_a) {
                    assert_eq!(t1, t0 + 0.01f32 * (s0 - t0));
                    let moved = (t1 - t0) as f64;
                    let want = tau * (s0 - t0) as f64;
                    assert!(
                        (moved - want).abs() <= 1e-7 * (1.0 + want.abs()),
                        "{moved} {want}"
                    );
                }
            }
        }
    }
}
