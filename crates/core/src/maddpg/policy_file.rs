//! The actor policy file: one actor's weights for shipping to a robot process.
//!
//! `NAME.safetensors` holds `l{k}.weight` `[in, out]` and `l{k}.bias` `[out]`; `NAME.json`
//! (same stem) records the format version, the observation-layout version, the agent index,
//! the layer widths, the training step, the observation spec the actor was trained on, where
//! it came from (the training command) and the weights file's length and checksum. Both are
//! written atomically, weights first. Loading verifies versions, checksum, every tensor's
//! presence and shape, and rejects unknown tensors; errors name the file.
//!
//! The file is read and written through the `safetensors` crate itself (the format candle
//! uses, and the crate candle reads it with), so a robot process needs no tensor library.

use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use super::error::{MaddpgError, Result};
use super::policy::{Actor, HostLayer};
use super::task::ObservationSpec;
use crate::persist::{self, checksum_hex};

/// Version of the policy file format this build writes and reads.
pub const POLICY_FORMAT_VERSION: u32 = 1;
const POLICY_KIND: &str = "maddpg_actor_policy";

/// What a policy sidecar says about its actor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyMeta {
    /// Index of the agent this actor was trained as.
    pub agent: usize,
    /// Environment step of the learner the weights were taken from.
    pub step: u64,
    /// Observation-layout version the actor expects.
    pub layout_version: u32,
    /// The observation parameters the actor was trained with (the planner builds its
    /// observations from these).
    #[serde(default)]
    pub observation: Option<ObservationSpec>,
    /// How the policy was produced (e.g. the `swarm train` command line and seed).
    #[serde(default)]
    pub source: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicySidecar {
    format_version: u32,
    kind: String,
    meta: PolicyMeta,
    /// Layer widths, input first, ending with the action width.
    sizes: Vec<usize>,
    weights_file: String,
    weights_len: u64,
    weights_fnv1a64: String,
}

/// Sidecar path of a policy weights path (`.json` beside `.safetensors`).
pub fn policy_sidecar_path(weights_path: &Path) -> PathBuf {
    weights_path.with_extension("json")
}

/// Saves `actor` to `weights_path` (conventionally `*.safetensors`) and its sidecar.
pub fn save_policy(weights_path: &Path, actor: &Actor, meta: &PolicyMeta) -> Result<()> {
    let mut sizes = vec![actor.obs_dim()];
    // Little-endian f32 bytes of every tensor, then views of them by name.
    let mut buffers = Vec::new();
    for (k, l) in actor.layers().iter().enumerate() {
        sizes.push(l.fan_out);
        buffers.push((
            format!("l{k}.weight"),
            vec![l.fan_in, l.fan_out],
            le_bytes(&l.weight),
        ));
        buffers.push((format!("l{k}.bias"), vec![l.fan_out], le_bytes(&l.bias)));
    }
    let mut views = Vec::with_capacity(buffers.len());
    for (name, shape, bytes) in &buffers {
        let view = TensorView::new(Dtype::F32, shape.clone(), bytes)
            .map_err(|e| MaddpgError::corrupt(weights_path, e.to_string()))?;
        views.push((name.clone(), view));
    }
    let file = safetensors::serialize(views, None)
        .map_err(|e| MaddpgError::corrupt(weights_path, e.to_string()))?;
    let digest = (file.len() as u64, checksum_hex(&file));
    persist::atomic_write(weights_path, &file)?;
    let file_name = weights_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| MaddpgError::corrupt(weights_path, "no file name"))?;
    let sidecar = PolicySidecar {
        format_version: POLICY_FORMAT_VERSION,
        kind: POLICY_KIND.into(),
        meta: meta.clone(),
        sizes,
        weights_file: file_name,
        weights_len: digest.0,
        weights_fnv1a64: digest.1,
    };
    let sc_path = policy_sidecar_path(weights_path);
    let json = serde_json::to_vec_pretty(&sidecar).map_err(|source| MaddpgError::Json {
        path: sc_path.clone(),
        source,
    })?;
    Ok(persist::atomic_write(&sc_path, &json)?)
}

/// Loads the policy at `weights_path`; it must have been saved for observation-layout
/// version `layout_version`.
pub fn load_policy(weights_path: &Path, layout_version: u32) -> Result<(Actor, PolicyMeta)> {
    let sc_path = policy_sidecar_path(weights_path);
    let json = persist::read(&sc_path)?;
    let bytes = persist::read(weights_path)?;
    load_policy_bytes(&bytes, weights_path, &json, layout_version)
}

/// Loads a policy from its weights and sidecar bytes (e.g. one embedded in the executable),
/// checked exactly like [`load_policy`]'s files; errors name `weights_path` and its sidecar.
pub fn load_policy_bytes(
    bytes: &[u8],
    weights_path: &Path,
    json: &[u8],
    layout_version: u32,
) -> Result<(Actor, PolicyMeta)> {
    let sc_path = policy_sidecar_path(weights_path);
    let sc: PolicySidecar = serde_json::from_slice(json).map_err(|source| MaddpgError::Json {
        path: sc_path.clone(),
        source,
    })?;
    if sc.format_version != POLICY_FORMAT_VERSION || sc.kind != POLICY_KIND {
        return Err(MaddpgError::FormatVersion {
            path: sc_path,
            expected: POLICY_FORMAT_VERSION,
            found: sc.format_version,
        });
    }
    if sc.meta.layout_version != layout_version {
        return Err(MaddpgError::LayoutVersion {
            path: sc_path,
            expected: layout_version,
            found: sc.meta.layout_version,
        });
    }
    if bytes.len() as u64 != sc.weights_len {
        return Err(MaddpgError::corrupt(
            weights_path,
            format!(
                "{} bytes, sidecar says {} (truncated?)",
                bytes.len(),
                sc.weights_len
            ),
        ));
    }
    if checksum_hex(bytes) != sc.weights_fnv1a64 {
        return Err(MaddpgError::corrupt(weights_path, "checksum mismatch"));
    }
    let tensors = SafeTensors::deserialize(bytes)
        .map_err(|e| MaddpgError::corrupt(weights_path, e.to_string()))?;
    if sc.sizes.len() < 2 {
        return Err(MaddpgError::corrupt(&sc_path, "fewer than two layer sizes"));
    }
    let mut layers = Vec::with_capacity(sc.sizes.len() - 1);
    for (k, w) in sc.sizes.windows(2).enumerate() {
        let (fan_in, fan_out) = (w[0], w[1]);
        let weight = f32_tensor(
            &tensors,
            &format!("l{k}.weight"),
            &[fan_in, fan_out],
            weights_path,
        )?;
        let bias = f32_tensor(&tensors, &format!("l{k}.bias"), &[fan_out], weights_path)?;
        layers.push(HostLayer {
            fan_in,
            fan_out,
            weight,
            bias,
        });
    }
    let expected = 2 * (sc.sizes.len() - 1);
    if tensors.len() != expected {
        let mut names = tensors.names();
        names.sort_unstable();
        let unexpected = names
            .into_iter()
            .find(|n| !is_layer_tensor(n, sc.sizes.len() - 1))
            .unwrap_or("?");
        return Err(MaddpgError::corrupt(
            weights_path,
            format!("unexpected tensor `{unexpected}`"),
        ));
    }
    let actor = Actor::from_layers(layers)
        .map_err(|e| MaddpgError::corrupt(weights_path, e.to_string()))?;
    Ok((actor, sc.meta))
}

/// `values` as little-endian bytes (the safetensors encoding of f32).
fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Whether `name` is `l{k}.weight` or `l{k}.bias` of one of `layers` layers.
fn is_layer_tensor(name: &str, layers: usize) -> bool {
    (0..layers).any(|k| name == format!("l{k}.weight") || name == format!("l{k}.bias"))
}

/// The f32 values of tensor `name`, which must have shape `expected`.
fn f32_tensor(
    tensors: &SafeTensors<'_>,
    name: &str,
    expected: &[usize],
    file: &Path,
) -> Result<Vec<f32>> {
    let t = tensors
        .tensor(name)
        .map_err(|_| MaddpgError::MissingTensor {
            path: file.to_path_buf(),
            name: name.to_string(),
        })?;
    if t.shape() != expected || t.dtype() != Dtype::F32 {
        return Err(MaddpgError::TensorShape {
            path: file.to_path_buf(),
            name: name.to_string(),
            expected: expected.to_vec(),
            got: t.shape().to_vec(),
        });
    }
    Ok(t.data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn actor() -> Actor {
        Actor::random(&[5, 8, 8, 2], 8).unwrap()
    }

    const META: PolicyMeta = PolicyMeta {
        agent: 1,
        step: 77,
        layout_version: 2,
        observation: None,
        source: None,
    };

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("hunter1.safetensors");
        let a = actor();
        save_policy(&path, &a, &META).unwrap();
        let (b, meta) = load_policy(&path, 2).unwrap();
        assert_eq!(a, b);
        assert_eq!(meta, META);
        let obs = [0.1, -0.4, 0.9, 0.0, 2.0];
        assert_eq!(a.act(&obs).unwrap(), b.act(&obs).unwrap());
        assert!(matches!(
            load_policy(&path, 3),
            Err(MaddpgError::LayoutVersion { .. })
        ));
    }

    #[test]
    fn damaged_or_incomplete_files_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.safetensors");
        save_policy(&path, &actor(), &META).unwrap();
        let bytes = std::fs::read(&path).unwrap();

        std::fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
        let err = load_policy(&path, 2).unwrap_err();
        assert!(
            matches!(err, MaddpgError::Corrupt { .. }) && err.to_string().contains("p.safetensors"),
            "{err}"
        );

        // A consistent file that lacks one tensor: rewrite it and fix the sidecar's checksum.
        let file = SafeTensors::deserialize(&bytes).unwrap();
        let kept: Vec<_> = file
            .tensors()
            .into_iter()
            .filter(|(name, _)| name != "l1.bias")
            .collect();
        std::fs::write(&path, safetensors::serialize(kept, None).unwrap()).unwrap();
        let new = std::fs::read(&path).unwrap();
        let sc = policy_sidecar_path(&path);
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&sc).unwrap()).unwrap();
        v["weights_len"] = serde_json::json!(new.len());
        v["weights_fnv1a64"] = serde_json::json!(checksum_hex(&new));
        std::fs::write(&sc, serde_json::to_vec(&v).unwrap()).unwrap();
        match load_policy(&path, 2) {
            Err(MaddpgError::MissingTensor { name, path: p }) => {
                assert_eq!(name, "l1.bias");
                assert_eq!(p, path);
            }
            other => panic!("expected MissingTensor, got {other:?}"),
        }
        std::fs::remove_file(&sc).unwrap();
        assert!(matches!(load_policy(&path, 2), Err(MaddpgError::Io { .. })));
    }
}
