//! Forward and backward passes of an [`Mlp`] written out by hand: candle does the matrix
//! products, the host does everything elementwise.
//!
//! Why not candle's autodiff: at MADDPG sizes its backward computes a gradient for both sides
//! of every product (critic weights during the actor loss, the data during the critic loss),
//! and its elementwise and reduction ops cost as much as the products (measured: ReLU mask
//! 0.33 ms, bias-gradient `sum_keepdim` 0.55–0.66 ms, strided `hᵀ·g` 0.8 ms vs 0.42 ms
//! contiguous, for one 1024×128 layer). Here each pass computes exactly the products asked
//! for. Invariants: matrices are row-major `[rows, cols]` host vectors; a [`Tape`] holds each
//! layer's input (after ReLU), which is all the backward pass needs (ReLU′ = 1 where the output
//! is > 0); gradients come back in the network's sorted parameter order. Results agree with
//! candle's autodiff to rounding (tested in `autodiff_check`).

use candle_core::{Device, Tensor};

use super::error::Result;
use super::network::Mlp;

/// Row-major `[rows, cols]` → row-major `[cols, rows]`, in 32×32 blocks written row by row
/// (reads strided, writes contiguous: measured 85 µs for 1024×128, 7× faster than the
/// write-strided order, whose 4 KB stride thrashes one cache set).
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

/// `a [m, k] · b [k, n]` on host data through candle's gemm.
pub(crate) fn matmul(a: &[f32], m: usize, k: usize, b: &Tensor) -> Result<Vec<f32>> {
    let at = Tensor::from_slice(a, (m, k), &Device::Cpu)?;
    Ok(at.matmul(b)?.flatten_all()?.to_vec1::<f32>()?)
}

/// What a forward pass keeps for the backward pass.
pub(crate) struct Tape {
    batch: usize,
    /// Input of each layer, `[batch, fan_in]` (layer 0: the network input; later: ReLU output).
    inputs: Vec<Vec<f32>>,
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
    let mut h = x;
    for k in 0..n_layers {
        let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
        let (w, b) = net.layer(k);
        let mut z = matmul(&h, batch, fan_in, &w.as_detached_tensor())?;
        let bias = b.as_tensor().to_vec1::<f32>()?;
        let hidden = k + 1 < n_layers;
        for row in z.chunks_exact_mut(fan_out) {
            for (v, &bb) in row.iter_mut().zip(&bias) {
                let s = *v + bb;
                *v = if hidden { s.max(0.0) } else { s };
            }
        }
        if keep {
            inputs.push(h);
        }
        h = z;
    }
    let tape = keep.then_some(Tape { batch, inputs });
    Ok((h, tape))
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
    let dev = Device::Cpu;
    let mut layer_grads: Vec<LayerGrad> = Vec::with_capacity(n_layers);
    let mut input = None;
    let mut g = grad_out;
    for k in (0..n_layers).rev() {
        let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
        let (w, _) = net.layer(k);
        let h = &tape.inputs[k];
        if params {
            // dW = hᵀ·g with hᵀ made contiguous on the host (candle's strided product is 2× slower).
            let ht = transpose(h, batch, fan_in);
            let gt = Tensor::from_slice(&g, (batch, fan_out), &dev)?;
            let weight = matmul(&ht, fan_in, batch, &gt)?;
            let mut bias = vec![0.0f32; fan_out];
            for row in g.chunks_exact(fan_out) {
                for (s, &v) in bias.iter_mut().zip(row) {
                    *s += v;
                }
            }
            layer_grads.push(LayerGrad { weight, bias });
        }
        if k == 0 && input_cols.is_none() {
            break;
        }
        let w_host = w.as_tensor().flatten_all()?.to_vec1::<f32>()?;
        if k > 0 {
            // dh = g·Wᵀ, then through the ReLU that produced h.
            let wt =
                Tensor::from_vec(transpose(&w_host, fan_in, fan_out), (fan_out, fan_in), &dev)?;
            let mut dh = matmul(&g, batch, fan_out, &wt)?;
            // A select, not a conditional store, so the loop vectorises.
            for (d, &hv) in dh.iter_mut().zip(h) {
                *d = if hv > 0.0 { *d } else { 0.0 };
            }
            g = dh;
        } else if let Some(cols) = input_cols.clone() {
            // Only the requested input columns: g·W[cols, :]ᵀ.
            let w_rows = &w_host[cols.start * fan_out..cols.end * fan_out];
            let wt = Tensor::from_vec(
                transpose(w_rows, cols.len(), fan_out),
                (fan_out, cols.len()),
                &dev,
            )?;
            input = Some(matmul(&g, batch, fan_out, &wt)?);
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
