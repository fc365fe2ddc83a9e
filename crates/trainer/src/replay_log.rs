//! The trainer's replay buffer on disk, written piece by piece: a checkpoint writes only the
//! rows that arrived since the last full segment, never the whole buffer again.
//!
//! Rows are numbered by the joint transition they came from (0, 1, … over all runs of a
//! directory). The replay buffer is a ring filled in that order, so row j sits in slot
//! `j % capacity`, and the buffer of a checkpoint taken after R rows holds rows
//! `R − min(R, capacity) .. R`. On disk (`DIR/replay/`):
//! - **segments** `seg-FFFFFFFFFFFFFFFF.bin`: [`SEGMENT_ROWS`] consecutive rows from row F,
//!   each written once, atomically, as soon as it is full (about 20 MB with 4 robots);
//! - **tails** `tail-RRRRRRRRRRRRRRRR.bin`: the rows after the last full segment, written by
//!   the checkpoint taken after R rows.
//!
//! Every file is framed ([`persist::frame`]: magic, kind, length, checksum) and holds its
//! first row, its row count, its row width and the rows (observations, actions, rewards,
//! next observations, done flags, each row in that order, `f32` little-endian). A checkpoint
//! records a [`ReplayManifest`] (capacity, rows, the sampler's position, and every file it
//! needs with that file's checksum) in its sidecar's `extra`, written after the files: the
//! sidecar stays the commit mark, and a checkpoint loads only if every file it names is
//! there with the checksum it saw. [`ReplayLog::prune`] deletes only files that neither a
//! kept checkpoint nor the live buffer needs.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use hfc_core::persist::{self, PersistError};
use hfc_learn::{
    ACTION_DIM, AgentLayout, Batch, MaddpgError, ReplayBuffer, ReplayContents, RngState,
};
use hfc_runtime::trainer::TrainerError;
use hfc_runtime::trainer::joiner::JointTransition;

/// Rows per segment file.
pub const SEGMENT_ROWS: usize = 16_384;
/// Subdirectory of the replay files.
pub const REPLAY_DIR: &str = "replay";
const KIND: &str = "replay";

/// One file a checkpoint needs: its name, first row, rows and checksum.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReplayFile {
    /// File name in `DIR/replay/`.
    pub name: String,
    /// Number of its first row.
    pub first: u64,
    /// Rows it holds.
    pub rows: u64,
    /// FNV-1a 64 of the whole file, hex.
    pub fnv1a64: String,
}

/// What a checkpoint records to rebuild its replay buffer (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayManifest {
    /// Ring capacity.
    pub capacity: usize,
    /// Rows pushed over all runs (the buffer holds the last `min(rows, capacity)`).
    pub rows: u64,
    /// The sampler's position.
    pub rng: RngState,
    /// The files holding the buffer's rows, oldest first.
    pub files: Vec<ReplayFile>,
}

/// Row widths of the agent layout.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Widths {
    obs: usize,
    actions: usize,
    agents: usize,
}

impl Widths {
    fn of(layout: &AgentLayout) -> Self {
        Self {
            obs: layout.joint_obs_dim(),
            actions: layout.n_agents() * ACTION_DIM,
            agents: layout.n_agents(),
        }
    }

    fn row(&self) -> usize {
        2 * self.obs + self.actions + 2 * self.agents
    }
}

/// The segments written so far and the rows not yet in one.
pub struct ReplayLog {
    dir: PathBuf,
    widths: Widths,
    /// Full segments of the live buffer, by first row.
    segments: BTreeMap<u64, ReplayFile>,
    /// Number of the first pending row.
    pending_first: u64,
    /// Pending rows, row-major.
    pending: Vec<f32>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TrainerError + '_ {
    move |source| {
        PersistError::Io {
            path: path.to_path_buf(),
            source,
        }
        .into()
    }
}

fn corrupt(path: &Path, reason: impl Into<String>) -> TrainerError {
    PersistError::Corrupt {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
    .into()
}

impl ReplayLog {
    /// An empty log in `dir/replay/` for rows of `layout`, whose next row is `first`.
    pub fn new(dir: &Path, layout: &AgentLayout, first: u64) -> Self {
        Self {
            dir: dir.join(REPLAY_DIR),
            widths: Widths::of(layout),
            segments: BTreeMap::new(),
            pending_first: first,
            pending: Vec::new(),
        }
    }

    /// A log holding the rows of `replay` (rows `rows − replay.len() .. rows`, e.g. a buffer
    /// loaded from a checkpoint that stored it whole), written out as segments now.
    pub fn from_buffer(dir: &Path, replay: &ReplayBuffer, rows: u64) -> Result<Self, TrainerError> {
        let c = replay.contents();
        let first = rows.checked_sub(c.rows.len as u64).ok_or_else(|| {
            MaddpgError::InvalidLayout(format!("{} rows stored of {rows} pushed", c.rows.len))
        })?;
        let mut log = Self::new(dir, replay.layout(), first);
        let (w, cap) = (log.widths, c.capacity as u64);
        for j in first..rows {
            let s = (j % cap) as usize;
            let row = |v: &[f32], k: usize| v[s * k..(s + 1) * k].to_vec();
            log.push_row(
                &row(&c.rows.obs, w.obs),
                &row(&c.rows.actions, w.actions),
                &row(&c.rows.rewards, w.agents),
                &row(&c.rows.next_obs, w.obs),
                &row(&c.rows.done, w.agents),
            )?;
        }
        Ok(log)
    }

    /// Appends the next row; writes a segment when one is full.
    pub fn push(&mut self, j: &JointTransition) -> Result<(), TrainerError> {
        let done: Vec<f32> = j.done.iter().map(|&d| f32::from(u8::from(d))).collect();
        self.push_row(&j.obs, &j.actions, &j.rewards, &j.next_obs, &done)
    }

    fn push_row(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        rewards: &[f32],
        next_obs: &[f32],
        done: &[f32],
    ) -> Result<(), TrainerError> {
        let w = self.widths;
        let given = obs.len() + next_obs.len() + actions.len() + rewards.len() + done.len();
        if obs.len() != w.obs || next_obs.len() != w.obs || given != w.row() {
            return Err(MaddpgError::InputLength {
                what: "replay row".into(),
                expected: w.row(),
                got: given,
            }
            .into());
        }
        for part in [obs, actions, rewards, next_obs, done] {
            self.pending.extend_from_slice(part);
        }
        if self.pending.len() == SEGMENT_ROWS * w.row() {
            let name = format!("seg-{:016}.bin", self.pending_first);
            let file = self.write(&name, self.pending_first, &self.pending)?;
            self.segments.insert(self.pending_first, file);
            self.pending_first += SEGMENT_ROWS as u64;
            self.pending.clear();
        }
        Ok(())
    }

    /// Writes one framed file of rows from `first`.
    fn write(&self, name: &str, first: u64, rows: &[f32]) -> Result<ReplayFile, TrainerError> {
        std::fs::create_dir_all(&self.dir).map_err(io(&self.dir))?;
        let n = (rows.len() / self.widths.row()) as u64;
        let mut payload = Vec::with_capacity(24 + rows.len() * 4);
        payload.extend_from_slice(&first.to_le_bytes());
        payload.extend_from_slice(&n.to_le_bytes());
        payload.extend_from_slice(&(self.widths.row() as u64).to_le_bytes());
        for v in rows {
            payload.extend_from_slice(&v.to_le_bytes());
        }
        let bytes = persist::frame(KIND, &payload);
        let path = self.dir.join(name);
        persist::atomic_write(&path, &bytes)?;
        Ok(ReplayFile {
            name: name.to_string(),
            first,
            rows: n,
            fnv1a64: persist::checksum_hex(&bytes),
        })
    }

    /// Writes the pending rows as the tail of a checkpoint of `replay` and returns the
    /// manifest that checkpoint records. `replay` must hold exactly the rows this log was
    /// given (it is checked against their count).
    pub fn save_tail(&mut self, replay: &ReplayBuffer) -> Result<ReplayManifest, TrainerError> {
        let rows = self.pending_first + (self.pending.len() / self.widths.row()) as u64;
        let cap = replay.capacity() as u64;
        if replay.len() as u64 != rows.min(cap) || replay.cursor() as u64 != rows % cap {
            return Err(MaddpgError::InvalidLayout(format!(
                "the replay buffer ({} rows, cursor {}) is not the log's {rows} rows",
                replay.len(),
                replay.cursor()
            ))
            .into());
        }
        let oldest = rows - rows.min(cap);
        self.segments.retain(|&first, f| first + f.rows > oldest);
        let mut files: Vec<ReplayFile> = self.segments.values().cloned().collect();
        if !self.pending.is_empty() {
            let name = format!("tail-{rows:016}.bin");
            files.push(self.write(&name, self.pending_first, &self.pending)?);
        }
        Ok(ReplayManifest {
            capacity: replay.capacity(),
            rows,
            rng: replay.rng_state(),
            files,
        })
    }

    /// Rebuilds the replay buffer of `manifest` from the files in `dir/replay/` (each must
    /// have the checksum the manifest recorded), and the log that continues it.
    pub fn restore(
        dir: &Path,
        layout: &AgentLayout,
        manifest: &ReplayManifest,
    ) -> Result<(ReplayBuffer, Self), TrainerError> {
        let mut log = Self::new(dir, layout, 0);
        let w = log.widths;
        let cap = manifest.capacity as u64;
        if cap == 0 {
            return Err(corrupt(&log.dir, "replay manifest of capacity 0"));
        }
        let rows = manifest.rows;
        let len = rows.min(cap) as usize;
        let oldest = rows - len as u64;
        let mut batch = Batch {
            len,
            obs: vec![0.0; len * w.obs],
            actions: vec![0.0; len * w.actions],
            rewards: vec![0.0; len * w.agents],
            next_obs: vec![0.0; len * w.obs],
            done: vec![0.0; len * w.agents],
        };
        let mut next = oldest;
        for f in &manifest.files {
            let path = log.dir.join(&f.name);
            if f.name.contains('/') || f.name.contains('\\') {
                return Err(corrupt(&path, "replay file name has a path"));
            }
            let bytes = persist::read(&path)?;
            if persist::checksum_hex(&bytes) != f.fnv1a64 {
                return Err(corrupt(
                    &path,
                    "not the file the checkpoint recorded (checksum)",
                ));
            }
            let payload = persist::unframe(&path, KIND, &bytes)?;
            let word = |k: usize| {
                let mut b = [0u8; 8];
                b.copy_from_slice(&payload[8 * k..8 * k + 8]);
                u64::from_le_bytes(b)
            };
            if payload.len() < 24 || word(0) != f.first || word(1) != f.rows {
                return Err(corrupt(&path, "header disagrees with the manifest"));
            }
            if word(2) != w.row() as u64 || payload.len() != 24 + 4 * w.row() * f.rows as usize {
                return Err(corrupt(&path, "rows of another width or length"));
            }
            let values: Vec<f32> = payload[24..]
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            let tail = f.name.starts_with("tail-");
            for (k, row) in values.chunks_exact(w.row()).enumerate() {
                let j = f.first + k as u64;
                if j < oldest {
                    continue;
                }
                if j != next {
                    return Err(corrupt(&path, format!("row {j} where row {next} belongs")));
                }
                let s = (j % cap) as usize;
                let mut at = 0;
                for (dst, width) in [
                    (&mut batch.obs, w.obs),
                    (&mut batch.actions, w.actions),
                    (&mut batch.rewards, w.agents),
                    (&mut batch.next_obs, w.obs),
                    (&mut batch.done, w.agents),
                ] {
                    dst[s * width..(s + 1) * width].copy_from_slice(&row[at..at + width]);
                    at += width;
                }
                next += 1;
            }
            if tail {
                log.pending_first = f.first;
                log.pending = values;
            } else {
                log.segments.insert(f.first, f.clone());
            }
        }
        if next != rows {
            return Err(corrupt(
                &log.dir,
                format!("the manifest's files end at row {next}, it says {rows}"),
            ));
        }
        if log.pending.is_empty() {
            log.pending_first = rows;
        }
        let contents = ReplayContents {
            capacity: manifest.capacity,
            cursor: (rows % cap) as usize,
            rng: manifest.rng.clone(),
            rows: batch,
        };
        let replay = ReplayBuffer::from_contents(layout.clone(), contents)
            .map_err(|e| corrupt(&log.dir, e.to_string()))?;
        Ok((replay, log))
    }

    /// Deletes every replay file that neither `kept` (the manifests of the checkpoints
    /// still listed) nor this log's live buffer needs. Unknown files are left alone.
    pub fn prune(&self, kept: &[ReplayManifest]) -> Result<(), TrainerError> {
        let mut needed: BTreeSet<&str> = self.segments.values().map(|f| f.name.as_str()).collect();
        for m in kept {
            needed.extend(m.files.iter().map(|f| f.name.as_str()));
        }
        let entries = match std::fs::read_dir(&self.dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(io(&self.dir)(e)),
        };
        for entry in entries {
            let entry = entry.map_err(io(&self.dir))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let ours =
                (name.starts_with("seg-") || name.starts_with("tail-")) && name.ends_with(".bin");
            if ours && !needed.contains(name.as_str()) {
                let path = entry.path();
                match std::fs::remove_file(&path) {
                    Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                        return Err(io(&path)(e));
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_learn::Transition;

    fn joint(k: u64) -> JointTransition {
        let v = k as f32;
        JointTransition {
            tick: k,
            obs: vec![v, v + 0.5, -v],
            actions: vec![0.1 * v, 0.2, -0.3, 0.4],
            rewards: vec![v, -v],
            next_obs: vec![v * 2.0, 1.0, 0.0],
            done: vec![k.is_multiple_of(3), false],
        }
    }

    fn push(replay: &mut ReplayBuffer, log: &mut ReplayLog, k: u64) {
        let j = joint(k);
        replay
            .push(&Transition {
                obs: &j.obs,
                actions: &j.actions,
                rewards: &j.rewards,
                next_obs: &j.next_obs,
                done: &j.done,
            })
            .unwrap();
        log.push(&j).unwrap();
    }

    fn files(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir.join(REPLAY_DIR))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_wrapped_buffer_is_rebuilt_exactly_from_segments_and_its_tail() {
        let dir = tempfile::tempdir().unwrap();
        let layout = AgentLayout::new(vec![2, 1]).unwrap();
        // Capacity below two segments, so the ring wraps and old segments fall out.
        let cap = SEGMENT_ROWS + SEGMENT_ROWS / 2;
        let mut replay = ReplayBuffer::new(layout.clone(), cap, 5).unwrap();
        let mut log = ReplayLog::new(dir.path(), &layout, 0);
        let rows = 3 * SEGMENT_ROWS as u64 + 17;
        for k in 0..rows {
            push(&mut replay, &mut log, k);
        }
        let mut batch = Batch::default();
        replay.sample_into(3, &mut batch).unwrap();
        let m = log.save_tail(&replay).unwrap();
        assert_eq!(m.rows, rows);
        // Rows rows-cap.. live: the segment from row 0 is not needed any more.
        assert_eq!(m.files.len(), 3, "{:?}", m.files);
        assert_eq!(m.files[0].first, SEGMENT_ROWS as u64);
        log.prune(std::slice::from_ref(&m)).unwrap();
        assert_eq!(files(dir.path()).len(), 3, "{:?}", files(dir.path()));
        let (back, mut log2) = ReplayLog::restore(dir.path(), &layout, &m).unwrap();
        assert_eq!(
            back.contents(),
            replay.contents(),
            "rows, cursor and sampler"
        );
        // The restored log continues: the next checkpoint of both agrees.
        let mut replay2 = back;
        for k in rows..rows + 5 {
            push(&mut replay, &mut log, k);
            push(&mut replay2, &mut log2, k);
        }
        assert_eq!(log2.save_tail(&replay2).unwrap().files, {
            let m = log.save_tail(&replay).unwrap();
            m.files
        });
    }

    #[test]
    fn a_damaged_or_replaced_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let layout = AgentLayout::new(vec![2, 1]).unwrap();
        let mut replay = ReplayBuffer::new(layout.clone(), 100, 5).unwrap();
        let mut log = ReplayLog::new(dir.path(), &layout, 0);
        for k in 0..10 {
            push(&mut replay, &mut log, k);
        }
        let m = log.save_tail(&replay).unwrap();
        let tail = dir.path().join(REPLAY_DIR).join(&m.files[0].name);
        let bytes = std::fs::read(&tail).unwrap();
        std::fs::write(&tail, &bytes[..bytes.len() - 3]).unwrap();
        let e = ReplayLog::restore(dir.path(), &layout, &m)
            .err()
            .expect("refused");
        assert!(e.to_string().contains("checksum"), "{e}");
        std::fs::remove_file(&tail).unwrap();
        assert!(ReplayLog::restore(dir.path(), &layout, &m).is_err());
    }

    #[test]
    fn a_buffer_loaded_whole_is_written_out_as_segments() {
        let dir = tempfile::tempdir().unwrap();
        let layout = AgentLayout::new(vec![2, 1]).unwrap();
        let mut replay = ReplayBuffer::new(layout.clone(), 50, 5).unwrap();
        let other = tempfile::tempdir().unwrap();
        let mut scratch = ReplayLog::new(other.path(), &layout, 0);
        for k in 0..70 {
            push(&mut replay, &mut scratch, k);
        }
        let mut log = ReplayLog::from_buffer(dir.path(), &replay, 70).unwrap();
        let m = log.save_tail(&replay).unwrap();
        assert_eq!(m.files[0].first, 20, "the 50 newest rows");
        let (back, _) = ReplayLog::restore(dir.path(), &layout, &m).unwrap();
        assert_eq!(back.contents(), replay.contents());
    }
}
