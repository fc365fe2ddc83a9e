//! Learner checkpoints: every network, the Adam state and (optionally) the replay buffer.
//!
//! A checkpoint of environment step S is two files in one directory:
//! `maddpg-SSSSSSSSSSSSSSSS.safetensors` (parameters by name; Adam moments as `adam.m.<param>`
//! and `adam.v.<param>`; replay arrays as `replay.<field>` `[len, width]`) and
//! `maddpg-SSSSSSSSSSSSSSSS.json`, the sidecar (format version, step, update count, seed,
//! observation-layout version, agent layout, config, Adam step counts, replay cursor and RNG
//! position, the caller's own state as free JSON (`extra`, e.g. a trainer's environment
//! generators), and the weights file's length and FNV-1a checksum). Both are written atomically,
//! weights first: the sidecar is the commit mark, so a checkpoint without a complete pair does
//! not exist. Loading checks the format and layout versions, the checksum (a truncated file is
//! rejected), that every expected tensor is present with its exact shape and that no unknown
//! tensor is there; every error names the file. [`load_latest`] falls back to older
//! checkpoints. Resuming is bit-exact only when the replay buffer was saved with the learner:
//! its rows and its sampling RNG position are not reconstructible otherwise.
//!
//! A learner whose critic sees k neighbours' actions (`critic_neighbour_actions`) records k
//! in the sidecar (`critic_neighbours`) and its buffer's neighbour slots as
//! `replay.neighbours` and `replay.next_neighbours` `[len, N·k]`; for every other learner
//! neither is written, so its files are what they were.

use crate::tensor::TensorResult;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};

use super::adam::Moments;
use super::config::MaddpgConfig;
use super::error::{MaddpgError, Result};
use super::layout::{ACTION_DIM, AgentLayout};
use super::replay::{Batch, NeighbourBatch, ReplayBuffer, ReplayContents};
use super::rng_state::RngState;
use super::update::Maddpg;
use hfc_core::persist::{self, atomic_write_with, checksum_hex, parent_dir};

/// Version of the checkpoint file format this build writes and reads.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;
const CHECKPOINT_KIND: &str = "maddpg_checkpoint";
const FILE_PREFIX: &str = "maddpg-";

/// Replay state recorded in the sidecar (the rows themselves are in the weights file).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReplaySidecar {
    capacity: usize,
    cursor: usize,
    len: usize,
    rng: RngState,
}

/// The JSON sidecar of a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CheckpointSidecar {
    format_version: u32,
    kind: String,
    step: u64,
    updates: u64,
    seed: u64,
    layout_version: u32,
    obs_dims: Vec<usize>,
    config: MaddpgConfig,
    weights_file: String,
    weights_len: u64,
    weights_fnv1a64: String,
    /// Adam step counts per agent: `[actor, critic]`.
    adam_steps: Vec<[u64; 2]>,
    replay: Option<ReplaySidecar>,
    /// Neighbours whose actions the critic sees (`Maddpg::neighbours`); 0 is not written.
    #[serde(default, skip_serializing_if = "is_zero")]
    critic_neighbours: usize,
    /// The caller's state, stored and returned as is.
    #[serde(default)]
    extra: serde_json::Value,
}

/// A learner (and replay buffer, if one was saved) read back from disk.
#[derive(Debug)]
pub struct LoadedCheckpoint {
    /// The learner, exactly as saved.
    pub learner: Maddpg,
    /// The replay buffer, if it was saved.
    pub replay: Option<ReplayBuffer>,
    /// Environment step the caller saved at.
    pub step: u64,
    /// The sidecar that was loaded.
    pub path: PathBuf,
    /// Newer checkpoints that were rejected, with the reason (filled by [`load_latest`]).
    pub skipped: Vec<String>,
    /// The caller's state saved with [`save_checkpoint_with`] (`Null` otherwise).
    pub extra: serde_json::Value,
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

fn sidecar_name(step: u64) -> String {
    format!("{FILE_PREFIX}{step:016}.json")
}

fn weights_name(step: u64) -> String {
    format!("{FILE_PREFIX}{step:016}.safetensors")
}

/// Committed checkpoints in `dir` as `(step, sidecar path)`, newest first.
pub fn list_checkpoints(dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let entries = std::fs::read_dir(dir).map_err(|e| MaddpgError::io(dir, e))?;
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| MaddpgError::io(dir, e))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let step = name
            .strip_prefix(FILE_PREFIX)
            .and_then(|s| s.strip_suffix(".json"))
            .and_then(|s| s.parse::<u64>().ok());
        if let Some(step) = step {
            found.push((step, entry.path()));
        }
    }
    found.sort_by_key(|&(step, _)| std::cmp::Reverse(step));
    Ok(found)
}

/// Saves `learner` (and `replay`, needed for a bit-exact resume) as the checkpoint of
/// environment step `step`, then deletes all but the newest `keep` checkpoints. Returns the
/// sidecar's path. `layout_version` is the caller's observation-layout version.
pub fn save_checkpoint(
    dir: &Path,
    learner: &Maddpg,
    replay: Option<&ReplayBuffer>,
    step: u64,
    layout_version: u32,
    keep: usize,
) -> Result<PathBuf> {
    save_checkpoint_with(
        dir,
        learner,
        replay,
        step,
        layout_version,
        keep,
        &serde_json::Value::Null,
    )
}

/// [`save_checkpoint`] that also stores `extra`, the caller's own state (returned by the
/// loaders in [`LoadedCheckpoint::extra`]).
pub fn save_checkpoint_with(
    dir: &Path,
    learner: &Maddpg,
    replay: Option<&ReplayBuffer>,
    step: u64,
    layout_version: u32,
    keep: usize,
    extra: &serde_json::Value,
) -> Result<PathBuf> {
    if keep == 0 {
        return Err(MaddpgError::InvalidConfig {
            key: "keep",
            reason: "at least one checkpoint must be kept".into(),
        });
    }
    if let Some(r) = replay
        && r.layout() != learner.layout()
    {
        return Err(MaddpgError::InvalidLayout(
            "replay buffer and learner have different agent layouts".into(),
        ));
    }
    if let Some(r) = replay
        && r.neighbours_per_agent() != learner.neighbours()
    {
        return Err(MaddpgError::InvalidLayout(
            "replay buffer and learner have different neighbour slots".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| MaddpgError::io(dir, e))?;
    let dev = Device::Cpu;
    let mut tensors: HashMap<String, Tensor> = HashMap::new();
    let mut adam_steps = Vec::with_capacity(learner.agents().len());
    for ag in learner.agents() {
        for net in ag.networks() {
            tensors.extend(net.tensors());
        }
        let (a_opt, c_opt) = ag.optimizers();
        adam_steps.push([a_opt.step_count(), c_opt.step_count()]);
        for opt in [a_opt, c_opt] {
            for (name, m) in opt.moments() {
                tensors.insert(
                    format!("adam.m.{name}"),
                    Tensor::from_slice(&m.m, m.m.len(), &dev).tensor()?,
                );
                tensors.insert(
                    format!("adam.v.{name}"),
                    Tensor::from_slice(&m.v, m.v.len(), &dev).tensor()?,
                );
            }
        }
    }
    let replay_meta = match replay {
        Some(r) => {
            let c = r.contents();
            if let Some(len) = std::num::NonZeroUsize::new(c.rows.len) {
                for (field, data) in replay_fields(&c.rows) {
                    let width = data.len() / len;
                    tensors.insert(
                        format!("replay.{field}"),
                        Tensor::from_slice(data, (c.rows.len, width), &dev).tensor()?,
                    );
                }
                if let Some(nb) = r.neighbour_contents() {
                    let width = nb.neighbours.len() / len;
                    for (field, data) in [
                        ("neighbours", &nb.neighbours),
                        ("next_neighbours", &nb.next_neighbours),
                    ] {
                        tensors.insert(
                            format!("replay.{field}"),
                            Tensor::from_slice(data, (c.rows.len, width), &dev).tensor()?,
                        );
                    }
                }
            }
            Some(ReplaySidecar {
                capacity: c.capacity,
                cursor: c.cursor,
                len: c.rows.len,
                rng: c.rng,
            })
        }
        None => None,
    };

    let weights_path = dir.join(weights_name(step));
    let mut digest = (0u64, String::new());
    atomic_write_with(&weights_path, |tmp| -> Result<()> {
        candle_core::safetensors::save(&tensors, tmp).tensor()?;
        let bytes = persist::read(tmp)?;
        digest = (bytes.len() as u64, checksum_hex(&bytes));
        Ok(())
    })?;
    let sidecar = CheckpointSidecar {
        format_version: CHECKPOINT_FORMAT_VERSION,
        kind: CHECKPOINT_KIND.into(),
        step,
        updates: learner.updates(),
        seed: learner.seed(),
        layout_version,
        obs_dims: learner.layout().obs_dims().to_vec(),
        config: learner.config().clone(),
        weights_file: weights_name(step),
        weights_len: digest.0,
        weights_fnv1a64: digest.1,
        adam_steps,
        replay: replay_meta,
        critic_neighbours: learner.neighbours(),
        extra: extra.clone(),
    };
    let sidecar_path = dir.join(sidecar_name(step));
    let json = serde_json::to_vec_pretty(&sidecar).map_err(|source| MaddpgError::Json {
        path: sidecar_path.clone(),
        source,
    })?;
    persist::atomic_write(&sidecar_path, &json)?;
    prune(dir, keep)?;
    Ok(sidecar_path)
}

fn replay_fields(rows: &Batch) -> [(&'static str, &Vec<f32>); 5] {
    [
        ("obs", &rows.obs),
        ("actions", &rows.actions),
        ("rewards", &rows.rewards),
        ("next_obs", &rows.next_obs),
        ("done", &rows.done),
    ]
}

/// Deletes every checkpoint but the newest `keep`: sidecar first, so a half-deleted one is
/// never listed.
fn prune(dir: &Path, keep: usize) -> Result<()> {
    for (step, sidecar) in list_checkpoints(dir)?.into_iter().skip(keep) {
        std::fs::remove_file(&sidecar).map_err(|e| MaddpgError::io(&sidecar, e))?;
        let weights = dir.join(weights_name(step));
        match std::fs::remove_file(&weights) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(MaddpgError::io(&weights, e));
            }
            _ => {}
        }
    }
    Ok(())
}

/// Reads a sidecar and its weights file, verifying versions and checksum; returns the sidecar
/// and the tensors by name.
fn read_verified<T: for<'de> Deserialize<'de>>(
    sidecar_path: &Path,
    weights_of: impl Fn(&T) -> (&str, u64, &str),
) -> Result<(T, HashMap<String, Tensor>, PathBuf)> {
    let json = persist::read(sidecar_path)?;
    let sidecar: T = serde_json::from_slice(&json).map_err(|source| MaddpgError::Json {
        path: sidecar_path.to_path_buf(),
        source,
    })?;
    let (file, len, hash) = weights_of(&sidecar);
    if file.contains('/') || file.contains('\\') {
        return Err(MaddpgError::corrupt(
            sidecar_path,
            "weights file name has a path",
        ));
    }
    let weights_path = parent_dir(sidecar_path).join(file);
    let bytes = persist::read(&weights_path)?;
    if bytes.len() as u64 != len {
        return Err(MaddpgError::corrupt(
            &weights_path,
            format!("{} bytes, sidecar says {len} (truncated?)", bytes.len()),
        ));
    }
    if checksum_hex(&bytes) != hash {
        return Err(MaddpgError::corrupt(&weights_path, "checksum mismatch"));
    }
    let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu)
        .map_err(|e| MaddpgError::corrupt(&weights_path, e.to_string()))?;
    Ok((sidecar, tensors, weights_path))
}

/// Takes tensor `name` out of `tensors` as a host vector of `expected` shape.
pub(crate) fn take_f32(
    tensors: &mut HashMap<String, Tensor>,
    name: &str,
    expected: &[usize],
    file: &Path,
) -> Result<Vec<f32>> {
    let t = tensors
        .remove(name)
        .ok_or_else(|| MaddpgError::MissingTensor {
            path: file.to_path_buf(),
            name: name.to_string(),
        })?;
    if t.dims() != expected || t.dtype() != DType::F32 {
        return Err(MaddpgError::TensorShape {
            path: file.to_path_buf(),
            name: name.to_string(),
            expected: expected.to_vec(),
            got: t.dims().to_vec(),
        });
    }
    t.flatten_all().tensor()?.to_vec1::<f32>().tensor()
}

/// Errors if any tensor was not consumed by the loader (the file is not of this layout).
pub(crate) fn reject_leftovers(tensors: &HashMap<String, Tensor>, file: &Path) -> Result<()> {
    let mut names: Vec<&String> = tensors.keys().collect();
    names.sort();
    match names.first() {
        Some(name) => Err(MaddpgError::corrupt(
            file,
            format!("unexpected tensor `{name}`"),
        )),
        None => Ok(()),
    }
}

/// Loads the checkpoint whose sidecar is `sidecar_path`; it must have been saved with
/// observation-layout version `layout_version`.
pub fn load_checkpoint(sidecar_path: &Path, layout_version: u32) -> Result<LoadedCheckpoint> {
    let (sc, mut tensors, wpath) = read_verified::<CheckpointSidecar>(sidecar_path, |s| {
        (&s.weights_file, s.weights_len, &s.weights_fnv1a64)
    })?;
    if sc.format_version != CHECKPOINT_FORMAT_VERSION || sc.kind != CHECKPOINT_KIND {
        return Err(MaddpgError::FormatVersion {
            path: sidecar_path.to_path_buf(),
            expected: CHECKPOINT_FORMAT_VERSION,
            found: sc.format_version,
        });
    }
    if sc.layout_version != layout_version {
        return Err(MaddpgError::LayoutVersion {
            path: sidecar_path.to_path_buf(),
            expected: layout_version,
            found: sc.layout_version,
        });
    }
    let layout = AgentLayout::new(sc.obs_dims.clone())
        .map_err(|e| MaddpgError::corrupt(sidecar_path, e.to_string()))?;
    let mut learner = Maddpg::with_neighbours(
        sc.config.clone(),
        layout.clone(),
        sc.seed,
        sc.critic_neighbours,
    )
    .map_err(|e| MaddpgError::corrupt(sidecar_path, e.to_string()))?;
    if learner.neighbours() != sc.critic_neighbours {
        return Err(MaddpgError::corrupt(
            sidecar_path,
            "critic_neighbours is set but the config has no critic_neighbour_actions",
        ));
    }
    if sc.adam_steps.len() != learner.agents().len() {
        return Err(MaddpgError::corrupt(
            sidecar_path,
            "adam_steps has the wrong length",
        ));
    }
    for (ag, steps) in learner.agents_mut().iter_mut().zip(&sc.adam_steps) {
        for net in ag.networks() {
            for (name, var) in net.named_vars() {
                let shape = var.as_tensor().dims().to_vec();
                let values = take_f32(&mut tensors, &name, &shape, &wpath)?;
                var.set(&Tensor::from_vec(values, shape, &Device::Cpu).tensor()?)
                    .tensor()?;
            }
        }
        let (a_opt, c_opt) = ag.optimizers_mut();
        for (opt, step) in [(a_opt, steps[0]), (c_opt, steps[1])] {
            let mut moments = BTreeMap::new();
            for (name, m) in opt.moments() {
                let n = [m.m.len()];
                let mm = take_f32(&mut tensors, &format!("adam.m.{name}"), &n, &wpath)?;
                let vv = take_f32(&mut tensors, &format!("adam.v.{name}"), &n, &wpath)?;
                moments.insert(name.clone(), Moments { m: mm, v: vv });
            }
            opt.restore(step, moments)?;
        }
    }
    learner.set_updates(sc.updates);
    let replay = match &sc.replay {
        None => None,
        Some(r) => {
            let (d, n) = (layout.joint_obs_dim(), layout.n_agents());
            let mut field = |name: &str, width: usize| -> Result<Vec<f32>> {
                if r.len == 0 {
                    return Ok(Vec::new());
                }
                take_f32(
                    &mut tensors,
                    &format!("replay.{name}"),
                    &[r.len, width],
                    &wpath,
                )
            };
            let rows = Batch {
                len: r.len,
                obs: field("obs", d)?,
                actions: field("actions", n * ACTION_DIM)?,
                rewards: field("rewards", n)?,
                next_obs: field("next_obs", d)?,
                done: field("done", n)?,
            };
            let k = sc.critic_neighbours;
            let nb = if k > 0 {
                Some(NeighbourBatch {
                    neighbours: field("neighbours", n * k)?,
                    next_neighbours: field("next_neighbours", n * k)?,
                })
            } else {
                None
            };
            let contents = ReplayContents {
                capacity: r.capacity,
                cursor: r.cursor,
                rng: r.rng.clone(),
                rows,
            };
            let buf = match nb {
                None => ReplayBuffer::from_contents(layout.clone(), contents),
                Some(nb) => {
                    ReplayBuffer::from_contents_with_neighbours(layout.clone(), contents, k, nb)
                }
            };
            Some(buf.map_err(|e| MaddpgError::corrupt(sidecar_path, e.to_string()))?)
        }
    };
    reject_leftovers(&tensors, &wpath)?;
    Ok(LoadedCheckpoint {
        learner,
        replay,
        step: sc.step,
        path: sidecar_path.to_path_buf(),
        skipped: Vec::new(),
        extra: sc.extra,
    })
}

/// Loads the newest checkpoint in `dir` that loads cleanly, falling back to older ones; the
/// rejected newer ones are listed in `skipped`. Errors only when none loads.
pub fn load_latest(dir: &Path, layout_version: u32) -> Result<LoadedCheckpoint> {
    let mut failures = Vec::new();
    for (_, sidecar) in list_checkpoints(dir)? {
        match load_checkpoint(&sidecar, layout_version) {
            Ok(mut loaded) => {
                loaded.skipped = failures;
                return Ok(loaded);
            }
            Err(e) => failures.push(e.to_string()),
        }
    }
    Err(MaddpgError::NoCheckpoint {
        dir: dir.to_path_buf(),
        failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn learner() -> (Maddpg, ReplayBuffer) {
        let cfg = MaddpgConfig {
            batch_size: 8,
            actor_hidden: vec![8, 8],
            critic_hidden: vec![8, 8],
            buffer_capacity: 32,
            learning_starts: 8,
            ..MaddpgConfig::default()
        };
        let layout = AgentLayout::new(vec![3, 2]).unwrap();
        let mut replay = ReplayBuffer::random(&layout, 32, 1).unwrap();
        let mut m = Maddpg::new(cfg, layout, 2).unwrap();
        m.update(&mut replay).unwrap();
        (m, replay)
    }

    fn bits(m: &Maddpg) -> Vec<(String, Vec<u32>)> {
        m.all_vars()
            .into_iter()
            .map(|(n, v)| {
                let vals: Vec<f32> = v.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                (n, vals.into_iter().map(f32::to_bits).collect())
            })
            .collect()
    }

    #[test]
    fn round_trip_is_exact() {
        let (m, replay) = learner();
        let dir = tempfile::tempdir().unwrap();
        let path = save_checkpoint(dir.path(), &m, Some(&replay), 42, 3, 2).unwrap();
        let loaded = load_checkpoint(&path, 3).unwrap();
        assert_eq!(loaded.step, 42);
        assert_eq!(bits(&loaded.learner), bits(&m));
        assert_eq!(loaded.learner.updates(), 1);
        assert_eq!(loaded.learner.config(), m.config());
        for (a, b) in loaded.learner.agents().iter().zip(m.agents()) {
            assert_eq!(a.optimizers(), b.optimizers());
        }
        assert_eq!(loaded.replay.unwrap().contents(), replay.contents());
        assert_eq!(loaded.extra, serde_json::Value::Null);
        // Without the replay buffer, with the caller's state.
        let extra = serde_json::json!({"round": 7, "envs": ["a", "b"]});
        let path = save_checkpoint_with(dir.path(), &m, None, 43, 3, 2, &extra).unwrap();
        let loaded = load_checkpoint(&path, 3).unwrap();
        assert!(loaded.replay.is_none());
        assert_eq!(loaded.extra, extra);
    }

    #[test]
    fn truncated_newest_is_rejected_and_previous_loads() {
        let (m, replay) = learner();
        let dir = tempfile::tempdir().unwrap();
        save_checkpoint(dir.path(), &m, Some(&replay), 1, 3, 5).unwrap();
        let newest = save_checkpoint(dir.path(), &m, Some(&replay), 2, 3, 5).unwrap();
        let weights = dir.path().join(weights_name(2));
        let bytes = std::fs::read(&weights).unwrap();
        std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();

        let err = load_checkpoint(&newest, 3).unwrap_err();
        assert!(matches!(err, MaddpgError::Corrupt { .. }), "{err}");
        assert!(err.to_string().contains(&weights_name(2)), "{err}");
        let loaded = load_latest(dir.path(), 3).unwrap();
        assert_eq!(loaded.step, 1);
        assert_eq!(loaded.skipped.len(), 1);
        assert_eq!(bits(&loaded.learner), bits(&m));

        // A truncated sidecar is rejected too; with both damaged nothing loads.
        let older = dir.path().join(sidecar_name(1));
        let json = std::fs::read(&older).unwrap();
        std::fs::write(&older, &json[..json.len() - 10]).unwrap();
        match load_latest(dir.path(), 3) {
            Err(MaddpgError::NoCheckpoint { failures, .. }) => assert_eq!(failures.len(), 2),
            other => panic!("expected NoCheckpoint, got {other:?}"),
        }
    }

    #[test]
    fn wrong_layout_version_rejected() {
        let (m, _) = learner();
        let dir = tempfile::tempdir().unwrap();
        let path = save_checkpoint(dir.path(), &m, None, 5, 3, 1).unwrap();
        match load_checkpoint(&path, 4) {
            Err(
                e @ MaddpgError::LayoutVersion {
                    expected: 4,
                    found: 3,
                    ..
                },
            ) => {
                assert!(e.to_string().contains(&sidecar_name(5)), "{e}");
            }
            other => panic!("expected LayoutVersion, got {other:?}"),
        }
    }

    #[test]
    fn wrong_shapes_rejected_naming_file() {
        let (m, _) = learner();
        let dir = tempfile::tempdir().unwrap();
        let path = save_checkpoint(dir.path(), &m, None, 5, 3, 1).unwrap();
        // The sidecar now claims wider critics than the weights file holds.
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        v["config"]["critic_hidden"] = serde_json::json!([16, 8]);
        std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
        match load_checkpoint(&path, 3) {
            Err(e @ MaddpgError::TensorShape { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&weights_name(5)) && msg.contains("critic.l0"),
                    "{msg}"
                );
            }
            other => panic!("expected TensorShape, got {other:?}"),
        }
        // And more agents than the file has: a missing tensor.
        v["config"]["critic_hidden"] = serde_json::json!([8, 8]);
        v["obs_dims"] = serde_json::json!([3]);
        v["adam_steps"] = serde_json::json!([[1, 1]]);
        std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
        assert!(matches!(
            load_checkpoint(&path, 3),
            Err(MaddpgError::TensorShape { .. })
        ));
    }

    #[test]
    fn keeps_only_last_k() {
        let (m, _) = learner();
        let dir = tempfile::tempdir().unwrap();
        for step in [10, 20, 30, 40] {
            save_checkpoint(dir.path(), &m, None, step, 1, 2).unwrap();
        }
        let steps: Vec<u64> = list_checkpoints(dir.path())
            .unwrap()
            .into_iter()
            .map(|(s, _)| s)
            .collect();
        assert_eq!(steps, vec![40, 30]);
        let files = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(
            files, 4,
            "two sidecars and two weights files, no temporaries"
        );
        assert!(save_checkpoint(dir.path(), &m, None, 50, 1, 0).is_err());
    }
}
