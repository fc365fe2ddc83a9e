//! The recorder: the hunt hands it each tick by value, a writer thread (or, for a loop that
//! waits anyway, the caller in [`Recorder::pump`], with full chunks compressed and written on
//! a sealer thread) encodes them (protobuf for the per-tick channels, JSON for the rest),
//! chunks and compresses (zstd) them into MCAP, so the hunt's own thread only copies a few
//! hundred bytes per tick and never waits for the disk. Ticks travel in batches of flat arrays
//! that the writer hands back for reuse, so after the first batches a tick costs the hunt no
//! allocation.
//!
//! Invariants: the recording is streamed to `FILE.partial` and renamed to `FILE` only after
//! its footer is written and synced, so a file under the final name is always complete; a
//! process killed mid-hunt leaves `FILE.partial`, whose intact chunks [`super::read`] still
//! reads. The first records are the metadata (seed, full config, layout version) and the map,
//! so even a recording cut short after one chunk says what run it was. Message times are
//! simulated time (tick × tick_dt), so the same seed writes the same bytes.

use super::encode::{self, StartMessages, TickMessages};
use super::mcap_writer::McapWriter;
use super::messages::{
    DecisionMsg, EventKind, EventMsg, MapMsg, RobotStatesMsg, ScenarioMsg, SlotMsg, SummaryMsg,
    TargetMsg, TargetPointMsg, WorldTickMsg, target_points_of,
};
use super::schema::Channel;
use super::{FORMAT_VERSION, METADATA_NAME, RecordError};
use hfc_core::robot::RobotCommand;
use hfc_core::seeding::{Owner, owner_rng};
use hfc_core::world::{World, WorldTick, mapgen};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// How a recording is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordOptions {
    /// Also write Foxglove `foxglove.SceneUpdate` messages on `/scene` (one per tick).
    pub scene: bool,
    /// Target uncompressed chunk size, bytes: a kill loses at most the chunk being filled
    /// (inline: also full chunks the sealer thread had not written yet; it keeps up with a
    /// hunt, so normally none: `swarm bench-record`).
    pub chunk_size: u64,
    /// zstd level (1 fastest … 19 smallest; 0 the library default).
    pub compression_level: u32,
    /// Encode on the caller's thread, in [`Recorder::pump`], instead of on a writer thread,
    /// and compress and write full chunks on a sealer thread: for a loop that waits anyway
    /// (the world process waits for the robots every tick) and must not stall for a chunk.
    pub inline: bool,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            scene: true,
            chunk_size: 256 * 1024,
            compression_level: 1,
            inline: false,
        }
    }
}

/// What finishing a recording wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct RecordStats {
    /// Messages written.
    pub messages: u64,
    /// Ticks recorded.
    pub ticks: u64,
    /// Size of the finished file, bytes.
    pub bytes: u64,
}

/// One tick in a [`Batch`]: its slots and decisions are ranges of the batch's flat arrays.
#[derive(Clone, Copy)]
struct TickHead {
    tick: u64,
    iteration: u32,
    tick_in_iteration: u32,
    captured: bool,
    done: bool,
    leader: Option<usize>,
    target: glam::Vec2,
    slots: (usize, usize),
    decisions: (usize, usize),
    /// With several targets: every one's (a range of the batch's targets).
    targets: (usize, usize),
}

enum Item {
    Tick(TickHead),
    Event(EventMsg),
    Summary(Box<SummaryMsg>),
}

/// What the hunt hands the writer at once: items in order, and the ticks' slots and
/// decisions back to back. The writer returns emptied batches for reuse.
#[derive(Default)]
struct Batch {
    items: Vec<Item>,
    slots: Vec<SlotMsg>,
    decisions: Vec<DecisionMsg>,
    targets: Vec<TargetPointMsg>,
}

impl Batch {
    fn clear(&mut self) {
        self.items.clear();
        self.slots.clear();
        self.decisions.clear();
        self.targets.clear();
    }

    /// Append a tick; `head`'s ranges and leader (the first decision with the leader role)
    /// are filled in here.
    fn push_tick(
        &mut self,
        head: TickHead,
        slots: impl IntoIterator<Item = SlotMsg>,
        decisions: impl IntoIterator<Item = DecisionMsg>,
        targets: impl IntoIterator<Item = TargetPointMsg>,
    ) {
        let (s, d, t) = (self.slots.len(), self.decisions.len(), self.targets.len());
        self.slots.extend(slots);
        self.decisions.extend(decisions);
        self.targets.extend(targets);
        let leader = encode::leader_of(&self.decisions[d..]);
        self.items.push(Item::Tick(TickHead {
            leader,
            slots: (s, self.slots.len() - s),
            decisions: (d, self.decisions.len() - d),
            targets: (t, self.targets.len() - t),
            ..head
        }));
    }
}

/// Items per batch handed to the writer thread (about 60 ticks).
const BATCH: usize = 64;

/// Where a recorder's batches are written.
enum Output {
    Thread {
        tx: Option<mpsc::Sender<Batch>>,
        /// Batches the writer has emptied, for reuse.
        spare: mpsc::Receiver<Batch>,
        handle: Option<JoinHandle<Result<(u64, u64), RecordError>>>,
    },
    /// Written on the caller's thread ([`RecordOptions::inline`]); None once closed or failed.
    Inline {
        sink: Option<Box<TickSink>>,
        /// The first error, returned by `finish`.
        error: Option<RecordError>,
    },
}

/// The path a recording is streamed to until it is complete.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// The MCAP metadata record of a run: `seed`, `config` (TOML), `layout_version`,
/// `format_version`, `hfc_swarm_version`, and the run's names for people.
pub fn metadata_of(world: &World) -> Result<BTreeMap<String, String>, RecordError> {
    let cfg = world.config();
    let toml = toml::to_string(cfg).map_err(|e| RecordError::Encode(e.to_string()))?;
    let mut m = BTreeMap::new();
    m.insert("seed".into(), world.seed().to_string());
    m.insert("config".into(), toml);
    m.insert(
        "layout_version".into(),
        shm_layout::LAYOUT_VERSION.to_string(),
    );
    m.insert("format_version".into(), FORMAT_VERSION.to_string());
    m.insert(
        "hfc_swarm_version".into(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    m.insert("hunters".into(), cfg.hunters.to_string());
    m.insert("strategy".into(), cfg.strategy.name().into());
    m.insert("planner".into(), cfg.planner.name().into());
    m.insert("scenario".into(), cfg.scenario.name().into());
    Ok(m)
}

/// The map message of a world.
pub fn map_of(world: &World) -> MapMsg {
    let cfg = world.config();
    MapMsg {
        width: world.map().width,
        height: world.map().height,
        robot_radius: cfg.world.robot_radius,
        target_radius: cfg.target.radius,
        capture_radius: cfg.capture.radius,
        obstacles: world.map().obstacles.clone(),
    }
}

/// The start positions of a world's run (re-derived from the seed: the world itself has
/// already moved the target once when it is built).
pub fn scenario_of(world: &World) -> Result<ScenarioMsg, RecordError> {
    let seed = world.seed();
    let layout = mapgen::build_layout(
        world.config(),
        &mut owner_rng(seed, Owner::Map),
        &mut owner_rng(seed, Owner::Scenario),
    )
    .map_err(|e| RecordError::Encode(format!("cannot re-derive the start positions: {e}")))?;
    Ok(ScenarioMsg {
        hunters: layout.hunters,
        target: layout.target,
    })
}

/// With several targets: bit k set for each captured target k (0 for a single target, whose
/// capture is recorded when the hunt ends).
fn captured_mask(world: &World) -> u32 {
    let points = world.target_points();
    if points.len() < 2 {
        return 0;
    }
    points
        .enumerate()
        .filter(|(_, (_, c))| c.is_some())
        .fold(0, |m, (k, _)| m | (1 << k))
}

/// The robots' decisions of a tick of the in-process loop.
pub fn decisions_of<'a>(
    tick: &'a WorldTick,
    commands: &'a [RobotCommand],
) -> impl Iterator<Item = DecisionMsg> + 'a {
    commands.iter().enumerate().map(|(id, c)| DecisionMsg {
        id,
        generation: tick.slots.get(id).map_or(0, |s| s.generation),
        role: c.role,
        dp: Some(c.dp),
        velocity: c.velocity,
    })
}

/// Run the calling thread at nice +10: when the cores are busy the writer yields to the hunt
/// and catches up later (its queue is unbounded), instead of taking the hunt's time slices.
fn lower_priority() {
    // SAFETY: gettid and setpriority on the calling thread only; failure leaves it as it was.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, 10);
    }
}

/// Where the recording's first records come from.
enum HeaderSource {
    /// A copy of the world at the start (the writer thread derives everything from it).
    World { world: Box<World> },
    Parts {
        metadata: BTreeMap<String, String>,
        map: MapMsg,
        scenario: ScenarioMsg,
    },
}

impl HeaderSource {
    fn build(self) -> Result<(BTreeMap<String, String>, MapMsg, ScenarioMsg), RecordError> {
        match self {
            HeaderSource::World { world } => {
                Ok((metadata_of(&world)?, map_of(&world), scenario_of(&world)?))
            }
            HeaderSource::Parts {
                metadata,
                map,
                scenario,
            } => Ok((metadata, map, scenario)),
        }
    }
}

/// A recording being written.
pub struct Recorder {
    /// Where batches go: a writer thread, or the sink itself.
    out: Output,
    /// Items not handed to the writer yet: sent in batches, so the writer thread is woken
    /// once per batch rather than once per tick.
    batch: Batch,
    path: PathBuf,
    partial: PathBuf,
    ticks: u64,
    /// With several targets: bit k set once target k's capture event was recorded (set
    /// from the world at the start, so a resumed recording does not repeat one).
    captures_recorded: u32,
}

impl Recorder {
    /// Start recording `world` (just built, or restored) to `path`. Only the file is opened
    /// here; the run's description (config text, start positions re-derived from the seed,
    /// schemas) is built on the writer thread, off the hunt.
    pub fn create(
        path: &Path,
        world: &World,
        opts: RecordOptions,
    ) -> Result<Recorder, RecordError> {
        let source = HeaderSource::World {
            world: Box::new(world.clone()),
        };
        let mut rec = Recorder::spawn(path, source, world.config().world.tick_dt, opts)?;
        rec.captures_recorded = captured_mask(world);
        Ok(rec)
    }

    /// Continue the recording at `path` for a world restored from its snapshot: the
    /// intact part of the previous incarnation's `FILE.partial` (ticks before the world's
    /// current tick) is copied into a fresh file, a `world-restarted` event is added, and
    /// recording goes on. Without a previous file this is [`Recorder::create`].
    pub fn resume(
        path: &Path,
        world: &World,
        generation: u32,
        opts: RecordOptions,
    ) -> Result<Recorder, RecordError> {
        let partial = partial_path(path);
        let old = if partial.exists() {
            super::read(&partial).ok()
        } else {
            None
        };
        let mut rec = Recorder::create(path, world, opts)?;
        let now = world.observe();
        if let Some(old) = old {
            let keep = |t: u64| t < now.tick;
            let (mut e, mut s) = (0, 0);
            for f in old.frames.iter().filter(|f| keep(f.world.tick)) {
                while s < old.summaries.len() && old.summaries[s].tick <= f.world.tick {
                    rec.send(Item::Summary(Box::new(old.summaries[s].clone())));
                    s += 1;
                }
                while e < old.events.len() && old.events[e].tick <= f.world.tick {
                    rec.send(Item::Event(old.events[e].clone()));
                    e += 1;
                }
                if let (Some(robots), Some(target)) = (&f.robots, &f.target) {
                    rec.copy_tick(&f.world, robots, target);
                }
            }
        }
        rec.event(EventMsg {
            tick: now.tick,
            iteration: now.iteration,
            kind: EventKind::WorldRestarted,
            robot: None,
            generation: Some(generation),
            detail: format!("resumed from the snapshot at tick {}", now.tick),
        });
        Ok(rec)
    }

    /// Start a recording from its parts (tools and tests; [`Recorder::create`] for a hunt).
    pub fn create_with(
        path: &Path,
        metadata: BTreeMap<String, String>,
        map: MapMsg,
        scenario: ScenarioMsg,
        tick_dt: f32,
        opts: RecordOptions,
    ) -> Result<Recorder, RecordError> {
        let source = HeaderSource::Parts {
            metadata,
            map,
            scenario,
        };
        Recorder::spawn(path, source, tick_dt, opts)
    }

    fn spawn(
        path: &Path,
        source: HeaderSource,
        tick_dt: f32,
        opts: RecordOptions,
    ) -> Result<Recorder, RecordError> {
        let partial = partial_path(path);
        let file = File::create(&partial).map_err(|e| RecordError::io(&partial, e))?;
        let tick_ns = encode::ns_per_tick(tick_dt);
        let open = move |at: &Path| -> Result<TickSink, RecordError> {
            let (metadata, map, scenario) = source.build()?;
            let mut sink = McapSink::open(BufWriter::new(file), &opts, at)?;
            let start = StartMessages { map, scenario };
            sink.start(&metadata, &start)?;
            Ok(TickSink::new(sink, start.map, tick_ns))
        };
        let out = if opts.inline {
            match open(&partial) {
                Ok(sink) => Output::Inline {
                    sink: Some(Box::new(sink)),
                    error: None,
                },
                Err(e) => return Err(e),
            }
        } else {
            let (tx, rx) = mpsc::channel::<Batch>();
            let (back, spare) = mpsc::channel::<Batch>();
            let at = partial.clone();
            let handle = std::thread::Builder::new()
                .name("recorder".into())
                .spawn(move || {
                    lower_priority();
                    let mut sink = open(&at)?;
                    for mut batch in rx {
                        sink.write(&mut batch)?;
                        // The hunt may have stopped taking batches back: then drop it.
                        let _ = back.send(batch);
                    }
                    sink.close()
                })
                .map_err(|e| RecordError::io(path, e))?;
            Output::Thread {
                tx: Some(tx),
                spare,
                handle: Some(handle),
            }
        };
        Ok(Recorder {
            out,
            batch: Batch::default(),
            path: path.to_path_buf(),
            partial,
            ticks: 0,
            captures_recorded: 0,
        })
    }

    /// The file the recording ends up in.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn send(&mut self, item: Item) {
        self.batch.items.push(item);
        self.after_push();
    }

    fn after_push(&mut self) {
        if self.batch.items.len() >= BATCH {
            self.flush_batch();
        }
    }

    fn flush_batch(&mut self) {
        match &mut self.out {
            Output::Thread { tx, spare, .. } => {
                if self.batch.items.is_empty() {
                    return;
                }
                let mut next = spare.try_recv().unwrap_or_default();
                next.clear();
                let full = std::mem::replace(&mut self.batch, next);
                // A writer that failed has dropped its receiver; the error comes back from
                // finish().
                if let Some(tx) = tx {
                    let _ = tx.send(full);
                }
            }
            // Inline recorders write in pump() (and when closing).
            Output::Inline { .. } => {}
        }
    }

    /// Write what was recorded since the last call, on this thread (inline recorders; a
    /// no-op with a writer thread). A write error stops the recording and is returned by
    /// [`Recorder::finish`]; the hunt goes on.
    pub fn pump(&mut self) {
        if let Output::Inline { sink, error } = &mut self.out
            && let Some(s) = sink
            && !self.batch.items.is_empty()
        {
            let r = s.write(&mut self.batch);
            self.batch.clear();
            if let Err(e) = r {
                *sink = None;
                error.get_or_insert(e);
            }
        }
    }

    /// Record tick `tick` of `world` (as the robots saw it) with the robots' decisions for it.
    /// At an iteration's first tick the summary so far is recorded too.
    pub fn tick(
        &mut self,
        world: &World,
        tick: &WorldTick,
        decisions: impl IntoIterator<Item = DecisionMsg>,
    ) {
        if tick.tick_in_iteration == 0 || self.ticks == 0 {
            self.send(Item::Summary(Box::new(SummaryMsg {
                tick: tick.tick,
                is_final: false,
                summary: world.summary(),
            })));
        }
        if self.ticks == 0 {
            self.event(EventMsg {
                tick: tick.tick,
                iteration: tick.iteration,
                kind: EventKind::HuntStarted,
                robot: None,
                generation: None,
                detail: format!("seed {}", world.seed()),
            });
        }
        // Several targets: each capture is an event at the first tick that shows it.
        if captured_mask(world) != self.captures_recorded {
            for (k, (p, capture)) in world.target_points().enumerate() {
                if let Some(i) = capture
                    && self.captures_recorded & (1 << k) == 0
                {
                    self.captures_recorded |= 1 << k;
                    self.event(EventMsg {
                        tick: tick.tick,
                        iteration: i,
                        kind: EventKind::Capture,
                        robot: None,
                        generation: None,
                        detail: format!(
                            "target T{} (index {k}) captured at iteration {i} at ({:.4}, {:.4})",
                            k + 1,
                            p.x,
                            p.y
                        ),
                    });
                }
            }
        }
        self.ticks += 1;
        let head = TickHead {
            tick: tick.tick,
            iteration: tick.iteration,
            tick_in_iteration: tick.tick_in_iteration,
            captured: tick.captured,
            done: tick.done,
            leader: None,
            target: world.target_position(),
            slots: (0, 0),
            decisions: (0, 0),
            targets: (0, 0),
        };
        let slots = tick.slots.iter().map(SlotMsg::from);
        self.batch
            .push_tick(head, slots, decisions, target_points_of(world));
        self.after_push();
    }

    /// Record a tick read back from a recording, as it was.
    fn copy_tick(&mut self, world: &WorldTickMsg, robots: &RobotStatesMsg, target: &TargetMsg) {
        let head = TickHead {
            tick: world.tick,
            iteration: world.iteration,
            tick_in_iteration: world.tick_in_iteration,
            captured: world.captured,
            done: world.done,
            leader: None,
            target: target.position,
            slots: (0, 0),
            decisions: (0, 0),
            targets: (0, 0),
        };
        self.batch.push_tick(
            head,
            world.slots.iter().copied(),
            robots.robots.iter().copied(),
            target.targets.iter().copied(),
        );
        self.ticks += 1;
        self.after_push();
    }

    /// Record an event.
    pub fn event(&mut self, event: EventMsg) {
        self.send(Item::Event(event));
    }

    /// Record the final tick, the capture and end events and the final summary; close the
    /// file and move it to its final name. Returns what was written.
    pub fn finish(mut self, world: &World) -> Result<RecordStats, RecordError> {
        let last = world.observe();
        self.tick(world, &last, std::iter::empty());
        let s = world.summary();
        // (Several targets: each capture was recorded as it happened.)
        if let (Some(i), Some(p), true) = (
            s.capture_iteration,
            s.capture_position,
            s.captures.is_empty(),
        ) {
            self.event(EventMsg {
                tick: last.tick,
                iteration: i,
                kind: EventKind::Capture,
                robot: None,
                generation: None,
                detail: format!("captured at iteration {i} at ({:.4}, {:.4})", p[0], p[1]),
            });
        }
        if world.is_done() {
            self.event(EventMsg {
                tick: last.tick,
                iteration: last.iteration,
                kind: EventKind::HuntEnded,
                robot: None,
                generation: None,
                detail: if s.captured {
                    "captured".into()
                } else {
                    "iteration limit".into()
                },
            });
        }
        self.send(Item::Summary(Box::new(SummaryMsg {
            tick: last.tick,
            is_final: world.is_done(),
            summary: s,
        })));
        let (messages, _) = self.close()?;
        let bytes = std::fs::metadata(&self.path)
            .map(|m| m.len())
            .unwrap_or_default();
        Ok(RecordStats {
            messages,
            ticks: self.ticks,
            bytes,
        })
    }

    /// Hand over or write what is left and end the file (the caller renames it).
    fn end(&mut self) -> Result<(u64, u64), RecordError> {
        self.flush_batch();
        self.pump();
        let closed = || RecordError::Encode("the recording was already closed".into());
        match &mut self.out {
            Output::Thread { tx, handle, .. } => {
                tx.take();
                match handle.take() {
                    Some(h) => h.join().unwrap_or_else(|_| {
                        Err(RecordError::Encode("the writer thread panicked".into()))
                    }),
                    None => Err(closed()),
                }
            }
            Output::Inline { sink, error } => match (error.take(), sink.take()) {
                (Some(e), _) => Err(e),
                (None, Some(s)) => s.close(),
                (None, None) => Err(closed()),
            },
        }
    }

    fn close(&mut self) -> Result<(u64, u64), RecordError> {
        let res = self.end()?;
        std::fs::rename(&self.partial, &self.path).map_err(|e| RecordError::io(&self.path, e))?;
        let dir = self
            .path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if let Ok(d) = File::open(dir) {
            // Make the rename durable where the file system supports it.
            let _ = d.sync_all();
        }
        Ok(res)
    }
}

/// Write `rec` again to `path` with `metadata` instead of its own (tools and tests: e.g. a
/// recording whose config was edited). Every tick, event and summary is copied as read.
pub fn rewrite(
    rec: &super::Recording,
    metadata: BTreeMap<String, String>,
    path: &Path,
    opts: RecordOptions,
) -> Result<RecordStats, RecordError> {
    let missing = |what: &str| RecordError::BadMetadata {
        path: path.to_path_buf(),
        reason: format!("the source recording has no {what}"),
    };
    let map = rec.map.clone().ok_or_else(|| missing("map"))?;
    let scenario = rec.scenario.clone().ok_or_else(|| missing("scenario"))?;
    let mut w = Recorder::create_with(
        path,
        metadata,
        map,
        scenario,
        rec.config.world.tick_dt,
        opts,
    )?;
    let (mut e, mut s) = (0, 0);
    for f in &rec.frames {
        while s < rec.summaries.len() && rec.summaries[s].tick <= f.world.tick {
            w.send(Item::Summary(Box::new(rec.summaries[s].clone())));
            s += 1;
        }
        while e < rec.events.len() && rec.events[e].tick < f.world.tick {
            w.send(Item::Event(rec.events[e].clone()));
            e += 1;
        }
        if let (Some(robots), Some(target)) = (&f.robots, &f.target) {
            w.copy_tick(&f.world, robots, target);
        }
    }
    for ev in &rec.events[e..] {
        w.send(Item::Event(ev.clone()));
    }
    for sm in &rec.summaries[s..] {
        w.send(Item::Summary(Box::new(sm.clone())));
    }
    let (messages, _) = w.close()?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or_default();
    Ok(RecordStats {
        messages,
        ticks: w.ticks,
        bytes,
    })
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Not finished (an error path): end the file; it stays `.partial`.
        let _ = self.end();
    }
}

/// The MCAP side: channel ids and the writer.
struct McapSink {
    w: McapWriter<BufWriter<File>>,
    /// MCAP channel id per [`Channel`] (by its index in [`Channel::ALL`]); None if not written.
    ids: [Option<u16>; Channel::ALL.len()],
    /// The encoding of the message being written (reused: no allocation per message).
    buf: Vec<u8>,
    seq: u32,
    path: PathBuf,
}

impl McapSink {
    fn open(
        inner: BufWriter<File>,
        opts: &RecordOptions,
        path: &Path,
    ) -> Result<Self, RecordError> {
        let library = format!("hfc-swarm {}", env!("CARGO_PKG_VERSION"));
        let io = |e| RecordError::io(path, e);
        let level = opts.compression_level as i32;
        let chunk = opts.chunk_size as usize;
        // Inline (the caller's thread frames each tick): a full chunk's compression and write
        // (every few hundred ticks; `swarm bench-record`) go to a thread of their own, so they
        // never stall the caller's loop.
        let mut w = if opts.inline {
            McapWriter::with_sealer_thread(inner, &library, chunk, level, "recorder-zstd")
        } else {
            McapWriter::new(inner, &library, chunk, level)
        }
        .map_err(io)?;
        let mut ids = [None; Channel::ALL.len()];
        for c in Channel::ALL {
            if c == Channel::Scene && !opts.scene {
                continue;
            }
            let e = c.encoding();
            let sid = w
                .add_schema(c.schema_name(), e.schema_encoding(), &c.schema_data())
                .map_err(io)?;
            let cid = w
                .add_channel(sid, c.topic(), e.message_encoding())
                .map_err(io)?;
            ids[c as usize] = Some(cid);
        }
        Ok(McapSink {
            w,
            ids,
            buf: Vec::with_capacity(4096),
            seq: 0,
            path: path.to_path_buf(),
        })
    }

    fn start(
        &mut self,
        metadata: &BTreeMap<String, String>,
        start: &StartMessages,
    ) -> Result<(), RecordError> {
        self.w
            .write_metadata(METADATA_NAME, metadata)
            .map_err(|e| RecordError::io(&self.path, e))?;
        for c in encode::START_CHANNELS {
            self.put_with(c, 0, |buf| encode::start(c, start, buf).map(|_| ()))?;
        }
        Ok(())
    }

    /// Write a JSON message.
    fn put<T: serde::Serialize>(
        &mut self,
        c: Channel,
        ns: u64,
        msg: &T,
    ) -> Result<(), RecordError> {
        self.put_with(c, ns, |buf| encode::json(buf, msg))
    }

    /// Write a message whose encoding `encode` appends to the (cleared) buffer.
    fn put_with(
        &mut self,
        c: Channel,
        ns: u64,
        encode: impl FnOnce(&mut Vec<u8>) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        let Some(channel_id) = self.ids[c as usize] else {
            return Ok(());
        };
        self.buf.clear();
        encode(&mut self.buf)?;
        self.seq = self.seq.wrapping_add(1);
        self.w
            .write_message(channel_id, self.seq, ns, ns, &self.buf)
            .map_err(|e| RecordError::io(&self.path, e))?;
        Ok(())
    }
}

/// The writing side of a recorder: turns batches into MCAP messages.
struct TickSink {
    sink: McapSink,
    map: MapMsg,
    tick_ns: f64,
    ticks: u64,
    // The messages of a tick, refilled from each batch (no allocation per tick).
    msgs: TickMessages,
}

impl TickSink {
    fn new(sink: McapSink, map: MapMsg, tick_ns: f64) -> Self {
        TickSink {
            sink,
            map,
            tick_ns,
            ticks: 0,
            msgs: TickMessages::default(),
        }
    }

    fn ns_of(&self, tick: u64) -> u64 {
        encode::tick_ns(tick, self.tick_ns)
    }

    /// Write a batch's items (and empty them).
    fn write(&mut self, batch: &mut Batch) -> Result<(), RecordError> {
        for item in batch.items.drain(..) {
            match item {
                Item::Tick(h) => {
                    let ns = self.ns_of(h.tick);
                    let TickMessages {
                        world,
                        robots,
                        target,
                    } = &mut self.msgs;
                    world.tick = h.tick;
                    world.iteration = h.iteration;
                    world.tick_in_iteration = h.tick_in_iteration;
                    world.captured = h.captured;
                    world.done = h.done;
                    world.leader = h.leader;
                    world.slots.clear();
                    world
                        .slots
                        .extend_from_slice(&batch.slots[h.slots.0..h.slots.0 + h.slots.1]);
                    robots.tick = h.tick;
                    robots.iteration = h.iteration;
                    robots.robots.clear();
                    robots.robots.extend_from_slice(
                        &batch.decisions[h.decisions.0..h.decisions.0 + h.decisions.1],
                    );
                    target.tick = h.tick;
                    target.iteration = h.iteration;
                    target.position = h.target;
                    target.targets.clear();
                    target
                        .targets
                        .extend_from_slice(&batch.targets[h.targets.0..h.targets.0 + h.targets.1]);
                    let (map, msgs) = (&self.map, &self.msgs);
                    // A channel the sink does not write (the scene, unless asked) is skipped
                    // before encoding.
                    for c in encode::TICK_CHANNELS {
                        self.sink.put_with(c, ns, |buf| {
                            encode::tick(c, map, msgs, ns, buf);
                            Ok(())
                        })?;
                    }
                    self.ticks += 1;
                }
                Item::Event(e) => self.sink.put(Channel::Events, self.ns_of(e.tick), &e)?,
                Item::Summary(s) => self.sink.put(Channel::Summary, self.ns_of(s.tick), &*s)?,
            }
        }
        batch.clear();
        Ok(())
    }

    /// Write the footer and sync: (messages, ticks).
    fn close(self) -> Result<(u64, u64), RecordError> {
        let ticks = self.ticks;
        let s = self.sink;
        // finish() flushed the buffer; what is left is the sync.
        let (inner, written) = s.w.finish().map_err(|e| RecordError::io(&s.path, e))?;
        let messages = written.messages;
        inner
            .get_ref()
            .sync_all()
            .map_err(|e| RecordError::io(&s.path, e))?;
        Ok((messages, ticks))
    }
}
