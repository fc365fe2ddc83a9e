//! A streaming MCAP writer for recordings: message records are framed straight into the open
//! chunk's buffer, and each chunk is compressed by one zstd call when it is full, either in
//! the call that filled it or on a sealer thread of its own ([`McapWriter::with_sealer_thread`],
//! for a caller whose loop must not stall while a full chunk is compressed and written).
//!
//! Why not the `mcap` crate's writer (the reader side still uses the crate): it pushes every
//! field of every record through its streaming compressor as a separate small write, which
//! made recording a tick cost the hunt's thread more than this writer does even with
//! compression off (`swarm bench-record`, the inline variant; figures in BENCHMARKS.md §
//! Recording). The files it writes are checked with the
//! `mcap` crate's own readers (indexed, streaming, CRCs) in the tests.
//!
//! Layout (MCAP v0): magic, Header, then in the data section Schema and Channel records (as
//! they are added, outside chunks), Metadata records, and zstd Chunks each followed by its
//! Message Index records; then Data End (with the CRC-32 of everything before it), the summary
//! section (schemas, channels, statistics, chunk indexes, metadata indexes, each group listed
//! in a Summary Offset record), the Footer with the summary CRC, and the magic again.
//!
//! Invariants: a chunk is written whole or not at all before the next one starts, so a file
//! cut short (the process was killed) has intact chunks up to where it stops; message index
//! entries are in write order, which is log-time order for a recording; the sealer does its
//! jobs in the order they were given, so both ways write the same bytes.

use mcap::MAGIC;
use mcap::records::op;
use std::collections::BTreeMap;
use std::io::{self, Write};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// The chunk compression, as MCAP names it.
const COMPRESSION: &[u8] = b"zstd";

fn u16le(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn u32le(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn u64le(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// A length-prefixed (u32) byte string.
fn bytes32(b: &mut Vec<u8>, v: &[u8]) {
    u32le(b, v.len() as u32);
    b.extend_from_slice(v);
}

/// An MCAP map: its byte length (u32), then the entries `entries` appends.
fn map(b: &mut Vec<u8>, entries: impl FnOnce(&mut Vec<u8>)) {
    let at = b.len();
    u32le(b, 0);
    entries(b);
    let len = (b.len() - at - 4) as u32;
    b[at..at + 4].copy_from_slice(&len.to_le_bytes());
}

fn string_map(b: &mut Vec<u8>, m: &BTreeMap<String, String>) {
    map(b, |b| {
        for (k, v) in m {
            bytes32(b, k.as_bytes());
            bytes32(b, v.as_bytes());
        }
    });
}

/// Append a whole record: opcode, content length (u64), content.
fn record(b: &mut Vec<u8>, opcode: u8, content: impl FnOnce(&mut Vec<u8>)) {
    b.push(opcode);
    let at = b.len();
    u64le(b, 0);
    content(b);
    let len = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&len.to_le_bytes());
}

/// The file: written through, counted and CRC'd.
struct Out<W: Write> {
    w: W,
    pos: u64,
    crc: crc32fast::Hasher,
}

impl<W: Write> Out<W> {
    fn put(&mut self, b: &[u8]) -> io::Result<()> {
        self.w.write_all(b)?;
        self.crc.update(b);
        self.pos += b.len() as u64;
        Ok(())
    }
}

struct SchemaRec {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct ChannelRec {
    id: u16,
    schema_id: u16,
    topic: String,
    message_encoding: String,
}

struct ChunkIndexRec {
    start: u64,
    end: u64,
    offset: u64,
    length: u64,
    message_index_offsets: Vec<(u16, u64)>,
    message_index_length: u64,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// What a finished file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written {
    pub messages: u64,
    pub chunks: u32,
    pub bytes: u64,
}

/// The open chunk: its records (uncompressed), its message index entries (log time, offset
/// in `records`) by channel id, and its time range.
struct OpenChunk {
    records: Vec<u8>,
    index: Vec<Vec<(u64, u64)>>,
    times: Option<(u64, u64)>,
}

impl OpenChunk {
    /// An empty chunk with room for `chunk_size` bytes of records and the one that fills it.
    fn new(chunk_size: usize) -> Self {
        OpenChunk {
            records: Vec::with_capacity(chunk_size + 64 * 1024),
            index: Vec::new(),
            times: None,
        }
    }
}

fn failed_earlier() -> io::Error {
    io::Error::other("this MCAP writer failed earlier")
}

/// What the front hands the sealer, in file order.
enum Job {
    /// Records written as they are, outside chunks (schemas, channels).
    Raw(Vec<u8>),
    /// A Metadata record, indexed in the summary under its name.
    Metadata(Vec<u8>, String),
    /// A full chunk: compressed and written with its message indexes.
    Chunk(OpenChunk),
}

/// The back of the writer: compresses chunks and writes everything to the file, in the order
/// the jobs come; it keeps the chunk and metadata indexes (they need file offsets).
struct Sealer<W: Write> {
    out: Out<W>,
    scratch: Vec<u8>,
    zstd: zstd::bulk::Compressor<'static>,
    compressed: Vec<u8>,
    chunk_indexes: Vec<ChunkIndexRec>,
    metadata_indexes: Vec<(u64, u64, String)>,
}

impl<W: Write> Sealer<W> {
    /// Start the file: magic and Header (`library` names the writer).
    fn open(w: W, library: &str, level: i32) -> io::Result<Self> {
        let mut out = Out {
            w,
            pos: 0,
            crc: crc32fast::Hasher::new(),
        };
        let mut head = Vec::with_capacity(64);
        head.extend_from_slice(MAGIC);
        record(&mut head, op::HEADER, |b| {
            bytes32(b, b"");
            bytes32(b, library.as_bytes());
        });
        out.put(&head)?;
        Ok(Sealer {
            out,
            scratch: Vec::with_capacity(1024),
            zstd: zstd::bulk::Compressor::new(level)?,
            compressed: Vec::new(),
            chunk_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
        })
    }

    /// Do a job; a chunk's buffers come back emptied, for reuse.
    fn run(&mut self, job: Job) -> io::Result<Option<OpenChunk>> {
        match job {
            Job::Raw(b) => self.out.put(&b).map(|_| None),
            Job::Metadata(b, name) => {
                let offset = self.out.pos;
                self.out.put(&b)?;
                self.metadata_indexes.push((offset, b.len() as u64, name));
                Ok(None)
            }
            Job::Chunk(mut c) => {
                self.seal(&mut c)?;
                c.records.clear();
                c.times = None;
                Ok(Some(c))
            }
        }
    }

    /// Compress and write a chunk and its message indexes (emptying the index lists).
    fn seal(&mut self, c: &mut OpenChunk) -> io::Result<()> {
        let Some((start, end)) = c.times else {
            return Ok(());
        };
        let uncompressed_crc = crc32fast::hash(&c.records);
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(c.records.len()));
        self.zstd
            .compress_to_buffer(&c.records[..], &mut self.compressed)?;
        let offset = self.out.pos;
        // The chunk record's content up to its records, then the compressed records.
        let head = 8 + 8 + 8 + 4 + 4 + 4 + 8;
        let b = &mut self.scratch;
        b.clear();
        b.push(op::CHUNK);
        u64le(b, head + self.compressed.len() as u64);
        u64le(b, start);
        u64le(b, end);
        u64le(b, c.records.len() as u64);
        u32le(b, uncompressed_crc);
        bytes32(b, COMPRESSION);
        u64le(b, self.compressed.len() as u64);
        self.out.put(&self.scratch)?;
        self.out.put(&self.compressed)?;
        let length = self.out.pos - offset;
        let index_start = self.out.pos;
        let mut message_index_offsets = Vec::new();
        self.scratch.clear();
        for (id, entries) in c.index.iter_mut().enumerate() {
            if entries.is_empty() {
                continue;
            }
            message_index_offsets.push((id as u16, self.out.pos + self.scratch.len() as u64));
            record(&mut self.scratch, op::MESSAGE_INDEX, |b| {
                u16le(b, id as u16);
                u32le(b, (entries.len() * 16) as u32);
                for (t, o) in entries.iter() {
                    u64le(b, *t);
                    u64le(b, *o);
                }
            });
            entries.clear();
        }
        let message_index_length = self.scratch.len() as u64;
        self.out.put(&self.scratch)?;
        debug_assert_eq!(self.out.pos - index_start, message_index_length);
        self.chunk_indexes.push(ChunkIndexRec {
            start,
            end,
            offset,
            length,
            message_index_offsets,
            message_index_length,
            compressed_size: self.compressed.len() as u64,
            uncompressed_size: c.records.len() as u64,
        });
        Ok(())
    }
}

/// Where sealing happens.
enum Back<W: Write> {
    /// On the writer's own thread, in the call that fills a chunk.
    Here(Sealer<W>),
    /// On a thread of its own (`McapWriter::with_sealer_thread`), fed through a short queue;
    /// emptied chunks come back on `spare`.
    Thread {
        jobs: mpsc::SyncSender<Job>,
        spare: mpsc::Receiver<OpenChunk>,
        handle: JoinHandle<io::Result<Sealer<W>>>,
    },
    /// The sealer failed (its error was returned) or was taken by `finish`.
    Gone,
}

/// A summary group: its opcode and what appends its records.
type SummaryGroup<'a> = (u8, &'a dyn Fn(&mut Vec<u8>));

/// Chunks the sealer thread may have queued before the writer waits for it.
const QUEUED_CHUNKS: usize = 4;

/// Writes one MCAP file.
///
/// The front (this struct: schemas, channels, the open chunk, statistics) frames messages
/// into the open chunk; a full chunk goes to the sealer, which compresses and writes it,
/// either in the same call or, with [`McapWriter::with_sealer_thread`], on its own thread so
/// that the caller only frames.
pub struct McapWriter<W: Write> {
    back: Back<W>,
    chunk: OpenChunk,
    /// An emptied chunk to fill next (sealing in the same thread).
    spare: Option<OpenChunk>,
    chunk_size: usize,
    schemas: Vec<SchemaRec>,
    channels: Vec<ChannelRec>,
    channel_counts: Vec<u64>,
    messages: u64,
    times: Option<(u64, u64)>,
}

impl<W: Write> McapWriter<W> {
    /// Start a file: magic and Header (`library` names the writer). Chunks are closed once
    /// their records reach `chunk_size` bytes and compressed with zstd at `level`, in the
    /// call that fills them.
    pub fn new(w: W, library: &str, chunk_size: usize, level: i32) -> io::Result<Self> {
        let sealer = Sealer::open(w, library, level)?;
        Ok(McapWriter::with_back(Back::Here(sealer), chunk_size))
    }

    fn with_back(back: Back<W>, chunk_size: usize) -> Self {
        McapWriter {
            back,
            chunk: OpenChunk::new(chunk_size),
            spare: None,
            chunk_size,
            schemas: Vec::new(),
            channels: Vec::new(),
            channel_counts: Vec::new(),
            messages: 0,
            times: None,
        }
    }

    /// Add a schema (ids from 1; 0 means "no schema" in MCAP).
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> io::Result<u16> {
        self.flush_chunk()?;
        let s = SchemaRec {
            id: self.schemas.len() as u16 + 1,
            name: name.into(),
            encoding: encoding.into(),
            data: data.to_vec(),
        };
        let mut b = Vec::new();
        write_schema(&mut b, &s);
        self.submit(Job::Raw(b))?;
        self.schemas.push(s);
        Ok(self.schemas.len() as u16)
    }

    /// Add a channel (ids from 0) without channel metadata.
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> io::Result<u16> {
        self.flush_chunk()?;
        let c = ChannelRec {
            id: self.channels.len() as u16,
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
        };
        let mut b = Vec::new();
        write_channel(&mut b, &c);
        self.submit(Job::Raw(b))?;
        self.channels.push(c);
        self.chunk.index.push(Vec::new());
        self.channel_counts.push(0);
        Ok(self.channels.len() as u16 - 1)
    }

    /// Write a Metadata record (outside chunks; indexed in the summary).
    pub fn write_metadata(&mut self, name: &str, m: &BTreeMap<String, String>) -> io::Result<()> {
        self.flush_chunk()?;
        let mut b = Vec::new();
        record(&mut b, op::METADATA, |b| {
            bytes32(b, name.as_bytes());
            string_map(b, m);
        });
        self.submit(Job::Metadata(b, name.into()))
    }

    /// Write a message on `channel` (an id [`McapWriter::add_channel`] returned).
    pub fn write_message(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> io::Result<()> {
        let Some(index) = self.chunk.index.get_mut(channel as usize) else {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("MCAP channel {channel} was never added"),
            ));
        };
        let b = &mut self.chunk.records;
        index.push((log_time, b.len() as u64));
        b.push(op::MESSAGE);
        u64le(b, 2 + 4 + 8 + 8 + data.len() as u64);
        u16le(b, channel);
        u32le(b, sequence);
        u64le(b, log_time);
        u64le(b, publish_time);
        b.extend_from_slice(data);
        let widen = |t: Option<(u64, u64)>| match t {
            None => Some((log_time, log_time)),
            Some((s, e)) => Some((s.min(log_time), e.max(log_time))),
        };
        self.chunk.times = widen(self.chunk.times);
        self.times = widen(self.times);
        self.channel_counts[channel as usize] += 1;
        self.messages += 1;
        if self.chunk.records.len() >= self.chunk_size {
            self.flush_chunk()?;
        }
        Ok(())
    }

    /// Hand the open chunk (if any) to the sealer, which compresses and writes it and its
    /// message indexes.
    pub fn flush_chunk(&mut self) -> io::Result<()> {
        if self.chunk.times.is_none() {
            return Ok(());
        }
        let recycled = match &self.back {
            Back::Thread { spare, .. } => spare.try_recv().ok(),
            _ => self.spare.take(),
        };
        let mut next = recycled.unwrap_or_else(|| OpenChunk::new(self.chunk_size));
        next.index.resize_with(self.channels.len(), Vec::new);
        let full = std::mem::replace(&mut self.chunk, next);
        self.submit(Job::Chunk(full))
    }

    fn submit(&mut self, job: Job) -> io::Result<()> {
        match &mut self.back {
            Back::Here(s) => {
                if let Some(c) = s.run(job)? {
                    self.spare = Some(c);
                }
                Ok(())
            }
            Back::Thread { jobs, .. } => match jobs.send(job) {
                Ok(()) => Ok(()),
                // The sealer thread stopped: it failed, and says why.
                Err(_) => Err(self.take_sealer().err().unwrap_or_else(|| {
                    io::Error::other("the MCAP sealer thread stopped without an error")
                })),
            },
            Back::Gone => Err(failed_earlier()),
        }
    }

    /// The sealer, after every job given to it has been done (the thread joined).
    fn take_sealer(&mut self) -> io::Result<Sealer<W>> {
        match std::mem::replace(&mut self.back, Back::Gone) {
            Back::Here(s) => Ok(s),
            Back::Thread { jobs, handle, .. } => {
                drop(jobs);
                match handle.join() {
                    Ok(r) => r,
                    Err(_) => Err(io::Error::other("the MCAP sealer thread panicked")),
                }
            }
            Back::Gone => Err(failed_earlier()),
        }
    }

    /// Write the last chunk, Data End, the summary section, the Footer and the closing magic;
    /// returns the output (flushed) and what the file holds.
    pub fn finish(mut self) -> io::Result<(W, Written)> {
        self.flush_chunk()?;
        let Sealer {
            mut out,
            chunk_indexes,
            metadata_indexes,
            ..
        } = self.take_sealer()?;
        let mut b = Vec::with_capacity(4096);
        let data_crc = out.crc.clone().finalize();
        record(&mut b, op::DATA_END, |b| u32le(b, data_crc));
        out.put(&b)?;
        // The summary CRC covers the summary section up to the footer's CRC field.
        out.crc = crc32fast::Hasher::new();
        let summary_start = out.pos;
        let me = &self;
        let groups: [SummaryGroup<'_>; 5] = [
            (op::SCHEMA, &|b| {
                for s in &me.schemas {
                    write_schema(b, s);
                }
            }),
            (op::CHANNEL, &|b| {
                for c in &me.channels {
                    write_channel(b, c);
                }
            }),
            (op::STATISTICS, &|b| {
                let (start, end) = me.times.unwrap_or((0, 0));
                record(b, op::STATISTICS, |b| {
                    u64le(b, me.messages);
                    u16le(b, me.schemas.len() as u16);
                    u32le(b, me.channels.len() as u32);
                    u32le(b, 0); // attachments
                    u32le(b, metadata_indexes.len() as u32);
                    u32le(b, chunk_indexes.len() as u32);
                    u64le(b, start);
                    u64le(b, end);
                    map(b, |b| {
                        for (id, n) in me.channel_counts.iter().enumerate() {
                            if *n > 0 {
                                u16le(b, id as u16);
                                u64le(b, *n);
                            }
                        }
                    });
                });
            }),
            (op::CHUNK_INDEX, &|b| {
                for c in &chunk_indexes {
                    record(b, op::CHUNK_INDEX, |b| {
                        u64le(b, c.start);
                        u64le(b, c.end);
                        u64le(b, c.offset);
                        u64le(b, c.length);
                        map(b, |b| {
                            for (id, o) in &c.message_index_offsets {
                                u16le(b, *id);
                                u64le(b, *o);
                            }
                        });
                        u64le(b, c.message_index_length);
                        bytes32(b, COMPRESSION);
                        u64le(b, c.compressed_size);
                        u64le(b, c.uncompressed_size);
                    });
                }
            }),
            (op::METADATA_INDEX, &|b| {
                for (offset, length, name) in &metadata_indexes {
                    record(b, op::METADATA_INDEX, |b| {
                        u64le(b, *offset);
                        u64le(b, *length);
                        bytes32(b, name.as_bytes());
                    });
                }
            }),
        ];
        let mut offsets: Vec<(u8, u64, u64)> = Vec::new();
        for (opcode, body) in groups {
            b.clear();
            body(&mut b);
            if !b.is_empty() {
                offsets.push((opcode, out.pos, b.len() as u64));
                out.put(&b)?;
            }
        }
        let summary_offset_start = out.pos;
        b.clear();
        for (opcode, start, length) in &offsets {
            record(&mut b, op::SUMMARY_OFFSET, |b| {
                b.push(*opcode);
                u64le(b, *start);
                u64le(b, *length);
            });
        }
        b.push(op::FOOTER);
        u64le(&mut b, 8 + 8 + 4);
        u64le(&mut b, summary_start);
        u64le(&mut b, summary_offset_start);
        out.put(&b)?;
        let summary_crc = out.crc.clone().finalize();
        out.put(&summary_crc.to_le_bytes())?;
        out.put(MAGIC)?;
        out.w.flush()?;
        let written = Written {
            messages: self.messages,
            chunks: chunk_indexes.len() as u32,
            bytes: out.pos,
        };
        Ok((out.w, written))
    }
}

impl<W: Write + Send + 'static> McapWriter<W> {
    /// As [`McapWriter::new`], but full chunks are compressed and written on a thread of
    /// its own (named `thread_name`), so `write_message` only frames the message; the caller
    /// waits only when that thread is `QUEUED_CHUNKS` chunks behind. A write error there
    /// comes back from the next call after it (or from `finish`).
    pub fn with_sealer_thread(
        w: W,
        library: &str,
        chunk_size: usize,
        level: i32,
        thread_name: &str,
    ) -> io::Result<Self> {
        let mut sealer = Sealer::open(w, library, level)?;
        let (jobs, rx) = mpsc::sync_channel::<Job>(QUEUED_CHUNKS);
        let (back, spare) = mpsc::channel::<OpenChunk>();
        let handle = std::thread::Builder::new()
            .name(thread_name.into())
            .spawn(move || {
                for job in rx {
                    if let Some(c) = sealer.run(job)? {
                        // The writer may be gone already: then the buffers are dropped.
                        let _ = back.send(c);
                    }
                }
                Ok(sealer)
            })?;
        let back = Back::Thread {
            jobs,
            spare,
            handle,
        };
        Ok(McapWriter::with_back(back, chunk_size))
    }
}

fn write_schema(b: &mut Vec<u8>, s: &SchemaRec) {
    record(b, op::SCHEMA, |b| {
        u16le(b, s.id);
        bytes32(b, s.name.as_bytes());
        bytes32(b, s.encoding.as_bytes());
        bytes32(b, &s.data);
    });
}

fn write_channel(b: &mut Vec<u8>, c: &ChannelRec) {
    record(b, op::CHANNEL, |b| {
        u16le(b, c.id);
        u16le(b, c.schema_id);
        bytes32(b, c.topic.as_bytes());
        bytes32(b, c.message_encoding.as_bytes());
        map(b, |_| {});
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file with two channels over several chunks, read back with the `mcap` crate's
    /// indexed and streaming readers and its summary, CRCs checked.
    #[test]
    fn the_mcap_crate_reads_back_every_message_and_the_summary() {
        let mut w = McapWriter::new(Vec::new(), "test", 4096, 1).unwrap();
        let s = w.add_schema("t.A", "jsonschema", b"{}").unwrap();
        let a = w.add_channel(s, "/a", "json").unwrap();
        let b = w.add_channel(s, "/b", "json").unwrap();
        let mut meta = BTreeMap::new();
        meta.insert("seed".to_string(), "7".to_string());
        w.write_metadata("run", &meta).unwrap();
        let mut sent = Vec::new();
        for i in 0..500u64 {
            let ch = if i % 3 == 0 { b } else { a };
            let data = format!(
                "{{\"i\":{i},\"pad\":\"{}\"}}",
                "x".repeat((i % 40) as usize)
            );
            w.write_message(ch, i as u32, i * 1000, i * 1000 + 1, data.as_bytes())
                .unwrap();
            sent.push((ch, i * 1000, data));
        }
        assert!(w.write_message(9, 0, 0, 0, b"").is_err(), "unknown channel");
        let (bytes, written) = w.finish().unwrap();
        assert_eq!(written.messages, 500);
        assert!(written.chunks > 3, "{written:?}");
        assert_eq!(written.bytes, bytes.len() as u64);

        let got: Vec<_> = stream_records(&bytes)
            .into_iter()
            .filter_map(|r| match r {
                mcap::records::Record::Message { header, data } => Some((
                    header.channel_id,
                    header.log_time,
                    String::from_utf8(data.to_vec()).unwrap(),
                )),
                _ => None,
            })
            .collect();
        assert_eq!(got, sent);

        let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
        let stats = summary.stats.as_ref().unwrap();
        assert_eq!(stats.message_count, 500);
        assert_eq!(stats.chunk_count, written.chunks);
        assert_eq!(
            (stats.message_start_time, stats.message_end_time),
            (0, 499_000)
        );
        assert_eq!(stats.channel_message_counts[&b], 167);
        assert_eq!(summary.channels.len(), 2);
        assert_eq!(summary.schemas[&s].name, "t.A");
        // The message indexes list every message of its chunk, by channel...
        let mut listed = Vec::new();
        for ci in &summary.chunk_indexes {
            assert_eq!(ci.compression, "zstd");
            let idx = summary.read_message_indexes(&bytes, ci).unwrap();
            assert!(!idx.is_empty());
            for (channel, entries) in &idx {
                listed.extend(entries.iter().map(|e| (channel.id, e.log_time)));
            }
        }
        // ...and the indexed reader, which opens the chunks they point to, finds them all.
        let mut indexed = Vec::new();
        let mut by_index = mcap::sans_io::IndexedReader::new(&summary).unwrap();
        by_index
            .add_decompressor(crate::zstd_chunks::ZstdChunks::default())
            .unwrap();
        while let Some(event) = by_index.next_event() {
            match event.unwrap() {
                mcap::sans_io::IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    let at = offset as usize;
                    by_index
                        .insert_chunk_record_data(offset, &bytes[at..at + length])
                        .unwrap();
                }
                mcap::sans_io::IndexedReadEvent::Message { header, .. } => {
                    indexed.push((header.channel_id, header.log_time))
                }
            }
        }
        assert_eq!(indexed.len(), 500);
        listed.sort();
        indexed.sort();
        assert_eq!(listed, indexed);
        let md = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
        assert_eq!(
            (md.name.as_str(), md.metadata["seed"].as_str()),
            ("run", "7")
        );

        // The streaming reader with every CRC checked sees the same records.
        let opts = mcap::sans_io::LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true);
        let messages = stream_records_with(&bytes, opts)
            .into_iter()
            .filter(|r| matches!(r, mcap::records::Record::Message { .. }))
            .count();
        assert_eq!(messages, 500);
    }

    /// Every record of the file, chunks opened, through the `mcap` crate's streaming reader
    /// with its default checks (chunk CRCs, magic at both ends).
    fn stream_records(bytes: &[u8]) -> Vec<mcap::records::Record<'static>> {
        stream_records_with(bytes, mcap::sans_io::LinearReaderOptions::default())
    }

    /// Every record of the file through the streaming reader with `opts`.
    fn stream_records_with(
        bytes: &[u8],
        opts: mcap::sans_io::LinearReaderOptions,
    ) -> Vec<mcap::records::Record<'static>> {
        use mcap::sans_io::LinearReadEvent;
        let mut r = crate::zstd_chunks::linear_reader(opts);
        let (mut fed, mut out) = (0, Vec::new());
        while let Some(e) = r.next_event() {
            match e.expect("valid file") {
                LinearReadEvent::ReadRequest(n) => {
                    let n = n.min(bytes.len() - fed);
                    r.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                    r.notify_read(n);
                    fed += n;
                }
                LinearReadEvent::Record { opcode, data } => {
                    out.push(mcap::parse_record(opcode, data).unwrap().into_owned())
                }
            }
        }
        out
    }

    /// Fill a writer the same way whichever thread seals.
    fn fill<W: Write>(w: &mut McapWriter<W>) -> io::Result<()> {
        let s = w.add_schema("t.A", "jsonschema", b"{}")?;
        let a = w.add_channel(s, "/a", "json")?;
        w.write_metadata("run", &BTreeMap::new())?;
        for i in 0..2000u64 {
            let data = format!(
                "{{\"i\":{i},\"pad\":\"{}\"}}",
                "y".repeat((i % 50) as usize)
            );
            w.write_message(a, i as u32, i, i, data.as_bytes())?;
        }
        Ok(())
    }

    #[test]
    fn a_sealer_thread_writes_the_same_bytes() {
        let mut here = McapWriter::new(Vec::new(), "test", 4096, 1).unwrap();
        fill(&mut here).unwrap();
        let (here, w1) = here.finish().unwrap();
        let mut there =
            McapWriter::with_sealer_thread(Vec::new(), "test", 4096, 1, "test-zstd").unwrap();
        fill(&mut there).unwrap();
        let (there, w2) = there.finish().unwrap();
        assert!(w1.chunks > QUEUED_CHUNKS as u32 * 2, "{w1:?}");
        assert_eq!(w1, w2);
        assert!(here == there, "the files differ");
    }

    /// Accepts `room` bytes, then fails every write.
    struct Full {
        room: usize,
    }

    impl Write for Full {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            if b.len() > self.room {
                return Err(io::Error::other("disk full"));
            }
            self.room -= b.len();
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_write_error_on_the_sealer_thread_comes_back() {
        let mut w =
            McapWriter::with_sealer_thread(Full { room: 5_000 }, "test", 4096, 1, "test-zstd")
                .unwrap();
        // The error surfaces from a later call or from finish, never as a panic.
        let err = match fill(&mut w) {
            Err(e) => e,
            Ok(()) => w.finish().err().expect("finish fails"),
        };
        assert!(err.to_string().contains("disk full"), "{err}");
    }

    #[test]
    fn an_empty_file_is_valid() {
        let w = McapWriter::new(Vec::new(), "test", 4096, 1).unwrap();
        let (bytes, written) = w.finish().unwrap();
        assert_eq!(written.messages, 0);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
        assert_eq!(summary.stats.unwrap().message_count, 0);
        let messages = stream_records(&bytes)
            .into_iter()
            .filter(|r| matches!(r, mcap::records::Record::Message { .. }))
            .count();
        assert_eq!(messages, 0);
    }
}
