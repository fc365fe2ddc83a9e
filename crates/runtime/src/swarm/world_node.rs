//! The world process: owns the [`World`], publishes each tick, waits for every live robot's
//! state for that tick (deadline and lost rule through [`Admission`]), steps, and repeats.
//!
//! Invariants: the targets are published only on the target service (trainer, observers:
//! every target) and the oracle service (the one in focus), never in a world tick; a snapshot is taken at the start of every iteration and
//! written atomically off the tick path ([`super::snapshot_writer`]), so a restarted world
//! resumes from the newest complete one (the iteration it had reached, or one before when the
//! disk lagged); a robot that is
//! slow but running is waited for (up to `stall_timeout_ms`), a dead, zombie or stopped one
//! misses the deadline at once.

use super::convert::{obstacles_to_shm, targets_to_shm, tick_to_shm};
use super::fault::Faults;
use super::snapshot_writer::{SnapshotFiles, SnapshotWriter};
use super::{LatencyStats, SwarmError, Termination, WorldResult, process_exists, process_running};
use crate::ipc::{
    Flow, IpcError, OsProcesses, SwarmNode, SwarmScope, TickClock, WaitStrategy, monotonic_ns,
};
use glam::Vec2;
use hfc_core::config::{Config, StrategyKind};
use hfc_core::lockstep::{Admission, RobotReport, StartupClock, Verdict};
use hfc_core::persist;
use hfc_core::world::{World, WorldSnapshot};
use hfc_record::messages::{DecisionMsg, EventKind, EventMsg};
use hfc_record::{RecordOptions, Recorder};
use shm_layout::header::SENDER_WORLD;
use shm_layout::{Header, LAYOUT_VERSION, MapInfo, Service};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Snapshot file kind tag.
pub const SNAPSHOT_KIND: &str = "snapshot";
/// Result file kind tag.
pub const RESULT_KIND: &str = "result";

/// How to run a world process.
#[derive(Debug, Clone)]
pub struct WorldOptions {
    pub scope: SwarmScope,
    pub cfg: Config,
    pub seed: u64,
    /// Where the per-iteration snapshot lives (None: no snapshots).
    pub snapshot: Option<PathBuf>,
    /// Resume from the snapshot if one exists.
    pub resume: bool,
    /// Where the result is written at the end (None: not written).
    pub result: Option<PathBuf>,
    /// Pace ticks to this rate (None: as fast as the robots answer).
    pub rate_hz: Option<f64>,
    /// How to wait for robot states.
    pub wait: WaitStrategy,
    /// How long to wait at most for a robot that never spoke yet (start-up), ms.
    pub startup_timeout_ms: u64,
    /// This start's generation (carried in every world tick's header, so robots tell a
    /// restarted world's ticks from the old one's).
    pub generation: u32,
    /// Record the hunt to this MCAP file (a resumed world continues the recording).
    pub record: Option<PathBuf>,
    /// Robot slots no launcher starts (`swarm-launch --external`): any process of this host
    /// may take such a slot, the first to speak owns it while it lives. The other slots are
    /// the launcher's children's only.
    pub external: Vec<usize>,
}

/// A snapshot and the registrations it had, in one file.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub(crate) struct SnapshotFile {
    pub(crate) seed: u64,
    pub(crate) world: WorldSnapshot,
}

/// Run the world until the hunt ends or a termination request; returns the result (also
/// written to `opts.result`).
pub fn run_world(opts: &WorldOptions) -> Result<WorldResult, SwarmError> {
    let cfg = &opts.cfg;
    let mut world = match (&opts.snapshot, opts.resume) {
        (Some(path), true)
            if SnapshotFiles::of(path)
                .readable()
                .iter()
                .any(|p| p.exists()) =>
        {
            let snap = load_snapshot(path, opts.seed)?;
            World::restore(cfg, opts.seed, &snap.world)?
        }
        _ => World::new(cfg, opts.seed)?,
    };
    // --- recording (issue 5): fed from the same World after each admission ---
    // Encoded on this thread while it waits for the robots (see `pump` below); only full
    // chunks are compressed and written on a thread of the recorder's own, so the lock-step
    // never stalls for a chunk (a writer thread doing all of it measured no better).
    let rec_opts = RecordOptions {
        inline: true,
        ..RecordOptions::default()
    };
    let mut recorder = match &opts.record {
        Some(path) if opts.resume => {
            Some(Recorder::resume(path, &world, opts.generation, rec_opts)?)
        }
        Some(path) => Some(Recorder::create(path, &world, rec_opts)?),
        None => None,
    };
    let mut seen: Vec<Option<shm_layout::RobotState>> = vec![None; cfg.hunters];
    let mut was_alive: Vec<bool> = vec![true; cfg.hunters];
    // --- end recording ---
    let node = SwarmNode::create(&opts.scope, "world")?.sized_for(cfg.hunters);
    // The tick's slice is the swarm's slots, the map's its obstacles: both sized now, once.
    let tick_pub = node.slice_publisher_sized::<shm_layout::RobotSlot, shm_layout::WorldTick>(
        Service::WorldTick,
        cfg.hunters,
    )?;
    let mut tick_info = shm_layout::WorldTick::default();
    let mut tick_slots: Vec<shm_layout::RobotSlot> = Vec::with_capacity(cfg.hunters);
    let target_pub = node.publisher::<shm_layout::TargetState>(Service::TargetState)?;
    let health_pub = node.publisher::<shm_layout::WorldHealth>(Service::WorldHealth)?;
    let mut health_sent: Option<(u64, u64)> = None;
    let oracle_pub = if cfg.strategy == StrategyKind::GreedyOracle {
        Some(node.publisher::<shm_layout::OracleTarget>(Service::OracleTarget)?)
    } else {
        None
    };
    let states = node.subscriber::<shm_layout::RobotState>(Service::RobotState)?;
    // One futex broadcast wakes every robot, and the answers wake the world once
    // (`ipc::clock`); without the file the swarm runs on iceoryx2's listeners alone.
    let clock = match TickClock::create(&opts.scope) {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::warn!("no tick clock, waking through iceoryx2 only: {e}");
            None
        }
    };
    let term = Termination::new(&node);
    let faults = Faults::for_world(opts.generation);
    // Which processes may speak for a robot's slot (read once: the parent does not change).
    let procs = OsProcesses::of_this_process();

    let obstacles = obstacles_to_shm(world.map());
    let map_pub =
        node.slice_publisher_sized::<shm_layout::Obstacle, MapInfo>(Service::Map, obstacles.len())?;
    let info = MapInfo {
        header: Header::new(SENDER_WORLD, 0, 0, monotonic_ns()),
        width: world.map().width,
        height: world.map().height,
        obstacle_count: obstacles.len() as u32,
        hunters: cfg.hunters as u32,
        seed: opts.seed,
        config_digest: cfg.digest(),
    };
    map_pub.send(&info, &obstacles)?;

    let n = cfg.hunters;
    let mut admission = Admission::new(
        n,
        LAYOUT_VERSION,
        Vec2::new(cfg.world.width, cfg.world.height),
        cfg.world.max_speed,
        cfg.swarm.lost_after,
    );
    let snap = world.snapshot();
    admission.restore(&snap.generations, &snap.alive);
    let mut startup_clock = StartupClock::new(admission.joined(), Instant::now());
    let mut dead = DeadRobots::default();
    let mut last_connect = Instant::now();

    let mut snapshots = opts
        .snapshot
        .as_ref()
        .map(|p| SnapshotWriter::<SnapshotFile>::start(SnapshotFiles::of(p), SNAPSHOT_KIND));
    let mut seq = 0u64;
    let mut latencies: Vec<f64> = Vec::new();
    // Throughput and latency are measured from the end of the first tick: the first one
    // waits for every process to start and connect.
    let mut started: Option<(Instant, u64)> = None;
    // The world's own share of each measured tick (for `swarm bench swarm`'s breakdown).
    let (mut busy_s, mut snapshot_s, mut states_in) = (0.0f64, 0.0f64, None::<Instant>);
    let mut next_due = Instant::now();
    let mut stopped = false;
    // The world and its robots share the host's cores (`WaitStrategy::Auto`). Resolved once:
    // it reads the host's CPU quota from cgroup files.
    let wait = opts.wait.resolve(opts.cfg.hunters + 1);
    // Whether the host has other work, for every waiter on the clock (`SpinWhileIdle`),
    // sampled from now so that the first verdict is ready by the first ticks.
    let mut host_load =
        matches!(wait, WaitStrategy::SpinWhileIdle { .. }).then(crate::ipc::HostLoad::started);
    // The snapshot writer's niced time is the world's own (taken out once its thread runs).
    let mut writer_excluded = false;
    loop {
        if term.requested() {
            stopped = true;
            break;
        }
        let now = world.observe();
        let regs = admission.begin_tick(now.tick, now.iteration);
        for r in regs {
            world.set_generation(r.slot, r.generation);
            tracing::info!(
                robot = r.slot,
                robot_generation = r.generation,
                tick = now.tick,
                "robot registered"
            );
            if let Some(rec) = &mut recorder
                && r.generation > 0
            {
                rec.event(robot_event(
                    &world,
                    EventKind::RobotRestarted,
                    r.slot,
                    r.generation,
                ));
            }
        }
        for (i, alive) in admission.alive().into_iter().enumerate() {
            world.set_alive(i, alive);
            if let Some(rec) = &mut recorder
                && was_alive[i]
                && !alive
            {
                let g = world.observe().slots[i].generation;
                rec.event(robot_event(&world, EventKind::RobotLost, i, g));
            }
            if was_alive[i] != alive {
                let g = admission.generations()[i];
                let what = if alive {
                    "robot rejoined"
                } else {
                    "robot lost"
                };
                tracing::info!(robot = i, robot_generation = g, tick = now.tick, "{what}");
            }
            was_alive[i] = alive;
        }
        let tick = world.observe();
        let snapshot_started = Instant::now();
        let mut snapshot = None;
        if tick.tick_in_iteration == 0
            && let Some(path) = &opts.snapshot
        {
            let file = SnapshotFile {
                seed: opts.seed,
                world: world.snapshot(),
            };
            if faults.crash_in_snapshot == Some(tick.iteration) {
                if let Some(w) = &snapshots {
                    w.flush();
                }
                crash_mid_write(path, &file);
            }
            snapshot = Some(file);
        }
        if started.is_some() {
            snapshot_s += snapshot_started.elapsed().as_secs_f64();
        }
        if let Some(hz) = opts.rate_hz {
            let now = Instant::now();
            if next_due > now {
                std::thread::sleep(next_due - now);
            }
            next_due = Instant::now().max(next_due) + Duration::from_secs_f64(1.0 / hz);
        }
        seq += 1;
        let header = Header::new(SENDER_WORLD, opts.generation, seq, monotonic_ns());
        // Health for observers: at each iteration's start and when a count changed.
        let counts = (
            admission.drops().values().sum::<u64>(),
            admission.deadline_misses(),
        );
        if tick.tick_in_iteration == 0 || health_sent != Some(counts) {
            health_sent = Some(counts);
            health_pub.send_with(|h| {
                h.header = header;
                h.tick = tick.tick;
                h.deadline_misses = admission.deadline_misses();
                h.drops = super::refusals::counts_of(admission.drops());
            })?;
        }
        let targets = shm_layout::TargetState {
            header,
            ..targets_to_shm(&world, tick.tick, tick.iteration)
        };
        target_pub.send(&targets)?;
        if let Some(p) = &oracle_pub {
            p.send(&shm_layout::OracleTarget {
                header,
                tick: tick.tick,
                iteration: tick.iteration,
                _pad: 0,
                position: targets.position,
            })?;
        }
        let sent_at = Instant::now();
        if let Some(t) = states_in.take() {
            busy_s += (sent_at - t).as_secs_f64();
        }
        tick_info.header = header;
        if let (Some(load), Some(c)) = (&mut host_load, &clock) {
            if !writer_excluded && let Some(tid) = snapshots.as_ref().and_then(|w| w.thread_id()) {
                load.excluding_thread(tid);
                writer_excluded = true;
            }
            c.set_host_idle(load.poll(sent_at));
        }
        tick_to_shm(&tick, &mut tick_info, &mut tick_slots);
        let answers_before = clock.as_ref().map(|c| c.answers().mark());
        tick_pub.send(&tick_info, &tick_slots)?;
        if let (Some(c), Some(base)) = (&clock, answers_before) {
            c.ticked(base, admission.waiting().len());
        }
        // Handed to the writer thread only now, while the robots compute: waking it before
        // the tick was published put its wake-up (and, on a busy core, the thread itself)
        // in front of the robots' (BENCHMARKS.md, "A tick's cost: the snapshot writer").
        // `path` is always a complete snapshot, `.prev` the one before, `.durable` at most
        // `DURABLE_EVERY` old and fsynced.
        if let (Some(file), Some(w)) = (snapshot.take(), &mut snapshots) {
            let handed = Instant::now();
            w.submit(file)?;
            if started.is_some() {
                // Still the world's own work (`world_busy_us`, of it `snapshot_us`).
                let spent = handed.elapsed().as_secs_f64();
                snapshot_s += spent;
                busy_s += spent;
            }
        }
        // The robots are computing this tick now: write the previous one meanwhile.
        if let Some(rec) = &mut recorder {
            rec.pump();
        }
        if tick.done {
            break;
        }
        let connect = || {
            // Late joiners (a robot started after this tick was sent, or restarted) get the
            // history: the map and the current tick.
            let _ = map_pub.update_connections();
            let _ = tick_pub.update_connections();
            if let Some(p) = &oracle_pub {
                let _ = p.update_connections();
            }
        };
        // Once an iteration whatever the wait: when every registered robot answers at once
        // the wait below never gets to it, and a robot starting late (an external one, a
        // lost one coming back) would never receive the map.
        if tick.tick_in_iteration == 0 {
            connect();
        }
        match wait_for_states(
            opts,
            wait,
            &term,
            &states,
            clock.as_ref(),
            &mut admission,
            sent_at,
            &connect,
            &mut seen,
            &procs,
            &mut startup_clock,
            &mut dead,
            &mut last_connect,
        ) {
            Err(SwarmError::Ipc(IpcError::Interrupted { .. })) => {
                stopped = true;
                break;
            }
            other => other?,
        }
        match started {
            None => started = Some((Instant::now(), tick.tick + 1)),
            Some(_) => {
                latencies.push(sent_at.elapsed().as_secs_f64() * 1e6);
                states_in = Some(Instant::now());
            }
        }
        let commands = admission.commands();
        if let Some(rec) = &mut recorder {
            rec.tick(&world, &tick, decisions_of_states(&tick, &seen, &commands));
        }
        world.step(&commands);
    }
    // The newest snapshot reaches the disk before the result does.
    if let Some(w) = snapshots.take() {
        w.finish()?;
    }
    // Let late joiners and robots see the final tick, then report.
    let _ = tick_pub.update_connections();
    if world.is_done() && !stopped {
        // The hunt is over: nobody ticks through this clock again (a robot still holding
        // it keeps its own mapping until it exits on the final tick).
        TickClock::remove(&opts.scope);
    }
    let (elapsed, ticks) = match started {
        Some((t0, tick0)) => (
            t0.elapsed().as_secs_f64(),
            world.observe().tick.saturating_sub(tick0),
        ),
        None => (0.0, 0),
    };
    let result = WorldResult {
        summary: world.summary(),
        dropped_stale: admission.dropped_stale(),
        deadline_misses: admission.deadline_misses(),
        sequence_gaps: admission.sequence_gaps(),
        drops: admission
            .drops()
            .iter()
            .map(|(k, v)| (format!("{k:?}"), *v))
            .collect(),
        finished: world.is_done() && !stopped,
        tick_latency_us: LatencyStats::of(&mut latencies),
        ticks_per_s: if elapsed > 0.0 {
            ticks as f64 / elapsed
        } else {
            0.0
        },
        world_busy_us: 1e6 * busy_s / latencies.len().max(1) as f64,
        snapshot_us: 1e6 * snapshot_s / latencies.len().max(1) as f64,
    };
    if let Some(path) = &opts.result {
        persist::write_json(path, RESULT_KIND, &result)?;
    }
    if let Some(rec) = recorder {
        rec.finish(&world)?;
    }
    Ok(result)
}

/// A robot event for the recording, at the world's current tick.
fn robot_event(world: &World, kind: EventKind, slot: usize, generation: u32) -> EventMsg {
    let t = world.observe();
    EventMsg {
        tick: t.tick,
        iteration: t.iteration,
        kind,
        robot: Some(slot),
        generation: Some(generation),
        detail: String::new(),
    }
}

/// The robots' decisions of `tick` for the recording: the state each admitted robot sent
/// for this tick (role, Dp) with the velocity the world accepted.
fn decisions_of_states(
    tick: &hfc_core::world::WorldTick,
    seen: &[Option<shm_layout::RobotState>],
    commands: &[Option<Vec2>],
) -> Vec<DecisionMsg> {
    use shm_layout::robot_to_world::flags::DP_VALID;
    (0..tick.slots.len())
        .filter_map(|i| {
            let v = commands.get(i).copied().flatten()?;
            let s = seen.get(i).copied().flatten()?;
            (s.tick == tick.tick && s.header.generation == tick.slots[i].generation).then(|| {
                DecisionMsg {
                    id: i,
                    generation: s.header.generation,
                    role: crate::view::live::role_of(s.role),
                    dp: (s.flags & DP_VALID != 0).then(|| Vec2::from(s.dp)),
                    velocity: v,
                }
            })
        })
        .collect()
}

/// The previous snapshot's path (`<snapshot>.prev`).
pub fn previous(path: &std::path::Path) -> PathBuf {
    let mut p = path.as_os_str().to_owned();
    p.push(".prev");
    PathBuf::from(p)
}

/// The newest complete snapshot of `path`'s files ([`SnapshotFiles::readable`]: `path`, its
/// `.prev`, its `.durable`), by tick: after a process crash that is `path`, after a host crash
/// whichever survived complete. A snapshot of another seed, or no readable file, is an error
/// naming the files — never a silent fresh start.
pub(crate) fn load_snapshot(path: &std::path::Path, seed: u64) -> Result<SnapshotFile, SwarmError> {
    let files = SnapshotFiles::of(path);
    let mut errors = Vec::new();
    let mut best: Option<(SnapshotFile, &std::path::Path)> = None;
    for p in files.readable() {
        if !p.exists() {
            continue;
        }
        match persist::read_json::<SnapshotFile>(p, SNAPSHOT_KIND) {
            Ok(s) if s.seed == seed => {
                if best
                    .as_ref()
                    .is_none_or(|(b, _)| s.world.tick > b.world.tick)
                {
                    best = Some((s, p));
                }
            }
            Ok(s) => errors.push(format!(
                "{}: snapshot of seed {}, not {seed}",
                p.display(),
                s.seed
            )),
            Err(e) => errors.push(e.to_string()),
        }
    }
    match best {
        Some((s, p)) => {
            if !errors.is_empty() || p != path {
                let why = if errors.is_empty() {
                    format!("{} is older", path.display())
                } else {
                    errors.join("; ")
                };
                eprintln!(
                    "swarm-world: {why}; resuming from the previous snapshot {}",
                    p.display()
                );
            }
            Ok(s)
        }
        None => Err(SwarmError::Persist(persist::PersistError::Corrupt {
            path: path.to_path_buf(),
            reason: format!("no usable snapshot: {}", errors.join("; ")),
        })),
    }
}

/// Fault fixture: die like a process killed in the middle of writing its snapshot (half the
/// bytes in the spare, no exchange).
fn crash_mid_write(path: &std::path::Path, file: &SnapshotFile) -> ! {
    let bytes = hfc_core::persist::encode_json(path, SNAPSHOT_KIND, file).unwrap_or_default();
    let _ = std::fs::write(SnapshotFiles::of(path).spare, &bytes[..bytes.len() / 2]);
    std::process::abort();
}

/// How often a waiting world connects late joiners (`update_connections` on its publishers).
const CONNECT_EVERY: Duration = Duration::from_millis(20);

/// How many waiting robots' processes one slice of the wait checks for existence (one
/// `kill(pid, 0)` each): all of them up to this many, in turn beyond, so a slice's cost stays
/// bounded at N = 1,024.
const DEAD_CHECKS_PER_SLICE: usize = 64;

/// Robots whose process died, found by pid: their slot misses each tick at once until a
/// successor joins (it brings its own pid), instead of at the deadline.
#[derive(Default)]
struct DeadRobots {
    pids: std::collections::HashSet<u32>,
    /// Where the next slice's existence checks start among the waiting robots.
    cursor: usize,
}

impl DeadRobots {
    /// Miss and skip every waiting slot whose pid was seen dead.
    fn miss_known(&self, admission: &mut Admission) {
        for slot in admission.waiting() {
            if admission
                .pid(slot)
                .is_some_and(|pid| self.pids.contains(&pid))
            {
                admission.miss(slot);
                admission.skip(slot);
            }
        }
    }

    /// Check up to [`DEAD_CHECKS_PER_SLICE`] waiting robots' processes (in turn), remember
    /// the gone ones, and miss them.
    fn check(&mut self, admission: &mut Admission, waited: Duration) {
        let waiting = admission.waiting();
        let checked = waiting.len().min(DEAD_CHECKS_PER_SLICE);
        let start = self.cursor % waiting.len().max(1);
        self.cursor = self.cursor.wrapping_add(checked);
        for &slot in waiting.iter().cycle().skip(start).take(checked) {
            if let Some(pid) = admission.pid(slot)
                && pid != shm_layout::robot_to_world::PID_REMOTE
                && !process_exists(pid)
            {
                eprintln!(
                    "swarm-world: robot {slot} missed tick {} after {} ms: its process is gone",
                    admission.tick(),
                    waited.as_millis()
                );
                self.pids.insert(pid);
            }
        }
        self.miss_known(admission);
    }

    /// Forget the pids no slot holds any more, once there are many.
    fn prune(&mut self, admission: &Admission, slots: usize) {
        if self.pids.len() > 4 * slots {
            let held: std::collections::HashSet<u32> =
                (0..slots).filter_map(|slot| admission.pid(slot)).collect();
            self.pids.retain(|pid| held.contains(pid));
        }
    }
}

/// Wait until every live robot's state for this tick is admitted, or its deadline passed.
#[allow(clippy::too_many_arguments)] // the world loop's state, borrowed piecewise
fn wait_for_states(
    opts: &WorldOptions,
    wait: WaitStrategy,
    term: &Termination<'_>,
    states: &crate::ipc::TopicSubscriber<shm_layout::RobotState>,
    clock: Option<&TickClock>,
    admission: &mut Admission,
    sent_at: Instant,
    connect: &dyn Fn(),
    seen: &mut [Option<shm_layout::RobotState>],
    procs: &OsProcesses,
    startup_clock: &mut StartupClock,
    dead: &mut DeadRobots,
    last_connect: &mut Instant,
) -> Result<(), SwarmError> {
    let sw = &opts.cfg.swarm;
    let soft = Duration::from_millis(sw.deadline_ms);
    let hard = Duration::from_millis(sw.stall_timeout_ms);
    let startup = Duration::from_millis(opts.startup_timeout_ms);
    // An external slot's robot is nobody's child: any live local process is eligible.
    let anyone = OsProcesses { launcher: None };
    // A robot whose process died is not waited for: it misses this tick as soon as that is
    // seen, not at the deadline. Its pid was seen dead in an earlier tick (no wait at all), or
    // is found gone after a slice of this one (`DeadRobots::check`, one syscall per robot
    // still waiting, so a tick that every robot answers in time costs nothing extra).
    //
    // Slices of a fifth of the deadline: a dead robot is found within one slice, so a kill
    // stalls its tick by about 10 ms at the default 50 ms deadline (RELIABILITY.md, "Soak at
    // 256"). Late joiners are connected every CONNECT_EVERY of wall time, counted across
    // ticks, not every slice or every tick (each `update_connections` reads the services'
    // port lists).
    let slice = (soft / 5).clamp(Duration::from_millis(2), Duration::from_millis(20));
    let awaited = admission.waiting().len();
    dead.miss_known(admission);
    dead.prune(admission, opts.cfg.hunters);
    if let Some(c) = clock {
        c.expect_fewer(awaited.saturating_sub(admission.waiting().len()));
    }
    loop {
        if admission.all_answered() {
            return Ok(());
        }
        let until = Instant::now() + slice;
        // The clock's answer count wakes the world only if every robot it waits for raises
        // it (a robot behind a bridge, or one not of this build, does not): else iceoryx2's
        // listener, which every robot's state notifies.
        let woken_by = clock
            .filter(|c| {
                admission
                    .waiting()
                    .iter()
                    .all(|&k| admission.pid(k).is_some_and(|pid| c.counts(k, pid)))
            })
            .map(TickClock::answers);
        states.receive_until_from_on(until, wait, woken_by, |s, from| {
            let slot = s.header.robot_id as usize;
            let rules = if opts.external.contains(&slot) {
                &anyone
            } else {
                procs
            };
            let verdict = admission.offer(slot, &report_of(s, from.pid), rules);
            if verdict == Verdict::Accepted
                && let Some(seen) = seen.get_mut(slot)
            {
                *seen = Some(*s);
            }
            if admission.all_answered() {
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
        if term.requested() {
            return Ok(());
        }
        if last_connect.elapsed() >= CONNECT_EVERY {
            connect();
            *last_connect = Instant::now();
        }
        let waited = sent_at.elapsed();
        startup_clock.observe(admission.joined(), Instant::now());
        let before = admission.waiting().len();
        dead.check(admission, waited);
        if let Some(c) = clock {
            c.expect_fewer(before.saturating_sub(admission.waiting().len()));
        }
        if waited < soft {
            continue;
        }
        let waiting_before = admission.waiting().len();
        for slot in admission.waiting() {
            let reason = match admission.pid(slot) {
                // Never spoke: a (re)starting process gets the start-up allowance.
                // The allowance runs from the last robot that joined: see `StartupClock`.
                None => startup_clock
                    .expired(waited, startup, Instant::now())
                    .then_some("never answered"),
                // A robot on another host: its process cannot be probed, so it is treated as
                // running (slow robots and a cut link alike miss at the stall timeout).
                Some(shm_layout::robot_to_world::PID_REMOTE) => (waited >= hard)
                    .then_some("it stalled past stall_timeout_ms (remote, via a bridge)"),
                Some(pid) if !process_running(pid) => {
                    // A zombie (killed, not yet reaped) or gone process never answers again:
                    // its later ticks are missed at once, not each at the deadline. A stopped
                    // one may be continued, so only this tick is missed.
                    if crate::ipc::process_state(pid).is_none_or(|c| matches!(c, 'Z' | 'X')) {
                        dead.pids.insert(pid);
                    }
                    Some("its process is not running")
                }
                Some(_) => (waited >= hard).then_some("it stalled past stall_timeout_ms"),
            };
            if let Some(reason) = reason {
                eprintln!(
                    "swarm-world: robot {slot} missed tick {} after {} ms: {reason}",
                    admission.tick(),
                    waited.as_millis()
                );
                admission.miss(slot);
                // A missed tick is not waited for again.
                admission.skip(slot);
            }
        }
        // No dead-node cleanup here: listing the nodes costs milliseconds per hundred robots
        // (iceoryx2 parses each node's details), which stalled every tick after a kill at
        // N = 256 (RELIABILITY.md, "Soak at 256"). The launcher cleans up when it reaps a
        // child, and a restarted robot cleans up before it opens its ports.
        if admission.waiting().is_empty() {
            return Ok(());
        }
        if let Some(c) = clock {
            // The slots missed above will not answer: the last live one wakes the world.
            c.expect_fewer(waiting_before.saturating_sub(admission.waiting().len()));
        }
    }
}

/// The transport-independent view of a robot state published by process `sender`.
pub fn report_of(s: &shm_layout::RobotState, sender: Option<u32>) -> RobotReport {
    RobotReport {
        layout_version: s.header.layout_version,
        robot_id: s.header.robot_id,
        generation: s.header.generation,
        sequence: s.header.sequence,
        tick: s.tick,
        iteration: s.iteration,
        pose: Vec2::from(s.pose),
        velocity: Vec2::from(s.velocity),
        fitness: s.fitness,
        pid: s.pid,
        sender,
        well_formed: well_formed(s),
    }
}

/// Role and flags hold only values a robot sends, and a desired position marked valid is
/// finite (the recorder stores it).
pub fn well_formed(s: &shm_layout::RobotState) -> bool {
    use shm_layout::robot_to_world::{flags, role};
    const KNOWN: u16 = flags::ANNOUNCE | flags::DP_VALID | flags::LEAVING;
    s.role <= role::NONE
        && s.flags & !KNOWN == 0
        && (s.flags & flags::DP_VALID == 0 || Vec2::from(s.dp).is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot_at(cfg: &Config, seed: u64, steps: usize) -> SnapshotFile {
        let mut world = World::new(cfg, seed).unwrap();
        for _ in 0..steps {
            world.step(&vec![None; cfg.hunters]);
        }
        SnapshotFile {
            seed,
            world: world.snapshot(),
        }
    }

    fn put(path: &std::path::Path, file: &SnapshotFile) {
        let bytes = hfc_core::persist::encode_json(path, SNAPSHOT_KIND, file).unwrap();
        std::fs::write(path, bytes).unwrap();
    }

    /// After a host crash any of the three files may be torn or hold an older snapshot than
    /// another: the newest complete one of the seed is resumed, whichever file holds it.
    #[test]
    fn the_newest_complete_snapshot_of_the_three_is_resumed() {
        let dir = tempfile::tempdir().unwrap();
        let f = SnapshotFiles::of(&dir.path().join("world.snapshot"));
        let cfg = Config::default();
        let (old, mid, new) = (
            snapshot_at(&cfg, 3, 5),
            snapshot_at(&cfg, 3, 15),
            snapshot_at(&cfg, 3, 25),
        );
        put(&f.path, &new);
        put(&f.previous, &mid);
        put(&f.durable, &old);
        assert_eq!(
            load_snapshot(&f.path, 3).unwrap().world.tick,
            new.world.tick
        );
        // `path` torn: `.prev`.
        std::fs::write(&f.path, b"HFCF torn").unwrap();
        assert_eq!(
            load_snapshot(&f.path, 3).unwrap().world.tick,
            mid.world.tick
        );
        // `path` holds an older complete snapshot than `.durable` (its newest pages lost).
        put(&f.path, &old);
        std::fs::remove_file(&f.previous).unwrap();
        put(&f.durable, &mid);
        assert_eq!(
            load_snapshot(&f.path, 3).unwrap().world.tick,
            mid.world.tick
        );
        // Only `.durable` is complete.
        std::fs::write(&f.path, b"x").unwrap();
        std::fs::write(&f.previous, b"x").unwrap();
        assert_eq!(
            load_snapshot(&f.path, 3).unwrap().world.tick,
            mid.world.tick
        );
        // A snapshot of another seed is not resumed; nothing usable is an error naming them.
        let err = load_snapshot(&f.path, 4).unwrap_err().to_string();
        assert!(
            err.contains("not 4") && err.contains("world.snapshot"),
            "{err}"
        );
        std::fs::write(&f.durable, b"x").unwrap();
        assert!(load_snapshot(&f.path, 3).is_err());
    }
}
