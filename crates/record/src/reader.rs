//! Reading a recording back, whole or damaged.
//!
//! The file is read front to back with the `mcap` crate's streaming reader, which checks
//! every chunk's CRC before it yields any of the chunk's messages, and the data and summary
//! section CRCs when the footer is there. Reading never stops with a panic or an error on a
//! damaged file once the metadata has been read: it keeps every message of every intact
//! chunk before the damage and says in a warning where it stopped (the last good tick and
//! the byte offset reached). It fails only when the file is not an MCAP recording of this
//! program at all (no magic, no metadata, no config).

use super::messages::{
    EventMsg, MapMsg, RobotStatesMsg, ScenarioMsg, SummaryMsg, TargetMsg, WorldTickMsg,
};
use super::schema::{Channel, Encoding};
use super::zstd_chunks::linear_reader;
use super::{FORMAT_VERSION, METADATA_NAME, OLDEST_READABLE_FORMAT, RecordError, proto};
use hfc_core::config::Config;
use mcap::sans_io::{LinearReadEvent, LinearReaderOptions};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Everything recorded at one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub world: WorldTickMsg,
    /// The robots' decisions for this tick (none for the final tick).
    pub robots: Option<RobotStatesMsg>,
    pub target: Option<TargetMsg>,
}

/// A recording as read.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The MCAP metadata record (`seed`, `config`, `layout_version`, …).
    pub metadata: BTreeMap<String, String>,
    pub seed: u64,
    pub config: Config,
    pub layout_version: u32,
    pub format_version: u32,
    pub map: Option<MapMsg>,
    pub scenario: Option<ScenarioMsg>,
    /// One frame per recorded tick, in tick order.
    pub frames: Vec<Frame>,
    pub events: Vec<EventMsg>,
    /// Summaries in the order written; the last is the newest.
    pub summaries: Vec<SummaryMsg>,
    /// Messages per topic.
    pub message_counts: BTreeMap<String, u64>,
    /// The file ended with its footer and every CRC matched.
    pub complete: bool,
    /// What was wrong with the file, for people (empty for a complete recording).
    pub warnings: Vec<String>,
}

impl Recording {
    /// The newest summary: the final one of a complete hunt, else the last progress summary.
    pub fn summary(&self) -> Option<&SummaryMsg> {
        self.summaries.last()
    }

    /// The final summary, if the hunt's end was recorded.
    pub fn final_summary(&self) -> Option<&SummaryMsg> {
        self.summaries.iter().rev().find(|s| s.is_final)
    }

    /// The config's capture radius etc. are in `config`; the map's size for plots.
    pub fn world_size(&self) -> (f32, f32) {
        self.map
            .as_ref()
            .map_or((self.config.world.width, self.config.world.height), |m| {
                (m.width, m.height)
            })
    }
}

/// Largest record or chunk (compressed or not) the reader accepts, bytes.
const RECORD_LIMIT: usize = 64 << 20;

/// Read the recording at `path` (a `.partial` file of a killed run too).
pub fn read(path: &Path) -> Result<Recording, RecordError> {
    let bytes = std::fs::read(path).map_err(|e| RecordError::io(path, e))?;
    read_bytes(path, &bytes)
}

#[derive(Default)]
struct Acc {
    metadata: Option<BTreeMap<String, String>>,
    channels: HashMap<u16, (Channel, Encoding)>,
    map: Option<MapMsg>,
    scenario: Option<ScenarioMsg>,
    frames: Vec<Frame>,
    by_tick: HashMap<u64, usize>,
    events: Vec<EventMsg>,
    summaries: Vec<SummaryMsg>,
    counts: BTreeMap<String, u64>,
    warnings: Vec<String>,
    bad_messages: u64,
}

impl Acc {
    /// Decode a JSON message; one that does not decode is counted and skipped.
    fn decode<T: serde::de::DeserializeOwned>(&mut self, data: &[u8]) -> Option<T> {
        let r = serde_json::from_slice(data).ok();
        self.counted(r)
    }

    /// Decode a message of a channel that is JSON in format 1 and protobuf since format 2.
    fn decode_with<T: serde::de::DeserializeOwned>(
        &mut self,
        encoding: Encoding,
        data: &[u8],
        proto: impl FnOnce(&[u8]) -> Result<T, proto::DecodeError>,
    ) -> Option<T> {
        match encoding {
            Encoding::Json => self.decode(data),
            Encoding::Protobuf => {
                let r = proto(data).ok();
                self.counted(r)
            }
        }
    }

    fn counted<T>(&mut self, r: Option<T>) -> Option<T> {
        if r.is_none() {
            self.bad_messages += 1;
        }
        r
    }

    fn frame_for(&mut self, tick: u64) -> Option<&mut Frame> {
        self.by_tick
            .get(&tick)
            .copied()
            .map(|i| &mut self.frames[i])
    }

    fn message(&mut self, channel_id: u16, data: &[u8]) {
        let Some(&(c, enc)) = self.channels.get(&channel_id) else {
            self.bad_messages += 1;
            return;
        };
        *self.counts.entry(c.topic().to_string()).or_default() += 1;
        match c {
            Channel::Map => self.map = self.decode(data),
            Channel::Scenario => self.scenario = self.decode(data),
            Channel::WorldTick => {
                if let Some(w) = self.decode_with::<WorldTickMsg>(enc, data, proto::read_world_tick)
                {
                    let tick = w.tick;
                    self.by_tick.insert(tick, self.frames.len());
                    self.frames.push(Frame {
                        world: w,
                        robots: None,
                        target: None,
                    });
                }
            }
            Channel::RobotState => {
                if let Some(r) = self.decode_with(enc, data, proto::read_robot_states) {
                    match self.frame_for(r.tick) {
                        Some(f) => f.robots = Some(r),
                        None => self.bad_messages += 1,
                    }
                }
            }
            Channel::Target => {
                if let Some(t) = self.decode_with(enc, data, proto::read_target) {
                    match self.frame_for(t.tick) {
                        Some(f) => f.target = Some(t),
                        None => self.bad_messages += 1,
                    }
                }
            }
            Channel::Events => {
                if let Some(e) = self.decode(data) {
                    self.events.push(e);
                }
            }
            Channel::Summary => {
                if let Some(s) = self.decode(data) {
                    self.summaries.push(s);
                }
            }
            Channel::Scene => {}
        }
    }

    fn record(&mut self, opcode: u8, data: &[u8]) -> Result<(), mcap::McapError> {
        use mcap::records::Record;
        match mcap::parse_record(opcode, data)? {
            Record::Metadata(m) if m.name == METADATA_NAME => self.metadata = Some(m.metadata),
            Record::Channel(ch) => {
                let c = Channel::from_topic(&ch.topic);
                let e = Encoding::from_message_encoding(&ch.message_encoding);
                if let (Some(c), Some(e)) = (c, e) {
                    self.channels.insert(ch.id, (c, e));
                }
            }
            Record::Message { header, data } => self.message(header.channel_id, &data),
            _ => {}
        }
        Ok(())
    }
}

/// Read a recording from memory; `path` only names it in messages.
pub fn read_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, RecordError> {
    if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
        return Err(RecordError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let opts = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        // Bounds what a damaged length field can make the reader allocate; far above any
        // chunk this program writes.
        .with_record_length_limit(bytes.len().max(RECORD_LIMIT));
    let mut reader = linear_reader(opts);
    let mut acc = Acc::default();
    let mut fed = 0usize;
    let mut stop: Option<String> = None;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                // Never hand the reader more than the file has: a damaged length field must
                // not become a huge allocation.
                let n = need.min(bytes.len() - fed);
                reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                if let Err(e) = acc.record(opcode, data) {
                    stop = Some(format!("unreadable record: {e}"));
                    break;
                }
            }
            Err(mcap::McapError::UnexpectedEof) => {
                stop = Some("the file ends without its footer (cut short)".into());
                break;
            }
            Err(e) => {
                stop = Some(e.to_string());
                break;
            }
        }
    }
    let Some(metadata) = acc.metadata.take() else {
        return Err(RecordError::BadMetadata {
            path: path.to_path_buf(),
            reason: match &stop {
                Some(s) => format!("no `{METADATA_NAME}` metadata record before the damage: {s}"),
                None => format!("no `{METADATA_NAME}` metadata record"),
            },
        });
    };
    let bad_meta = |reason: String| RecordError::BadMetadata {
        path: path.to_path_buf(),
        reason,
    };
    let get = |k: &str| {
        metadata
            .get(k)
            .ok_or_else(|| bad_meta(format!("metadata has no `{k}`")))
    };
    let seed: u64 = get("seed")?
        .parse()
        .map_err(|e| bad_meta(format!("`seed`: {e}")))?;
    let config = Config::from_toml_str(get("config")?, None)
        .map_err(|e| bad_meta(format!("`config`: {e}")))?;
    let layout_version: u32 = get("layout_version")?
        .parse()
        .map_err(|e| bad_meta(format!("`layout_version`: {e}")))?;
    let format_version: u32 = get("format_version")?
        .parse()
        .map_err(|e| bad_meta(format!("`format_version`: {e}")))?;
    if !(OLDEST_READABLE_FORMAT..=FORMAT_VERSION).contains(&format_version) {
        return Err(bad_meta(format!(
            "recording format {format_version}, this program reads formats \
             {OLDEST_READABLE_FORMAT}-{FORMAT_VERSION}"
        )));
    }
    let mut warnings = std::mem::take(&mut acc.warnings);
    let complete = stop.is_none();
    if stop.is_some() {
        // A tick's messages may straddle two chunks: a tick whose robot states or target
        // were in the lost chunk is dropped whole.
        while acc
            .frames
            .last()
            .is_some_and(|f| f.robots.is_none() || f.target.is_none())
        {
            acc.frames.pop();
        }
    }
    if let Some(s) = stop {
        let last = acc
            .frames
            .last()
            .map_or("no tick".to_string(), |f| format!("tick {}", f.world.tick));
        warnings.push(format!(
            "{}: stopped reading at byte {fed} of {}: {s}; kept everything up to the last intact chunk ({last})",
            path.display(),
            bytes.len()
        ));
    }
    if acc.bad_messages > 0 {
        warnings.push(format!(
            "{}: {} messages could not be decoded and were skipped",
            path.display(),
            acc.bad_messages
        ));
    }
    for w in acc.frames.windows(2) {
        if w[1].world.tick != w[0].world.tick + 1 {
            warnings.push(format!(
                "{}: ticks {}..{} are missing",
                path.display(),
                w[0].world.tick + 1,
                w[1].world.tick
            ));
        }
    }
    Ok(Recording {
        metadata,
        seed,
        config,
        layout_version,
        format_version,
        map: acc.map,
        scenario: acc.scenario,
        frames: acc.frames,
        events: acc.events,
        summaries: acc.summaries,
        message_counts: acc.counts,
        complete,
        warnings,
    })
}
