//! Adam (Kingma & Ba 2015) with exportable state and global-norm gradient clipping.
//!
//! candle's `AdamW` keeps its moments private, so checkpoints could not resume it; this one
//! holds the first and second moments per parameter name (`BTreeMap`, sorted) and the step
//! count in plain vectors. Weight decay is 0. The update matches `torch.optim.Adam`:
//! `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`, `p ← p − lr/(1−β₁ᵗ) · m / (√v/√(1−β₂ᵗ) + ε)`.
//! Before the step the gradient of the whole network is scaled so its global L2 norm is at
//! most `clip` (as `torch.nn.utils.clip_grad_norm_`). Arithmetic runs in a fixed order on the
//! host, so the same state and gradient always give bit-identical parameters.

use crate::tensor::TensorResult;
use std::collections::BTreeMap;

use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};

use super::error::{MaddpgError, Result};

/// Adam hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamParams {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay β₁.
    pub beta1: f64,
    /// Second-moment decay β₂.
    pub beta2: f64,
    /// Denominator epsilon.
    pub eps: f64,
    /// Largest global gradient L2 norm; +inf disables clipping.
    pub clip: f64,
}

/// Moments of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// First moment m, same length as the parameter.
    pub m: Vec<f32>,
    /// Second moment v, same length as the parameter.
    pub v: Vec<f32>,
}

/// Adam state for one network: step count and moments by parameter name.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    params: AdamParams,
    step: u64,
    moments: BTreeMap<String, Moments>,
}

/// What one optimizer step saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
}

impl Adam {
    /// Fresh state (zero moments, step 0) for the parameters `vars`.
    pub fn new(params: AdamParams, vars: &[(String, Var)]) -> Self {
        let moments = vars
            .iter()
            .map(|(name, var)| {
                let n = var.as_tensor().elem_count();
                let zeros = Moments {
                    m: vec![0.0; n],
                    v: vec![0.0; n],
                };
                (name.clone(), zeros)
            })
            .collect();
        Self {
            params,
            step: 0,
            moments,
        }
    }

    /// Hyperparameters.
    pub fn params(&self) -> AdamParams {
        self.params
    }

    /// Number of steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Moments by parameter name.
    pub fn moments(&self) -> &BTreeMap<String, Moments> {
        &self.moments
    }

    /// Replaces step count and moments (checkpoint restore). Names and lengths must match the
    /// current state exactly.
    pub fn restore(&mut self, step: u64, moments: BTreeMap<String, Moments>) -> Result<()> {
        let same_keys = moments.len() == self.moments.len()
            && moments.iter().zip(&self.moments).all(|((ka, a), (kb, b))| {
                ka == kb && a.m.len() == b.m.len() && a.v.len() == b.v.len()
            });
        if !same_keys {
            return Err(MaddpgError::InvalidLayout(
                "optimizer state does not match the network's parameters".into(),
            ));
        }
        self.step = step;
        self.moments = moments;
        Ok(())
    }

    /// One clipped Adam step on `vars` (sorted `(name, var)`) with `grads`, which must name
    /// the same parameters in the same order with the same lengths; nothing changes on error.
    pub fn step(
        &mut self,
        vars: &[(String, Var)],
        grads: &[(String, Vec<f32>)],
    ) -> Result<StepInfo> {
        if vars.len() != grads.len() {
            return Err(MaddpgError::InvalidLayout(format!(
                "{} gradients for {} parameters",
                grads.len(),
                vars.len()
            )));
        }
        let mut sq_sum = 0.0f64;
        for ((name, var), (g_name, g)) in vars.iter().zip(grads) {
            let ok_state = self.moments.get(name).is_some_and(|m| m.m.len() == g.len());
            if name != g_name || var.as_tensor().elem_count() != g.len() || !ok_state {
                return Err(MaddpgError::MissingGradient(name.clone()));
            }
            sq_sum += g.iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>();
        }
        let grad_norm = sq_sum.sqrt();
        let scale = if grad_norm > self.params.clip {
            (self.params.clip / (grad_norm + 1e-6)) as f32
        } else {
            1.0
        };

        self.step += 1;
        let p = self.params;
        let t = self.step as i32;
        let bias1 = 1.0 - p.beta1.powi(t);
        let bias2_sqrt = (1.0 - p.beta2.powi(t)).sqrt();
        let step_size = (p.lr / bias1) as f32;
        let (b1, b2) = (p.beta1 as f32, p.beta2 as f32);
        let (inv_bias2_sqrt, eps) = ((1.0 / bias2_sqrt) as f32, p.eps as f32);

        for ((name, var), (_, g)) in vars.iter().zip(grads) {
            let mom = self
                .moments
                .get_mut(name)
                .ok_or_else(|| MaddpgError::MissingGradient(name.clone()))?;
            let mut values = var
                .as_tensor()
                .flatten_all()
                .tensor()?
                .to_vec1::<f32>()
                .tensor()?;
            for (((x, &gi), m), v) in values.iter_mut().zip(g).zip(&mut mom.m).zip(&mut mom.v) {
                let gi = gi * scale;
                *m = b1 * *m + (1.0 - b1) * gi;
                *v = b2 * *v + (1.0 - b2) * gi * gi;
                let denom = v.sqrt() * inv_bias2_sqrt + eps;
                *x -= step_size * *m / denom;
            }
            var.set(&Tensor::from_vec(values, var.as_tensor().shape(), var.device()).tensor()?)
                .tensor()?;
        }
        Ok(StepInfo { grad_norm })
    }
}

/// Gradients of `vars` out of a candle autodiff [`GradStore`], in the order Adam takes them.
/// Every parameter must have a gradient.
pub fn grads_from_store(
    vars: &[(String, Var)],
    store: &GradStore,
) -> Result<Vec<(String, Vec<f32>)>> {
    vars.iter()
        .map(|(name, var)| {
            let g = store
                .get(var.as_tensor())
                .ok_or_else(|| MaddpgError::MissingGradient(name.clone()))?;
            Ok((
                name.clone(),
                g.flatten_all().tensor()?.to_vec1::<f32>().tensor()?,
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn params(clip: f64) -> AdamParams {
        AdamParams {
            lr: 0.1,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            clip,
        }
    }

    #[test]
    fn first_step_moves_by_lr_against_gradient_sign() {
        let dev = Device::Cpu;
        let x = Var::from_vec(vec![1.0f32, -2.0], 2, &dev).unwrap();
        let vars = vec![("x".to_string(), x.clone())];
        let mut opt = Adam::new(params(f64::INFINITY), &vars);
        // loss = sum(x^2): gradient 2x.
        let grads = x
            .as_tensor()
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let info = opt
            .step(&vars, &grads_from_store(&vars, &grads).unwrap())
            .unwrap();
        assert!((info.grad_norm - (4.0f64 + 16.0).sqrt()).abs() < 1e-6);
        let v = x.as_tensor().to_vec1::<f32>().unwrap();
        // Adam's first step is lr·sign(g) (up to ε).
        assert!(
            (v[0] - 0.9).abs() < 1e-6 && (v[1] + 1.9).abs() < 1e-6,
            "{v:?}"
        );
        assert_eq!(opt.step_count(), 1);
    }

    #[test]
    fn clipping_scales_gradient_used_for_moments() {
        let dev = Device::Cpu;
        let x = Var::from_vec(vec![3.0f32, 4.0], 2, &dev).unwrap();
        let vars = vec![("x".to_string(), x.clone())];
        let mut opt = Adam::new(params(0.5), &vars);
        // loss = sum(x): gradient (1, 1)... use 0.5·sum(x²): gradient (3, 4), norm 5.
        let loss = (x.as_tensor().sqr().unwrap().sum_all().unwrap() * 0.5).unwrap();
        let grads = grads_from_store(&vars, &loss.backward().unwrap()).unwrap();
        let info = opt.step(&vars, &grads).unwrap();
        assert!((info.grad_norm - 5.0).abs() < 1e-6);
        let m = &opt.moments()["x"].m;
        // Clipped gradient is (0.3, 0.4); m = 0.1·g.
        assert!(
            (m[0] - 0.03).abs() < 1e-6 && (m[1] - 0.04).abs() < 1e-6,
            "{m:?}"
        );
    }

    #[test]
    fn missing_gradient_is_an_error() {
        let dev = Device::Cpu;
        let x = Var::from_vec(vec![1.0f32], 1, &dev).unwrap();
        let y = Var::from_vec(vec![1.0f32], 1, &dev).unwrap();
        let vars = vec![("x".to_string(), x.clone()), ("y".to_string(), y)];
        let mut opt = Adam::new(params(1.0), &vars);
        let grads = x.as_tensor().sum_all().unwrap().backward().unwrap();
        let missing = grads_from_store(&vars, &grads);
        assert!(matches!(missing, Err(MaddpgError::MissingGradient(n)) if n == "y"));
        let only_x = grads_from_store(&vars[..1], &grads).unwrap();
        assert!(opt.step(&vars, &only_x).is_err());
        assert_eq!(opt.step_count(), 0);
    }
}
