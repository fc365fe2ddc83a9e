//! Recordings: every field written reads back equal; a cut-short or corrupted file reads up
//! to its last intact chunk with a warning and never panics; the `mcap` crate's own readers
//! accept the file.

use glam::Vec2;
use hfc_core::config::Config;
use hfc_core::hfc::Role;
use hfc_core::robot::RobotCommand;
use hfc_core::sim::{Hunt, run_hunt};
use hfc_core::world::WorldTick;
use hfc_record::messages::EventKind;
use hfc_record::schema::{Channel, Encoding};
use hfc_record::{self as record, RecordOptions, Recorder, decisions_of};
use std::path::{Path, PathBuf};

/// What the hunt showed the recorder, kept for comparison.
struct Seen {
    ticks: Vec<(WorldTick, Vec2, Vec<RobotCommand>)>,
}

/// A long hunt (no capture possible) so that the recording spans many chunks.
fn long_config() -> Config {
    let mut cfg = Config::default();
    cfg.capture.min_hunters = 4;
    cfg.capture.radius = 0.01;
    cfg.world.max_iterations = 60;
    cfg
}

fn small_chunks() -> RecordOptions {
    RecordOptions {
        chunk_size: 16 * 1024,
        ..RecordOptions::default()
    }
}

fn record_seen(cfg: &Config, seed: u64, path: &Path, opts: RecordOptions) -> Seen {
    let mut hunt = Hunt::new(cfg, seed).expect("hunt");
    let mut rec = Recorder::create(path, hunt.world(), opts).expect("recorder");
    let mut seen = Seen { ticks: Vec::new() };
    while hunt.step_observed(&mut |v| {
        seen.ticks.push((
            v.tick.clone(),
            v.world.target_position(),
            v.commands.to_vec(),
        ));
        rec.tick(v.world, v.tick, decisions_of(v.tick, v.commands));
    }) {}
    let last = hunt.world().observe();
    seen.ticks
        .push((last, hunt.world().target_position(), Vec::new()));
    rec.finish(hunt.world()).expect("finish");
    seen
}

fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join(name);
    (dir, path)
}

#[test]
fn every_field_reads_back_as_written() {
    let cfg = Config::default();
    let (_d, path) = tmp("hunt.mcap");
    let seen = record_seen(&cfg, 7, &path, RecordOptions::default());
    assert!(
        !record::partial_path(&path).exists(),
        "the .partial file is renamed"
    );
    let rec = record::read(&path).expect("read");
    assert!(rec.complete, "{:?}", rec.warnings);
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    assert_eq!(rec.seed, 7);
    assert_eq!(rec.config, cfg);
    assert_eq!(rec.layout_version, shm_layout::LAYOUT_VERSION);

    let hunt = Hunt::new(&cfg, 7).expect("hunt");
    let map = rec.map.as_ref().expect("map");
    assert_eq!(map.obstacles, hunt.world().map().obstacles);
    assert_eq!(map.width, cfg.world.width);
    let scenario = rec.scenario.as_ref().expect("scenario");
    assert_eq!(scenario.hunters, hunt.world().poses().to_vec());

    assert_eq!(rec.frames.len(), seen.ticks.len());
    for (f, (tick, target, cmds)) in rec.frames.iter().zip(&seen.ticks) {
        let w = &f.world;
        assert_eq!(w.tick, tick.tick);
        assert_eq!(w.iteration, tick.iteration);
        assert_eq!(w.tick_in_iteration, tick.tick_in_iteration);
        assert_eq!(w.captured, tick.captured);
        assert_eq!(w.done, tick.done);
        assert_eq!(w.slots.len(), tick.slots.len());
        for (a, b) in w.slots.iter().zip(&tick.slots) {
            // Bit for bit: the JSON text of an f32 reads back to the same f32.
            assert_eq!(a.pose.x.to_bits(), b.pose.x.to_bits());
            assert_eq!(a.pose.y.to_bits(), b.pose.y.to_bits());
            assert_eq!(a.fitness.to_bits(), b.fitness.to_bits());
            assert_eq!((a.alive, a.generation), (b.alive, b.generation));
        }
        let t = f.target.as_ref().expect("target");
        assert_eq!((t.tick, t.position), (tick.tick, *target));
        let robots = f.robots.as_ref().expect("robot states");
        assert_eq!(robots.robots.len(), cmds.len());
        for (d, c) in robots.robots.iter().zip(cmds) {
            assert_eq!((d.role, d.dp, d.velocity), (c.role, Some(c.dp), c.velocity));
        }
        let leader = cmds.iter().position(|c| c.role == Role::Leader);
        assert_eq!(w.leader, leader);
    }
    let expected = run_hunt(&cfg, 7).expect("run");
    let fin = rec.final_summary().expect("final summary");
    assert_eq!(fin.summary, expected);
    assert_eq!(fin.tick, expected.ticks);
    let kinds: Vec<EventKind> = rec.events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds.first(), Some(&EventKind::HuntStarted));
    assert_eq!(kinds.last(), Some(&EventKind::HuntEnded));
    assert_eq!(
        kinds.contains(&EventKind::Capture),
        expected.captured,
        "{kinds:?}"
    );
    // One progress summary per iteration start, plus the final one.
    assert_eq!(
        rec.summaries.len() as u32,
        expected.iterations + 1,
        "{:?}",
        rec.summaries.iter().map(|s| s.tick).collect::<Vec<_>>()
    );
}

#[test]
fn the_same_seed_writes_the_same_bytes() {
    let cfg = Config::default();
    let (_d, a) = tmp("a.mcap");
    let (_e, b) = tmp("b.mcap");
    record::record_hunt(&cfg, 3, &a, RecordOptions::default()).expect("a");
    record::record_hunt(&cfg, 3, &b, RecordOptions::default()).expect("b");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn the_mcap_crates_own_readers_accept_the_file() {
    let (_d, path) = tmp("hunt.mcap");
    record_seen(&long_config(), 1, &path, small_chunks());
    let bytes = std::fs::read(&path).unwrap();
    // Streaming reader with its default checks (chunk CRCs, magic at both ends), chunks
    // opened by the recorder's zstd decompressor (the `mcap` crate's own is not compiled in).
    let mut per_topic = std::collections::BTreeMap::<String, u64>::new();
    let mut stream = mcap::sans_io::MessageReader::new();
    stream
        .add_decompressor(record::zstd_chunks::ZstdChunks::default())
        .expect("registered");
    let mut fed = 0;
    while let Some(event) = stream.next_event() {
        let m = match event.expect("message") {
            mcap::sans_io::MessageReadEvent::ReadRequest(n) => {
                let n = n.min(bytes.len() - fed);
                stream.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                stream.notify_read(n);
                fed += n;
                continue;
            }
            mcap::sans_io::MessageReadEvent::Message(m) => m,
        };
        let ch = &m.channel;
        let c = Channel::from_topic(&ch.topic).expect("a known topic");
        let schema = ch.schema.as_ref().expect("schema");
        assert_eq!(schema.name, c.schema_name());
        match c.encoding() {
            Encoding::Json => {
                assert_eq!(ch.message_encoding, "json");
                assert_eq!(schema.encoding, "jsonschema");
                let _: serde_json::Value =
                    serde_json::from_slice(&schema.data).expect("schema is JSON");
                let _: serde_json::Value =
                    serde_json::from_slice(&m.data).expect("message is JSON");
            }
            Encoding::Protobuf => {
                assert_eq!(ch.message_encoding, "protobuf");
                assert_eq!(schema.encoding, "protobuf");
                let types = descriptor::Types::of_set(&schema.data);
                types.check(&format!(".{}", schema.name), &m.data);
            }
        }
        *per_topic.entry(ch.topic.clone()).or_default() += 1;
    }
    // The summary section: statistics agree, chunks are compressed, metadata is indexed.
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, per_topic.values().sum::<u64>());
    assert!(summary.chunk_indexes.len() > 3, "several chunks");
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).expect("metadata");
    assert_eq!(meta.name, record::METADATA_NAME);
    for key in ["seed", "config", "layout_version", "format_version"] {
        assert!(meta.metadata.contains_key(key), "{key}");
    }
    // Indexed reading of every chunk gives the same messages.
    let mut indexed = 0u64;
    let mut by_index = mcap::sans_io::IndexedReader::new(&summary).expect("indexed reader");
    by_index
        .add_decompressor(record::zstd_chunks::ZstdChunks::default())
        .expect("registered");
    while let Some(event) = by_index.next_event() {
        match event.expect("message") {
            mcap::sans_io::IndexedReadEvent::ReadChunkRequest { offset, length } => {
                let at = offset as usize;
                by_index
                    .insert_chunk_record_data(offset, &bytes[at..at + length])
                    .expect("chunk");
            }
            mcap::sans_io::IndexedReadEvent::Message { .. } => indexed += 1,
        }
    }
    assert_eq!(indexed, stats.message_count);
    for c in Channel::ALL {
        assert!(
            per_topic.get(c.topic()).copied().unwrap_or(0) > 0,
            "{c:?} has messages"
        );
    }
}

#[test]
fn a_cut_short_file_reads_to_its_last_intact_chunk_with_a_warning() {
    let (_d, path) = tmp("hunt.mcap");
    record_seen(&long_config(), 2, &path, small_chunks());
    let full = record::read(&path).expect("full");
    let bytes = std::fs::read(&path).unwrap();
    let mut fewer = Vec::new();
    for frac in [0.3, 0.5, 0.75, 0.97] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let short = path.with_extension(format!("cut{cut}.mcap"));
        std::fs::write(&short, &bytes[..cut]).unwrap();
        let rec = record::read(&short).expect("a cut-short file is read");
        assert!(!rec.complete);
        assert!(
            rec.warnings.iter().any(|w| w.contains("cut short")),
            "{:?}",
            rec.warnings
        );
        // A cut inside the summary section (after the data) loses no tick.
        assert!(!rec.frames.is_empty() && rec.frames.len() <= full.frames.len());
        assert_eq!(rec.frames[..], full.frames[..rec.frames.len()]);
        assert_eq!(rec.config, full.config);
        fewer.push(rec.frames.len());
    }
    assert!(fewer.windows(2).all(|w| w[0] <= w[1]), "{fewer:?}");
}

#[test]
fn a_flipped_byte_inside_a_chunk_stops_reading_at_that_chunk() {
    let (_d, path) = tmp("hunt.mcap");
    record_seen(&long_config(), 4, &path, small_chunks());
    let full = record::read(&path).expect("full");
    let mut bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let third = &summary.chunk_indexes[2];
    let at = (third.chunk_start_offset + third.chunk_length / 2) as usize;
    bytes[at] ^= 0x10;
    let rec = record::read_bytes(&path, &bytes).expect("read");
    assert!(!rec.complete);
    assert!(
        rec.warnings.iter().any(|w| w.contains("CRC")),
        "{:?}",
        rec.warnings
    );
    // The frames of the first two chunks survive (their world ticks, by the message indexes).
    let before: u64 = summary.chunk_indexes[..2]
        .iter()
        .map(|c| {
            let idx = summary.read_message_indexes(&bytes, c).unwrap();
            idx.iter()
                .filter(|(ch, _)| ch.topic == Channel::WorldTick.topic())
                .map(|(_, entries)| entries.len() as u64)
                .sum::<u64>()
        })
        .sum();
    // A tick whose messages straddle into the damaged chunk is dropped whole.
    let kept = rec.frames.len() as u64;
    assert!(kept == before || kept + 1 == before, "{kept} of {before}");
    assert_eq!(rec.frames[..], full.frames[..rec.frames.len()]);
}

#[test]
fn damage_anywhere_never_panics_and_never_passes_unnoticed() {
    let (_d, path) = tmp("hunt.mcap");
    record_seen(&Config::default(), 5, &path, small_chunks());
    let full = record::read(&path).expect("full");
    let bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    // ~300 positions spread over the whole file (header, chunks, indexes, summary, footer),
    // plus the last 64 bytes one by one.
    let mut positions: Vec<usize> = (0..300).map(|k| k * n / 300).collect();
    positions.extend(n.saturating_sub(64)..n);
    for &at in &positions {
        for damaged in [
            {
                let mut b = bytes.clone();
                b[at] ^= 0xff;
                b
            },
            bytes[..at].to_vec(),
        ] {
            match record::read_bytes(&path, &damaged) {
                Err(e) => assert!(e.is_bad_input(), "byte {at}: {e}"),
                Ok(rec) => {
                    assert!(
                        !rec.warnings.is_empty(),
                        "damage at byte {at} went unnoticed"
                    );
                    let k = rec.frames.len().min(full.frames.len());
                    if rec.config == full.config {
                        assert_eq!(rec.frames[..k], full.frames[..k], "byte {at}");
                    }
                }
            }
        }
    }
}

#[test]
fn a_recording_dropped_without_finish_keeps_its_partial_name_and_reads() {
    let (_d, path) = tmp("hunt.mcap");
    let cfg = long_config();
    let mut hunt = Hunt::new(&cfg, 9).expect("hunt");
    let mut rec = Recorder::create(&path, hunt.world(), small_chunks()).expect("recorder");
    for _ in 0..300 {
        hunt.step_observed(&mut |v| rec.tick(v.world, v.tick, decisions_of(v.tick, v.commands)));
    }
    // Dropped without finish (as on an error path): the file keeps its .partial name.
    drop(rec);
    assert!(!path.exists());
    let partial = record::partial_path(&path);
    let read = record::read(&partial).expect("partial file is read");
    assert_eq!(read.frames.len(), 300);
    assert!(read.final_summary().is_none());
}

/// Decoding a protobuf message by its schema alone, as a tool that knows nothing of this
/// program does: the descriptor set gives each message type's fields; every field of the
/// message (and of every message in it) must be declared there, with a matching wire type.
mod descriptor {
    use hfc_record::proto::{Fields, Value};
    use std::collections::HashMap;

    /// Field number → (type code, type name) per message full name (`.pkg.Name`).
    pub struct Types(HashMap<String, HashMap<u32, (u64, String)>>);

    fn text(v: Value<'_>, n: u32) -> String {
        String::from_utf8(v.as_bytes(n).expect("bytes").to_vec()).expect("UTF-8")
    }

    impl Types {
        pub fn of_set(set: &[u8]) -> Types {
            let mut types = HashMap::new();
            for f in Fields::new(set) {
                let (n, file) = f.expect("set");
                assert_eq!(n, 1);
                let (mut package, mut messages) = (String::new(), Vec::new());
                for f in Fields::new(file.as_bytes(1).unwrap()) {
                    match f.expect("file") {
                        (2, v) => package = text(v, 2),
                        (4, v) => messages.push(v.as_bytes(4).unwrap()),
                        _ => {}
                    }
                }
                for m in messages {
                    let (mut name, mut fields) = (String::new(), HashMap::new());
                    for f in Fields::new(m) {
                        match f.expect("message") {
                            (1, v) => name = text(v, 1),
                            (2, v) => {
                                let (mut number, mut ty, mut type_name) = (0, 0, String::new());
                                for f in Fields::new(v.as_bytes(2).unwrap()) {
                                    match f.expect("field") {
                                        (3, v) => number = v.as_u32(3).unwrap(),
                                        (5, v) => ty = v.as_u64(5).unwrap(),
                                        (6, v) => type_name = text(v, 6),
                                        _ => {}
                                    }
                                }
                                fields.insert(number, (ty, type_name));
                            }
                            _ => {}
                        }
                    }
                    types.insert(format!(".{package}.{name}"), fields);
                }
            }
            Types(types)
        }

        /// Decode `data` as message `name`, recursively; panics on anything undeclared.
        pub fn check(&self, name: &str, data: &[u8]) {
            let fields = self
                .0
                .get(name)
                .unwrap_or_else(|| panic!("{name} is not in the set"));
            for f in Fields::new(data) {
                let (n, v) = f.unwrap_or_else(|e| panic!("{name}: {e}"));
                let (ty, type_name) = fields
                    .get(&n)
                    .unwrap_or_else(|| panic!("{name} has no field {n}"));
                match (ty, v) {
                    // double, fixed64
                    (1 | 6, Value::Fixed64(_)) => {}
                    // float, fixed32
                    (2 | 7, Value::Fixed32(_)) => {}
                    // int64, uint64, int32, bool, uint32, enum
                    (3 | 4 | 5 | 8 | 13 | 14, Value::Varint(_)) => {}
                    (9, Value::Len(s)) => {
                        std::str::from_utf8(s).expect("a string field is UTF-8");
                    }
                    (11, Value::Len(m)) => self.check(type_name, m),
                    _ => panic!("{name}.{n}: type {ty} but wire value {v:?}"),
                }
            }
        }
    }
}
