//! Forward and backward passes of an [`Mlp`] written out by hand: candle does the matrix
//! products, the host does everything elementwise.
//!
//! Why not candle's autodiff: at MADDPG sizes its backward computes a gradient for both sides
//! of every product (critic weights during the actor loss, the data during the critic loss),
//! and at these sizes its elementwise and reduction ops cost as much as the products
//! themselves (BENCHMARKS.md, "Hand-written backward passes against candle's ops"). Here each pass computes exactly the products asked
//! for. Invariants: matrices are row-major `[rows, cols]` host vectors; a [`Tape`] holds each
//! layer's input (after ReLU), which is all the backward pass needs (ReLU′ = 1 where the output
//! is > 0); gradients come back in the network's sorted parameter order. Results agree with
//! candle's autodiff to rounding (tested in `autodiff_check`).

use crate::tensor::TensorResult;
use candle_core::{Device, Storage, Tensor};

use super::error::Result;
use super::network::Mlp;

/// Row-major `[rows, cols]` → row-major `[cols, rows]`, in 32×32 blocks written row by row
/// (reads strided, writes contiguous: the write-strided order's 4 KB stride thrashes one
/// cache set; BENCHMARKS.md, "Hand-written backward passes against candle's ops").
pub(crate) fn transpose(src: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    const BLOCK: usize = 32;
    let mut dst = vec![0.0f32; rows * cols];
    for r0 in (0..rows).step_by(BLOCK) {
        let r1 = (r0 + BLOCK).min(rows);
        for c0 in (0..cols).step_by(BLOCK) {
            for c in c0..(c0 + BLOCK).min(cols) {
                let out = &mut dst[c * rows + r0..c * rows + r1];
                for (k, v) in out.iter_mut().enumerate() {
                    *v = src[(r0 + k) * cols + c];
                }
            }
        }
    }
    dst
}

/// Calls `f` with a tensor's values in row-major order: without a copy for a contiguous CPU
/// tensor (every matmul result and every tensor made by `from_vec` is one), copying otherwise.
pub(crate) fn with_host<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> R) -> Result<R> {
    {
        let (storage, layout) = t.storage_and_layout();
        if let (Storage::Cpu(cpu), Some((start, end))) = (&*storage, layout.contiguous_offsets()) {
            let all = cpu.as_slice::<f32>().tensor()?;
            return Ok(f(&all[start..end]));
        }
    }
    let v = t.flatten_all().tensor()?.to_vec1::<f32>().tensor()?;
    Ok(f(&v))
}

/// A host matrix handed to candle without a copy.
fn tensor(data: Vec<f32>, rows: usize, cols: usize) -> Result<Tensor> {
    Tensor::from_vec(data, (rows, cols), &Device::Cpu).tensor()
}

/// What a forward pass keeps for the backward pass.
pub(crate) struct Tape {
    batch: usize,
    /// Input of each layer, `[batch, fan_in]` (layer 0: the network input; later: ReLU output).
    inputs: Vec<Tensor>,
}

/// Gradient of one layer: `weight [in, out]`, `bias [out]`.
pub(crate) struct LayerGrad {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// Output of [`backward`].
pub(crate) struct Backward {
    /// Per-layer parameter gradients in layer order, if asked for.
    pub layers: Option<Vec<LayerGrad>>,
    /// Gradient with respect to input columns `cols`, `[batch, cols.len()]`, if asked for.
    pub input: Option<Vec<f32>>,
}

/// Forward pass of `net` on `x [batch, in]`; returns the last layer's pre-activation
/// `[batch, out]` (apply tanh yourself for an actor) and the tape if `keep` is set.
pub(crate) fn forward(
    net: &Mlp,
    x: Vec<f32>,
    batch: usize,
    keep: bool,
) -> Result<(Vec<f32>, Option<Tape>)> {
    let sizes = net.sizes();
    let n_layers = sizes.len() - 1;
    let mut inputs = Vec::with_capacity(if keep { n_layers } else { 0 });
    let mut h = tensor(x, batch, sizes[0])?;
    for k in 0..n_layers {
        let fan_out = sizes[k + 1];
        let (w, b) = net.layer(k);
        let z = h.matmul(&w.as_detached_tensor()).tensor()?;
        let hidden = k + 1 < n_layers;
        // Bias and ReLU fused into the one copy out of candle's buffer.
        let next = with_host(b.as_tensor(), |bias| {
            with_host(&z, |zs| {
                let mut out = Vec::with_capacity(zs.len());
                for row in zs.chunks_exact(fan_out) {
                    out.extend(row.iter().zip(bias).map(|(&v, &bb)| {
                        let s = v + bb;
                        if hidden { s.max(0.0) } else { s }
                    }));
                }
                out
            })
        })??;
        if keep {
            inputs.push(h);
        }
        if !hidden {
            let tape = keep.then_some(Tape { batch, inputs });
            return Ok((next, tape));
        }
        h = tensor(next, batch, fan_out)?;
    }
    Err(crate::error::MaddpgError::InvalidLayout(format!(
        "network `{}` has no layers",
        net.prefix()
    )))
}

/// Backward pass from `grad_out` (gradient w.r.t. the last pre-activation, `[batch, out]`).
/// Computes parameter gradients if `params`, and the input gradient restricted to columns
/// `input_cols` if given; no other product is formed.
pub(crate) fn backward(
    net: &Mlp,
    tape: &Tape,
    grad_out: Vec<f32>,
    params: bool,
    input_cols: Option<std::ops::Range<usize>>,
) -> Result<Backward> {
    let sizes = net.sizes();
    let n_layers = sizes.len() - 1;
    let batch = tape.batch;
    let mut layer_grads: Vec<LayerGrad> = Vec::with_capacity(n_layers);
    let mut input = None;
    let mut g = grad_out;
    for k in (0..n_layers).rev() {
        let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
        let (w, _) = net.layer(k);
        let h = &tape.inputs[k];
        let mut bias = vec![0.0f32; fan_out];
        if params {
            for row in g.chunks_exact(fan_out) {
                for (s, &v) in bias.iter_mut().zip(row) {
                    *s += v;
                }
            }
        }
        let gt = tensor(g, batch, fan_out)?;
        if params {
            // dW = hᵀ·g with hᵀ made contiguous on the host (candle's product on a strided operand is slower).
            let ht = tensor(
                with_host(h, |hs| transpose(hs, batch, fan_in))?,
                fan_in,
                batch,
            )?;
            let weight = ht
                .matmul(&gt)
                .tensor()?
                .flatten_all()
                .tensor()?
                .to_vec1::<f32>()
                .tensor()?;
            layer_grads.push(LayerGrad { weight, bias });
        }
        if k > 0 {
            // dh = g·Wᵀ, then through the ReLU that produced h.
            let wt = tensor(
                with_host(w.as_tensor(), |ws| transpose(ws, fan_in, fan_out))?,
                fan_out,
                fan_in,
            )?;
            let dh = gt.matmul(&wt).tensor()?;
            // A select, not a conditional store, so the loop vectorises.
            g = with_host(&dh, |ds| {
                with_host(h, |hs| {
                    ds.iter()
                        .zip(hs)
                        .map(|(&d, &hv)| if hv > 0.0 { d } else { 0.0 })
                        .collect::<Vec<f32>>()
                })
            })??;
        } else if let Some(cols) = input_cols.clone() {
            // Only the requested input columns: g·W[cols, :]ᵀ.
            let wt = with_host(w.as_tensor(), |ws| {
                transpose(
                    &ws[cols.start * fan_out..cols.end * fan_out],
                    cols.len(),
                    fan_out,
                )
            })?;
            let wt = tensor(wt, fan_out, cols.len())?;
            input = Some(
                gt.matmul(&wt)
                    .tensor()?
                    .flatten_all()
                    .tensor()?
                    .to_vec1::<f32>()
                    .tensor()?,
            );
            break;
        } else {
            break;
        }
    }
    layer_grads.reverse();
    Ok(Backward {
        layers: params.then_some(layer_grads),
        input,
    })
}

/// Layer gradients rearranged into `net`'s sorted `(name, var)` order (as Adam takes them).
pub(crate) fn sorted_param_grads(net: &Mlp, layers: Vec<LayerGrad>) -> Vec<(String, Vec<f32>)> {
    let mut v = Vec::with_capacity(2 * layers.len());
    for (k, g) in layers.into_iter().enumerate() {
        v.push((net.param_name(k, "bias"), g.bias));
        v.push((net.param_name(k, "weight"), g.weight));
    }
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpose_round_trips() {
        let (r, c) = (37, 70);
        let a: Vec<f32> = (0..r * c).map(|k| k as f32).collect();
        let t = transpose(&a, r, c);
        assert_eq!(t[5 * r + 3], a[3 * c + 5]);
        assert_eq!(transpose(&t, c, r), a);
    }
}
