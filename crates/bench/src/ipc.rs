//! `swarm bench ipc`: the swarm's traffic pattern over each [`Transport`] — one world process
//! publishes a [`WorldTick`] to N robot processes, each answers with a [`RobotState`], the
//! world waits for all N — with round-trip and one-way latency percentiles.
//!
//! What is measured, per round:
//! - **round trip**: from just before the world publishes tick t until it holds all N states
//!   for t (the lock-step tick's transport cost);
//! - **one way**: for each robot, from the tick's publish timestamp (taken by the world right
//!   before the send) to the moment the robot holds the tick (taken by the robot right after
//!   its receive returns), both on `CLOCK_MONOTONIC`; N samples per round. Over a socket the
//!   world writes the tick to the N connections in turn, so robot k's one-way includes the k
//!   writes before its own: that is what a socket fan-out costs.
//!
//! Before measuring, every robot has answered at least once (connections set up) and
//! `warmup` rounds have run unmeasured. A round that misses its timeout is counted in
//! `timeouts` and not measured. Robots answer immediately (no compute): this is transport
//! only; `swarm bench swarm` measures the real swarm.
//!
//! Each round is also broken down ([`RoundBreakdown`], medians over the rounds): the world's
//! publish (the tick into shared memory, or written to every socket), its notify (iceoryx2's
//! wake-up of every listener), the first and the last robot's wake (tick publish → robot
//! holds it), the gathering of the answers (notify done → last answer in), and how many times
//! the world blocked in a round (each a sleep and a kernel wake-up). Any N up to
//! [`MAX_FANOUT_ROBOTS`] (1024): the answers are an [`Answers`] bitset.

use super::child::{ChildSpec, Children, Spawner};
use super::fanout::{Answers, MAX_FANOUT_ROBOTS};
use super::transport::{SocketServer, Stream, connect};
use super::wire::{read_tick, read_value, write_tick, write_value};
use super::{BenchError, MachineInfo, Percentiles, Transport};
use hfc_runtime::ipc::{
    Flow, SlicePublisher, SwarmNode, SwarmScope, TopicSubscriber, blocking_waits, monotonic_ns,
};
use serde::{Deserialize, Serialize};
use shm_layout::header::SENDER_WORLD;
use shm_layout::{Header, RobotSlot, RobotState, Service, WorldTick};
use std::time::{Duration, Instant};

/// Default measured rounds per transport and swarm size.
pub const DEFAULT_ROUNDS: usize = 100_000;
/// Default measured rounds for swarms larger than [`LARGE_SWARM`] hunters (a round there
/// takes up to a millisecond; 100k rounds of four transports would take many minutes).
pub const DEFAULT_ROUNDS_LARGE: usize = 10_000;
/// Swarms with more hunters than this use `rounds_large`.
pub const LARGE_SWARM: u32 = 16;
/// Idle time after which a child decides its parent is gone and exits.
const CHILD_IDLE: Duration = Duration::from_secs(20);
/// Time children get to start and connect.
const STARTUP: Duration = Duration::from_secs(30);

/// Settings of `swarm bench ipc`.
#[derive(Debug, Clone)]
pub struct IpcBenchOptions {
    /// Swarm sizes N, each `1..=1024` ([`MAX_FANOUT_ROBOTS`]).
    pub hunters: Vec<u32>,
    /// Transports, measured in this order for each N.
    pub transports: Vec<Transport>,
    /// Measured rounds for N up to [`LARGE_SWARM`].
    pub rounds: usize,
    /// Measured rounds for larger N (at most `rounds`).
    pub rounds_large: usize,
    /// Unmeasured rounds first; default: a tenth of the rounds, at most 2000.
    pub warmup: Option<usize>,
    /// A round slower than this counts as a timeout.
    pub round_timeout: Duration,
    /// iceoryx2 swarm id of the benchmark's services (a fresh one per invocation).
    pub swarm_id: String,
    /// Wait strategy of the `iceoryx2` transport (world and robots); default the swarm's
    /// ([`hfc_runtime::ipc::WaitStrategy::default`]). `iceoryx2-poll` always spins.
    pub iceoryx2_wait: hfc_runtime::ipc::WaitStrategy,
    /// The world's own wait strategy on the iceoryx2 transports, if not the robots' (a
    /// world that spins while its robots block, say).
    pub world_wait: Option<hfc_runtime::ipc::WaitStrategy>,
}

impl IpcBenchOptions {
    /// Defaults for `hunters`: all four transports, [`DEFAULT_ROUNDS`].
    pub fn new(hunters: Vec<u32>) -> IpcBenchOptions {
        IpcBenchOptions {
            hunters,
            transports: Transport::ALL.to_vec(),
            rounds: DEFAULT_ROUNDS,
            rounds_large: DEFAULT_ROUNDS_LARGE,
            warmup: None,
            round_timeout: Duration::from_secs(2),
            swarm_id: super::unique_swarm_id("ipc"),
            iceoryx2_wait: hfc_runtime::ipc::WaitStrategy::default(),
            world_wait: None,
        }
    }

    /// The wait strategy `transport` runs with (`None` for the sockets).
    pub fn wait_of(&self, transport: Transport) -> Option<hfc_runtime::ipc::WaitStrategy> {
        match transport {
            Transport::Iceoryx2 => Some(self.iceoryx2_wait),
            other => other.wait_strategy(),
        }
    }

    /// Measured rounds for a swarm of `n`.
    pub fn rounds_for(&self, n: u32) -> usize {
        if n > LARGE_SWARM {
            self.rounds_large.min(self.rounds)
        } else {
            self.rounds
        }
    }

    /// Unmeasured rounds before measuring `rounds`.
    pub fn warmup_for(&self, rounds: usize) -> usize {
        self.warmup.unwrap_or((rounds / 10).clamp(10, 2000))
    }

    /// Rejects empty lists, sizes outside `1..=MAX_FANOUT_ROBOTS` and zero rounds.
    pub fn validate(&self) -> Result<(), BenchError> {
        if self.hunters.is_empty() || self.transports.is_empty() {
            return Err(BenchError::BadInput(
                "--hunters and --transports must not be empty".into(),
            ));
        }
        if let Some(n) = self
            .hunters
            .iter()
            .find(|n| **n == 0 || **n as usize > MAX_FANOUT_ROBOTS)
        {
            return Err(BenchError::BadInput(format!(
                "--hunters {n}: each size must be in 1..={MAX_FANOUT_ROBOTS} (a swarm's slots)"
            )));
        }
        if self.rounds == 0 || self.rounds_large == 0 {
            return Err(BenchError::BadInput("--rounds must be at least 1".into()));
        }
        Ok(())
    }
}

/// Each metric of a baseline divided by the same metric of iceoryx2 (same N, same run):
/// latency ratios above 1 and a rounds-per-second ratio below 1 mean the baseline is slower.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ratios {
    pub round_trip_p50: f64,
    pub round_trip_p99: f64,
    pub one_way_p50: f64,
    pub rounds_per_s: f64,
}

/// One transport at one swarm size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IpcResult {
    pub transport: Transport,
    pub hunters: u32,
    /// Measured (completed) rounds.
    pub rounds: usize,
    pub round_trip: Percentiles,
    /// Tick publish → robot holds it; `hunters` samples per round.
    pub one_way: Percentiles,
    /// Completed rounds per second of the measured loop.
    pub rounds_per_s: f64,
    pub warmup_rounds: usize,
    pub timeouts: usize,
    /// How the receivers waited (`spin-then-block:50`, `spin`, `blocking read`).
    pub wait: String,
    /// Against iceoryx2 at the same N; absent for iceoryx2 itself when not measured.
    pub ratio_to_iceoryx2: Option<Ratios>,
    /// Where a round's time goes (absent in reports written before it was measured).
    #[serde(default)]
    pub breakdown: Option<RoundBreakdown>,
}

/// One round taken apart, medians over the measured rounds, µs (`world_blocks`: mean).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoundBreakdown {
    /// The world puts the tick into shared memory (iceoryx2: loan, copy, send) or writes it
    /// to every connection (sockets, which need no separate wake-up).
    pub publish_us: f64,
    /// iceoryx2's notify of every listener of the tick (0 for the sockets).
    pub notify_us: f64,
    /// Tick publish → the first robot holds it.
    pub first_wake_us: f64,
    /// Tick publish → the last robot holds it.
    pub last_wake_us: f64,
    /// Notify done → the world holds every answer: the robots' wake-ups, their answers and
    /// the world's own wake-ups.
    pub gather_us: f64,
    /// Times the world blocked on its listener per round (mean; 0 for the sockets, whose
    /// reads block without being counted).
    pub world_blocks: f64,
}

/// The result of `swarm bench ipc`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IpcReport {
    pub machine: MachineInfo,
    pub results: Vec<IpcResult>,
}

/// Runs every (N, transport) measurement; `on_result` sees each result as it is done.
pub fn run(
    opts: &IpcBenchOptions,
    spawner: Spawner<'_>,
    on_result: &mut dyn FnMut(&IpcResult),
) -> Result<IpcReport, BenchError> {
    opts.validate()?;
    let machine = MachineInfo::current();
    let mut results = Vec::new();
    let outcome = (|| {
        for &n in &opts.hunters {
            for &t in &opts.transports {
                let rounds = opts.rounds_for(n);
                let r = measure(opts, t, n, rounds, opts.warmup_for(rounds), spawner)?;
                on_result(&r);
                results.push(r);
            }
        }
        Ok::<(), BenchError>(())
    })();
    if opts.transports.iter().any(|t| opts.wait_of(*t).is_some()) {
        // Every node is gone (ports dropped, children reaped): free the namespace.
        let scope = SwarmScope::new(&opts.swarm_id)?;
        let _ = scope.remove_dead_nodes();
    }
    outcome?;
    add_ratios(&mut results);
    Ok(IpcReport { machine, results })
}

/// Fills `ratio_to_iceoryx2` of every result that has an iceoryx2 result of the same N.
pub fn add_ratios(results: &mut [IpcResult]) {
    let base: Vec<(u32, IpcResult)> = results
        .iter()
        .filter(|r| r.transport == Transport::Iceoryx2)
        .map(|r| (r.hunters, r.clone()))
        .collect();
    for r in results.iter_mut() {
        r.ratio_to_iceoryx2 = base
            .iter()
            .find(|(n, _)| *n == r.hunters)
            .map(|(_, b)| Ratios {
                round_trip_p50: r.round_trip.p50_us / b.round_trip.p50_us,
                round_trip_p99: r.round_trip.p99_us / b.round_trip.p99_us,
                one_way_p50: r.one_way.p50_us / b.one_way.p50_us,
                rounds_per_s: r.rounds_per_s / b.rounds_per_s,
            });
    }
}

/// Samples of one measurement.
struct Samples {
    round_trip: Vec<u64>,
    one_way: Vec<u64>,
    publish: Vec<u64>,
    notify: Vec<u64>,
    first_wake: Vec<u64>,
    last_wake: Vec<u64>,
    gather: Vec<u64>,
    world_blocks: u64,
    timeouts: usize,
}

impl Samples {
    fn new(rounds: usize, n: u32) -> Samples {
        Samples {
            round_trip: Vec::with_capacity(rounds),
            one_way: Vec::with_capacity(rounds * n as usize),
            publish: Vec::with_capacity(rounds),
            notify: Vec::with_capacity(rounds),
            first_wake: Vec::with_capacity(rounds),
            last_wake: Vec::with_capacity(rounds),
            gather: Vec::with_capacity(rounds),
            world_blocks: 0,
            timeouts: 0,
        }
    }

    /// Records one completed round: its phases' ends (ns on `CLOCK_MONOTONIC`: start,
    /// published, notified, last answer in) and the one-way samples pushed since `mark`.
    fn round(&mut self, [start, published, notified, end]: [u64; 4], mark: usize, blocks: u64) {
        let ways = &self.one_way[mark..];
        self.round_trip.push(end.saturating_sub(start));
        self.publish.push(published.saturating_sub(start));
        self.notify.push(notified.saturating_sub(published));
        self.first_wake
            .push(ways.iter().copied().min().unwrap_or_default());
        self.last_wake
            .push(ways.iter().copied().max().unwrap_or_default());
        self.gather.push(end.saturating_sub(notified));
        self.world_blocks += blocks;
    }

    fn breakdown(&mut self) -> RoundBreakdown {
        let p50 = |v: &mut Vec<u64>| Percentiles::of_ns(v).p50_us;
        RoundBreakdown {
            publish_us: p50(&mut self.publish),
            notify_us: p50(&mut self.notify),
            first_wake_us: p50(&mut self.first_wake),
            last_wake_us: p50(&mut self.last_wake),
            gather_us: p50(&mut self.gather),
            world_blocks: self.world_blocks as f64 / self.round_trip.len().max(1) as f64,
        }
    }
}

/// The world side of one transport.
trait FanoutWorld {
    /// One round for tick `tick`: publish, wait for all answers. Pushes the round trip and the
    /// one-way samples into `out` if `measure`; `Ok(false)` on a timeout.
    fn round(&mut self, tick: u64, measure: bool, out: &mut Samples) -> Result<bool, BenchError>;
    /// Tells the robots to stop.
    fn finish(&mut self, tick: u64) -> Result<(), BenchError>;
}

fn measure(
    opts: &IpcBenchOptions,
    transport: Transport,
    n: u32,
    rounds: usize,
    warmup: usize,
    spawner: Spawner<'_>,
) -> Result<IpcResult, BenchError> {
    let mut children = Children::new(Duration::from_secs(10));
    let mut samples = Samples::new(rounds, n);
    let mut tick = 0u64;
    // `auto` becomes what the world and its n robots would use on this host.
    let wait = opts.wait_of(transport).map(|w| w.resolve(n as usize + 1));
    let elapsed = match wait {
        Some(strategy) => {
            let scope = SwarmScope::new(&opts.swarm_id)?;
            let node = SwarmNode::create(&scope, "bench-world")?;
            let mut world = IceWorld {
                ticks: node.slice_publisher_sized::<RobotSlot, WorldTick>(
                    Service::WorldTick,
                    n as usize,
                )?,
                slots: vec![RobotSlot::default(); n as usize],
                states: node.subscriber::<RobotState>(Service::RobotState)?,
                strategy: opts
                    .world_wait
                    .map_or(strategy, |w| w.resolve(n as usize + 1)),
                n,
                timeout: opts.round_timeout,
                answers: Answers::new(n as usize),
            };
            for robot_id in 0..n {
                children.spawn(
                    spawner,
                    &ChildSpec::FanoutRobot {
                        transport,
                        wait: strategy.to_string(),
                        robot_id,
                        swarm_id: opts.swarm_id.clone(),
                        address: String::new(),
                    },
                )?;
            }
            world.handshake(&mut tick, &mut children)?;
            let elapsed = run_rounds(&mut world, &mut tick, rounds, warmup, &mut samples)?;
            world.finish(tick + 1)?;
            children.reap();
            elapsed
        }
        None => {
            let server = SocketServer::bind(transport, &opts.swarm_id)?;
            let address = server.address()?;
            for robot_id in 0..n {
                children.spawn(
                    spawner,
                    &ChildSpec::FanoutRobot {
                        transport,
                        wait: String::new(),
                        robot_id,
                        swarm_id: opts.swarm_id.clone(),
                        address: address.clone(),
                    },
                )?;
            }
            let streams = server.accept(n as usize, Instant::now() + STARTUP, || {
                children.check_running()
            })?;
            let mut world = SocketWorld::new(streams, n, opts.round_timeout)?;
            let elapsed = run_rounds(&mut world, &mut tick, rounds, warmup, &mut samples)?;
            world.finish(tick + 1)?;
            drop(world);
            children.reap();
            elapsed
        }
    };
    let completed = samples.round_trip.len();
    let breakdown = samples.breakdown();
    Ok(IpcResult {
        transport,
        hunters: n,
        rounds: completed,
        round_trip: Percentiles::of_ns(&mut samples.round_trip),
        one_way: Percentiles::of_ns(&mut samples.one_way),
        rounds_per_s: if elapsed > 0.0 {
            completed as f64 / elapsed
        } else {
            0.0
        },
        warmup_rounds: warmup,
        timeouts: samples.timeouts,
        wait: match (wait, opts.world_wait) {
            (None, _) => "blocking read".to_string(),
            (Some(w), Some(world)) => {
                format!("{w}, world {}", world.resolve(n as usize + 1))
            }
            (Some(w), _) => w.to_string(),
        },
        ratio_to_iceoryx2: None,
        breakdown: Some(breakdown),
    })
}

/// Warm-up, then the measured rounds; returns the measured loop's seconds.
fn run_rounds(
    world: &mut dyn FanoutWorld,
    tick: &mut u64,
    rounds: usize,
    warmup: usize,
    samples: &mut Samples,
) -> Result<f64, BenchError> {
    for _ in 0..warmup {
        *tick += 1;
        world.round(*tick, false, samples)?;
    }
    let start = Instant::now();
    for _ in 0..rounds {
        *tick += 1;
        if !world.round(*tick, true, samples)? {
            samples.timeouts += 1;
        }
    }
    Ok(start.elapsed().as_secs_f64())
}

struct IceWorld {
    ticks: SlicePublisher<RobotSlot, WorldTick>,
    /// The tick's slots, one per robot (their content is not read).
    slots: Vec<RobotSlot>,
    states: TopicSubscriber<RobotState>,
    strategy: hfc_runtime::ipc::WaitStrategy,
    n: u32,
    timeout: Duration,
    /// This round's answers.
    answers: Answers,
}

impl IceWorld {
    /// Sends tick `tick` and notifies; returns the publish timestamp and the time the
    /// sample was delivered (before the notify).
    fn publish(&self, tick: u64, done: bool) -> Result<(u64, u64), BenchError> {
        let sent = monotonic_ns();
        let info = WorldTick {
            header: Header::new(SENDER_WORLD, 0, tick, sent),
            tick,
            robot_count: self.n,
            done: u8::from(done),
            ..WorldTick::default()
        };
        self.ticks.send_quiet(&info, &self.slots)?;
        let delivered = monotonic_ns();
        self.ticks.notify()?;
        Ok((sent, delivered))
    }

    /// Repeats ticks until every robot answered one (the first sample on a new connection
    /// is slow), then drops the stragglers.
    fn handshake(&mut self, tick: &mut u64, children: &mut Children) -> Result<(), BenchError> {
        let give_up = Instant::now() + STARTUP;
        let mut seen = Answers::new(self.n as usize);
        while !seen.all() {
            children.check_running()?;
            if Instant::now() >= give_up {
                let missing = seen.missing();
                return Err(BenchError::Child(format!(
                    "robots did not all answer within {STARTUP:?} ({} silent, first {:?})",
                    missing.len(),
                    &missing[..missing.len().min(8)]
                )));
            }
            *tick += 1;
            self.publish(*tick, false)?;
            self.states.receive_until(
                Instant::now() + Duration::from_millis(10),
                hfc_runtime::ipc::WaitStrategy::Block,
                |s| {
                    seen.mark(s.header.robot_id as usize);
                    Flow::Continue
                },
            )?;
        }
        self.states.receive_until(
            Instant::now() + Duration::from_millis(20),
            hfc_runtime::ipc::WaitStrategy::Block,
            |_| Flow::Continue,
        )?;
        Ok(())
    }
}

impl FanoutWorld for IceWorld {
    fn round(&mut self, tick: u64, measure: bool, out: &mut Samples) -> Result<bool, BenchError> {
        let start = monotonic_ns();
        let (sent, delivered) = self.publish(tick, false)?;
        let notified = monotonic_ns();
        let blocks = blocking_waits();
        let answered = &mut self.answers;
        answered.clear();
        let mark = out.one_way.len();
        let outcome =
            self.states
                .receive_until(Instant::now() + self.timeout, self.strategy, |s| {
                    if s.tick == tick && answered.mark(s.header.robot_id as usize) && measure {
                        out.one_way.push(s.header.timestamp_ns.saturating_sub(sent));
                    }
                    if answered.all() {
                        Flow::Stop
                    } else {
                        Flow::Continue
                    }
                })?;
        let end = monotonic_ns();
        if outcome != hfc_runtime::ipc::WaitOutcome::Done {
            out.one_way.truncate(mark);
            return Ok(false);
        }
        if measure {
            let blocks = blocking_waits() - blocks;
            out.round([start, delivered, notified, end], mark, blocks);
        }
        Ok(true)
    }

    fn finish(&mut self, tick: u64) -> Result<(), BenchError> {
        self.publish(tick, true)?;
        Ok(())
    }
}

struct SocketWorld {
    /// Connections in robot-id order.
    streams: Vec<Box<dyn Stream>>,
    tick: WorldTick,
    slots: Vec<RobotSlot>,
    buf: Vec<u8>,
}

impl SocketWorld {
    /// Orders the accepted connections by the robot id each announces first.
    fn new(
        streams: Vec<Box<dyn Stream>>,
        n: u32,
        timeout: Duration,
    ) -> Result<SocketWorld, BenchError> {
        let mut slots: Vec<Option<Box<dyn Stream>>> = (0..n).map(|_| None).collect();
        let mut buf = Vec::new();
        for mut s in streams {
            s.set_timeout(STARTUP)
                .map_err(BenchError::io("socket timeout"))?;
            let hello: RobotState =
                read_value(&mut *s, &mut buf).map_err(BenchError::io("read a robot's hello"))?;
            let id = hello.header.robot_id as usize;
            match slots.get_mut(id) {
                Some(slot @ None) => *slot = Some(s),
                _ => {
                    return Err(BenchError::Child(format!(
                        "a robot announced id {id} twice or outside 0..{n}"
                    )));
                }
            }
            if let Some(Some(s)) = slots.get(id) {
                s.set_timeout(timeout)
                    .map_err(BenchError::io("socket timeout"))?;
            }
        }
        Ok(SocketWorld {
            streams: slots.into_iter().flatten().collect(),
            tick: WorldTick {
                robot_count: n,
                ..WorldTick::default()
            },
            slots: vec![RobotSlot::default(); n as usize],
            buf,
        })
    }

    fn publish(&mut self, tick: u64, done: bool) -> Result<u64, BenchError> {
        let sent = monotonic_ns();
        self.tick.header = Header::new(SENDER_WORLD, 0, tick, sent);
        self.tick.tick = tick;
        self.tick.done = u8::from(done);
        for s in &mut self.streams {
            write_tick(&mut **s, &self.tick, &self.slots).map_err(BenchError::io("send a tick"))?;
        }
        Ok(sent)
    }
}

impl FanoutWorld for SocketWorld {
    fn round(&mut self, tick: u64, measure: bool, out: &mut Samples) -> Result<bool, BenchError> {
        let start = monotonic_ns();
        let sent = self.publish(tick, false)?;
        let published = monotonic_ns();
        let mark = out.one_way.len();
        for s in &mut self.streams {
            let state: RobotState = read_value(&mut **s, &mut self.buf)
                .map_err(BenchError::io("receive a robot state"))?;
            if state.tick != tick {
                return Err(BenchError::Child(format!(
                    "robot {} answered tick {} for tick {tick}",
                    state.header.robot_id, state.tick
                )));
            }
            if measure {
                out.one_way
                    .push(state.header.timestamp_ns.saturating_sub(sent));
            }
        }
        if measure {
            out.round([start, published, published, monotonic_ns()], mark, 0);
        }
        Ok(true)
    }

    fn finish(&mut self, tick: u64) -> Result<(), BenchError> {
        self.publish(tick, true).map(|_| ())
    }
}

/// The robot child: answers every tick with a state stamped with the tick's receive time,
/// until a `done` tick or [`CHILD_IDLE`] of silence.
pub(crate) fn run_robot(
    transport: Transport,
    wait: Option<hfc_runtime::ipc::WaitStrategy>,
    robot_id: u32,
    swarm_id: &str,
    address: &str,
) -> Result<(), BenchError> {
    let pid = std::process::id();
    let answer = |tick: &WorldTick, received: u64, seq: u64| RobotState {
        header: Header::new(robot_id, 0, seq, received),
        tick: tick.tick,
        iteration: tick.iteration,
        pid,
        ..RobotState::default()
    };
    match wait.or(transport.wait_strategy()) {
        Some(strategy) => {
            let scope = SwarmScope::new(swarm_id)?;
            let node = SwarmNode::create(&scope, &format!("bench-robot-{robot_id}"))?;
            let ticks = node.slice_subscriber::<RobotSlot, WorldTick>(Service::WorldTick)?;
            let states = node.publisher::<RobotState>(Service::RobotState)?;
            let mut seq = 0;
            loop {
                let Some((tick, _slots)) =
                    ticks.receive_latest_until(Instant::now() + CHILD_IDLE, strategy)?
                else {
                    return Ok(());
                };
                let received = monotonic_ns();
                if tick.done != 0 {
                    return Ok(());
                }
                seq += 1;
                states.send(&answer(&tick, received, seq))?;
            }
        }
        None => {
            let mut stream = connect(transport, address, CHILD_IDLE)?;
            let hello = RobotState {
                header: Header::new(robot_id, 0, 0, monotonic_ns()),
                tick: u64::MAX,
                pid,
                ..RobotState::default()
            };
            write_value(&mut *stream, &hello).map_err(BenchError::io("send hello"))?;
            let mut buf = Vec::new();
            let mut seq = 0;
            loop {
                let tick: WorldTick = match read_tick(&mut *stream, &mut buf) {
                    Ok(t) => t,
                    // The world closed the connection or went silent: done.
                    Err(_) => return Ok(()),
                };
                let received = monotonic_ns();
                if tick.done != 0 {
                    return Ok(());
                }
                seq += 1;
                write_value(&mut *stream, &answer(&tick, received, seq))
                    .map_err(BenchError::io("send a robot state"))?;
            }
        }
    }
}

/// The header line of [`table`].
pub fn table_header() -> String {
    format!(
        "{:<14} {:>3} {:>7}  {:>26}  {:>26}  {:>9}  {:>9}\n",
        "transport",
        "N",
        "rounds",
        "round trip p50/p99/p99.9 µs",
        "one way p50/p99/p99.9 µs",
        "rounds/s",
        "p50 ratio"
    )
}

/// One line of [`table`].
pub fn table_row(r: &IpcResult) -> String {
    let rt = &r.round_trip;
    let ow = &r.one_way;
    let ratio = r
        .ratio_to_iceoryx2
        .map_or_else(|| "-".to_string(), |x| format!("{:.2}×", x.round_trip_p50));
    format!(
        "{:<14} {:>3} {:>7}  {:>8.1} {:>8.1} {:>8.1}  {:>8.1} {:>8.1} {:>8.1}  {:>9.0}  {:>9}\n",
        r.transport.name(),
        r.hunters,
        r.rounds,
        rt.p50_us,
        rt.p99_us,
        rt.p999_us,
        ow.p50_us,
        ow.p99_us,
        ow.p999_us,
        r.rounds_per_s,
        ratio
    )
}

/// The results as an aligned text table, one row per result; the ratio column is the round
/// trip p50 divided by iceoryx2's. The rounds' breakdown ([`RoundBreakdown`]) follows.
pub fn table(results: &[IpcResult]) -> String {
    let mut out = table_header();
    for r in results {
        out.push_str(&table_row(r));
    }
    out.push_str(&breakdown_table(results));
    out
}

/// The rounds taken apart ([`RoundBreakdown`]): one row per result that has a breakdown.
pub fn breakdown_table(results: &[IpcResult]) -> String {
    let mut out = format!(
        "\n{:<14} {:>4} {:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}\n",
        "transport",
        "N",
        "wait",
        "round p50",
        "publish",
        "notify",
        "1st wake",
        "last wake",
        "gather",
        "blocks"
    );
    for r in results {
        let Some(b) = &r.breakdown else { continue };
        out.push_str(&format!(
            "{:<14} {:>4} {:<18} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>8.2}\n",
            r.transport.name(),
            r.hunters,
            r.wait,
            r.round_trip.p50_us,
            b.publish_us,
            b.notify_us,
            b.first_wake_us,
            b.last_wake_us,
            b.gather_us,
            b.world_blocks
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(t: Transport, n: u32, p50: f64, rps: f64) -> IpcResult {
        let p = Percentiles {
            p50_us: p50,
            p90_us: p50,
            p99_us: 2.0 * p50,
            p999_us: 3.0 * p50,
            max_us: 4.0 * p50,
        };
        IpcResult {
            transport: t,
            hunters: n,
            rounds: 10,
            round_trip: p,
            one_way: p,
            rounds_per_s: rps,
            warmup_rounds: 1,
            timeouts: 0,
            wait: String::new(),
            ratio_to_iceoryx2: None,
            breakdown: None,
        }
    }

    #[test]
    fn ratios_compare_with_iceoryx2_of_the_same_size() {
        let mut rs = vec![
            result(Transport::Iceoryx2, 4, 10.0, 1000.0),
            result(Transport::Uds, 4, 25.0, 400.0),
            result(Transport::Uds, 16, 50.0, 100.0),
        ];
        add_ratios(&mut rs);
        let r = rs[1].ratio_to_iceoryx2.expect("ratio");
        assert_eq!(r.round_trip_p50, 2.5);
        assert_eq!(r.rounds_per_s, 0.4);
        assert_eq!(rs[0].ratio_to_iceoryx2.map(|r| r.round_trip_p50), Some(1.0));
        assert!(rs[2].ratio_to_iceoryx2.is_none(), "no iceoryx2 at N = 16");
    }

    #[test]
    fn large_swarms_use_fewer_rounds_and_bad_sizes_are_refused() {
        let mut o = IpcBenchOptions::new(vec![4, 64]);
        assert_eq!(o.rounds_for(4), DEFAULT_ROUNDS);
        assert_eq!(o.rounds_for(64), DEFAULT_ROUNDS_LARGE);
        o.rounds = 50;
        assert_eq!(o.rounds_for(64), 50);
        assert!(o.validate().is_ok());
        o.hunters = vec![256, MAX_FANOUT_ROBOTS as u32];
        assert!(o.validate().is_ok(), "no 64-robot cap");
        o.hunters = vec![MAX_FANOUT_ROBOTS as u32 + 1];
        assert!(matches!(o.validate(), Err(BenchError::BadInput(_))));
        o.hunters = vec![0];
        assert!(o.validate().is_err());
    }
}
