//! Recordings of hunts in MCAP, the container of rosbag2 and Foxglove, so that a run opens in
//! the tools robotics people already use.
//!
//! A recording holds one channel per stream ([`schema::Channel`]): the map and start positions
//! once, then per tick the world tick (accepted poses, fitness, alive, generation, leader), the
//! robots' decisions (role, Dp, velocity), the targets (the one in focus, and every one of a
//! hunt of several with its capture), Foxglove's `foxglove.SceneUpdate` (a
//! flat scene), the events (hunt started, robot lost / restarted, world restarted, capture,
//! hunt ended) and the summary so far at every iteration start. The per-tick messages are
//! protobuf, each message declared once with its descriptor as the schema ([`proto`],
//! Foxglove's in [`foxglove`]), the others JSON with a JSON Schema ([`schema`]); chunks are
//! zstd-compressed (read back through [`zstd_chunks`]); the MCAP metadata record `hfc-swarm` carries the seed, the full config
//! (TOML), the shared-memory layout version and the format version. Each channel's messages
//! are encoded in one place, [`encode`], for the recorder and the live Foxglove server alike.
//!
//! Guarantees: [`Recorder`] never blocks the hunt on the disk (a writer thread does the
//! encoding; an inline recorder only encodes, and a sealer thread writes), the final file name appears only when the file is complete ([`writer`]), and
//! [`read`] reads a cut-short or damaged file up to its last intact chunk with a warning,
//! never a panic ([`reader`]). [`replay`] re-runs a recorded seed to check the algorithm
//! still produces the recorded trajectory.

pub mod encode;
pub mod foxglove;
pub mod mcap_writer;
pub mod messages;
pub mod palette;
pub mod pb_writer;
pub mod proto;
pub mod reader;
pub mod replay;
pub mod scene;
pub mod schema;
pub mod writer;
pub mod zstd_chunks;

pub use messages::{EventKind, EventMsg};
pub use reader::{Frame, Recording, read, read_bytes};
pub use writer::{RecordOptions, RecordStats, Recorder, decisions_of, partial_path, rewrite};

use std::path::{Path, PathBuf};

/// Version of the recording format (channels, schemas, encodings, metadata keys) written.
/// Version 1 had every channel in JSON; 2 has the per-tick channels in protobuf; 3 adds every
/// target of a hunt of several to `/hfc/target` (`targets`, a field added to `hfc.v2.Target`:
/// format 2's decoders skip it, and a format 2 recording reads with no `targets`).
pub const FORMAT_VERSION: u32 = 3;
/// The oldest format version the reader still reads.
pub const OLDEST_READABLE_FORMAT: u32 = 1;
/// Name of the MCAP metadata record that describes the run.
pub const METADATA_NAME: &str = "hfc-swarm";

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file system refused (create, write, rename, read).
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A message or the config could not be encoded.
    #[error("cannot encode a recording message: {0}")]
    Encode(String),
    /// The file does not start with the MCAP magic.
    #[error("{path}: not an MCAP file")]
    NotMcap { path: PathBuf },
    /// The file is MCAP but its run description is missing or unreadable.
    #[error("{path}: not a readable hfc-swarm recording: {reason}")]
    BadMetadata { path: PathBuf, reason: String },
    /// The hunt to record could not be set up (config, map).
    #[error(transparent)]
    Sim(#[from] hfc_core::sim::SimError),
    /// The recorded run cannot be re-run here.
    #[error("cannot re-run the recording: {0}")]
    Replay(String),
}

impl RecordError {
    fn io(path: &Path, source: std::io::Error) -> RecordError {
        RecordError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// Whether the error is the input's fault (a file that is not a readable recording).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RecordError::NotMcap { .. }
                | RecordError::BadMetadata { .. }
                | RecordError::Replay(_)
                | RecordError::Sim(_)
        ) || matches!(self, RecordError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

/// Run one hunt in this process and record it to `path`.
pub fn record_hunt(
    cfg: &hfc_core::config::Config,
    seed: u64,
    path: &Path,
    opts: RecordOptions,
) -> Result<(hfc_core::world::HuntSummary, RecordStats), RecordError> {
    let mut hunt = hfc_core::sim::Hunt::new(cfg, seed)?;
    let mut rec = Recorder::create(path, hunt.world(), opts)?;
    while hunt.step_observed(&mut |v| {
        rec.tick(v.world, v.tick, decisions_of(v.tick, v.commands));
    }) {}
    let stats = rec.finish(hunt.world())?;
    Ok((hunt.world().summary(), stats))
}

/// `swarm eval --record-dir DIR`: hunts of seeds `seed..seed + episodes` on `threads`
/// threads, each recorded as `DIR/seed-<N>.mcap`; the same report as `eval::evaluate`.
pub fn record_eval(
    cfg: &hfc_core::config::Config,
    seed: u64,
    episodes: u64,
    threads: usize,
    dir: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<
    (
        hfc_core::sim::eval::EvalReport,
        Vec<hfc_core::world::HuntSummary>,
    ),
    RecordError,
> {
    cfg.validate().map_err(hfc_core::sim::SimError::from)?;
    std::fs::create_dir_all(dir).map_err(|e| RecordError::io(dir, e))?;
    let start = std::time::Instant::now();
    let runs = hfc_core::sim::eval::run_seeds(seed, episodes, threads, progress, |run_seed| {
        let path = dir.join(format!("seed-{run_seed}.mcap"));
        record_hunt(cfg, run_seed, &path, RecordOptions::default()).map(|(sum, _)| sum)
    })?;
    let wall = start.elapsed().as_secs_f64();
    Ok((hfc_core::sim::eval::report(cfg, seed, &runs, wall), runs))
}

impl hfc_core::failure::Failure for RecordError {
    fn exit_code(&self) -> i32 {
        hfc_core::failure::exit_code(self.is_bad_input())
    }
}
