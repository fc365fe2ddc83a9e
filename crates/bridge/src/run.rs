//! The bridge's transport: one Zenoh session, one thread per forwarded service reading the
//! local bus and putting on Zenoh, and one thread taking everything of the swarm from Zenoh
//! and injecting it locally. iceoryx2 ports are not `Send`, so each thread has its own node;
//! the two sets of ports that two threads use (the injecting side, and on the world's host
//! the tick export, which the injecting thread also drives after a tick's last remote answer,
//! [`crate::follow`]) each live with their node behind one mutex.

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock, TryLockError};
use std::time::{Duration, Instant};

use iceoryx2::prelude::ZeroCopySend;
use shm_layout::{MapInfo, Obstacle, OracleTarget, RobotSlot, RobotState, Service, WorldTick};
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Locality;

use super::BridgeError;
use super::follow::FollowOn;
use super::hops::{Hop, HopLog, HopSummary, TickMarks};
use super::inbound::{Inbound, LocalParts};
use super::parts::{self, Part, Reassembly};
use super::wire::{self, FORWARDED, Reject, Wire};
use hfc_core::lockstep::DropReason;
use hfc_core::sender::Processes as _;
use hfc_runtime::ipc::{
    ClockWord, Flow, IpcError, OsProcesses, PortOrigin, Sender, SignalHandlingMode, SlicePublisher,
    SliceSubscriber, SwarmNode, SwarmScope, TickClock, TopicPublisher, TopicQos, WaitOutcome,
    WaitStrategy, Wake, monotonic_ns, wait_loop_on,
};
use hfc_runtime::swarm::refusals::RefusalReport;
use hfc_runtime::topics::topic_name;
use shm_layout::header::SENDER_BRIDGE;

/// A service with history (tick, map, oracle) has its newest sample put on Zenoh again when
/// nothing new came for this long: a host that (re)connects gets the current state.
pub const RESEND_AFTER: Duration = Duration::from_millis(200);

/// The largest message the bridge puts on Zenoh's low-latency transport in one piece, which
/// cannot fragment: a batch (65,535 bytes) less room for Zenoh's framing, the key and the
/// attachment. A world tick is 56 + 20·N bytes (20.5 kB at N = 1024); a map has
/// 64 + 20 bytes per obstacle, so a map of more than ~3,200 obstacles is larger and goes out
/// in parts ([`crate::parts`]).
pub const MAX_MESSAGE: usize = 64 * 1024 - 1024;

/// How long a thread waits for traffic before it looks at the stop flag again.
const POLL: Duration = Duration::from_millis(50);

/// The longest a [`TickSpin`] spins for the next tick: with [`TickSpin::Follow`] the
/// spinning thread is Zenoh's receiving thread, and a world step is far shorter.
pub const FOLLOW_MAX: Duration = Duration::from_micros(200);

/// With [`TickSpin::Ahead`], how long before the next tick is due the tick export starts to
/// spin: more than a vCPU's wake-up from its timer and the ticks' jitter.
pub const AHEAD_LEAD: Duration = Duration::from_micros(60);

/// With [`TickSpin::Ahead`], the longest interval between ticks that is spun ahead of (a
/// paced swarm waits far longer, and is not spun for).
pub const AHEAD_MAX_INTERVAL: Duration = Duration::from_millis(1);

/// How to run a bridge.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    pub scope: SwarmScope,
    /// Zenoh endpoints to listen on (`tcp/ADDR:PORT`).
    pub listen: Vec<String>,
    /// Zenoh endpoints of other bridges (or a router) to connect to, retried until they
    /// answer.
    pub connect: Vec<String>,
    /// How the export threads wait for local samples.
    pub wait: WaitStrategy,
    /// What runs on this host: decides what is taken from the network ([`crate::inbound`]).
    pub local: LocalParts,
    /// Zenoh configuration entries set after the bridge's own (`key`, JSON5 value), e.g.
    /// `("transport/unicast/lowlatency", "true")`: for tuning without a rebuild.
    pub zenoh_overrides: Vec<(String, String)>,
    /// Where messages from Zenoh are injected.
    pub inject_in: InjectIn,
    /// What wakes the bridge's bus side ([`WakeBy`]).
    pub wake_by: WakeBy,
    /// On the world's host: who spins for the next tick, where the wait strategy allows a
    /// spin ([`TickSpin`]).
    pub tick_spin: TickSpin,
}

/// What a bridge forwarded, by service name tail, and what it refused, by reason.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct BridgeStats {
    /// Local samples put on Zenoh (first puts, not resends).
    pub exported: BTreeMap<String, u64>,
    /// Zenoh messages injected on the local bus.
    pub injected: BTreeMap<String, u64>,
    /// Zenoh messages refused, by [`Reject`] reason.
    pub rejected: BTreeMap<String, u64>,
    /// Local samples not exported because the bridge had injected them itself.
    pub loops_prevented: u64,
    /// Local samples not exported because a process outside the swarm published them.
    pub strangers_not_exported: u64,
    /// Local samples put on Zenoh in parts because the low-latency transport cannot carry
    /// them whole (`MAX_MESSAGE`), by service.
    pub split: BTreeMap<String, u64>,
    /// Split messages from Zenoh dropped because a part was missing or out of place.
    pub parts_dropped: u64,
    /// World's host: ticks taken by a spin for the next tick ([`TickSpin`]).
    pub followed: u64,
    /// World's host: spins for the next tick that ended without it (the window passed, or
    /// another thread took it).
    pub not_followed: u64,
    /// Per-hop times by `<service>/<hop>` ([`crate::hops`]).
    pub hops: BTreeMap<String, HopSummary>,
}

struct Shared {
    scope: SwarmScope,
    session: zenoh::Session,
    stop: Arc<AtomicBool>,
    wait: WaitStrategy,
    local: LocalParts,
    bridge_id: u64,
    /// Zenoh's low-latency transport is configured: messages above [`MAX_MESSAGE`] go in parts.
    lowlatency: bool,
    wake_by: WakeBy,
    /// On a robots' host with [`WakeBy::Clock`]: the tick clock this bridge ticks for the
    /// local robots, as a world does on its host ([`HostClock`]).
    host_clock: Option<HostClock>,
    /// Per forwarded service, the origin of this bridge's injecting port, once it exists.
    injectors: [OnceLock<PortOrigin>; FORWARDED.len()],
    /// World's host: the world's tick clock, once the tick export opened it ([`TickWake`]).
    world_clock: OnceLock<TickClock>,
    /// World's host: the newest tick came from the clock's world, so its tick word is raised
    /// for every tick.
    ticks_on_clock: AtomicBool,
    /// World's host: the tick export's ports, made by its thread ([`TickOut`]).
    tick_out: Mutex<Option<TickOutCell>>,
    /// World's host with a [`TickSpin`] other than off: how a thread may wait for the next
    /// tick (the bridge's wait strategy, resolved for this host's processes).
    follow_wait: Option<WaitStrategy>,
    tick_spin: TickSpin,
    follow: Mutex<FollowOn>,
    stats: Mutex<BridgeStats>,
    hops: Mutex<HopLog>,
    marks: Mutex<TickMarks>,
}

impl Shared {
    fn count(&self, f: impl FnOnce(&mut BridgeStats)) {
        if let Ok(mut s) = self.stats.lock() {
            f(&mut s);
        }
    }
    fn hop(&self, service: &str, hop: Hop, from_ns: u64, to_ns: u64) {
        if let Ok(mut h) = self.hops.lock() {
            h.record(service, hop, from_ns, to_ns);
        }
    }
    fn marks<R>(&self, f: impl FnOnce(&mut TickMarks) -> R) -> Option<R> {
        self.marks.lock().ok().map(|mut m| f(&mut m))
    }
    fn follow<R>(&self, f: impl FnOnce(&mut FollowOn) -> R) -> Option<R> {
        self.follow.lock().ok().map(|mut m| f(&mut m))
    }
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

fn index_of(service: Service) -> usize {
    FORWARDED.iter().position(|s| *s == service).unwrap_or(0)
}

pub(crate) fn zenoh_err(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> BridgeError {
    let what = what.into();
    move |e| BridgeError::Zenoh {
        what,
        reason: e.to_string(),
    }
}

fn zenoh_config(opts: &BridgeOptions) -> Result<zenoh::Config, BridgeError> {
    session_config(&opts.listen, &opts.connect, &opts.zenoh_overrides)
}

/// A bridge's Zenoh configuration: peer mode, only the endpoints given, then `overrides`.
pub(crate) fn session_config(
    listen: &[String],
    connect: &[String],
    overrides: &[(String, String)],
) -> Result<zenoh::Config, BridgeError> {
    let mut c = zenoh::Config::default();
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| BridgeError::Config {
                key: key.to_string(),
                value: value.clone(),
                reason: e.to_string(),
            })
    };
    set("mode", "\"peer\"".into())?;
    // Only the endpoints given: no multicast discovery on whatever network the host has.
    set("scouting/multicast/enabled", "false".into())?;
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    set("listen/endpoints", list(listen))?;
    set("connect/endpoints", list(connect))?;
    // Zenoh's low-latency transport: a put writes to the socket on the calling thread
    // instead of waking Zenoh's transmit thread, one thread wake-up less per message and
    // direction (BENCHMARKS.md, "Across hosts", `swarm bench bridge` and `bridge-floor`).
    // It has no QoS (priorities) and cannot fragment: larger messages go in parts
    // ([`MAX_MESSAGE`], [`crate::parts`]). Every bridge of a swarm must agree on it;
    // `HFC_BRIDGE_ZENOH='transport/unicast/lowlatency=false;transport/unicast/qos/enabled=true'`
    // gives Zenoh's default transport.
    set("transport/unicast/lowlatency", "true".into())?;
    set("transport/unicast/qos/enabled", "false".into())?;
    // A peer that is not up yet, or a cut link, is retried forever (zenoh's peer default:
    // every 1 s, backing off to 4 s).
    for (key, value) in overrides {
        set(key, value.clone())?;
    }
    Ok(c)
}

/// Run a bridge until `stop` is set (or a thread fails); returns what it forwarded.
pub fn run_bridge(opts: &BridgeOptions, stop: Arc<AtomicBool>) -> Result<BridgeStats, BridgeError> {
    let config = zenoh_config(opts)?;
    let lowlatency = config
        .get_json("transport/unicast/lowlatency")
        .is_ok_and(|v| v.trim() == "true");
    let session = zenoh::open(config)
        .wait()
        .map_err(zenoh_err("opening the session"))?;
    let bridge_id = (u64::from(std::process::id()) << 32) ^ hfc_runtime::ipc::monotonic_ns();
    let shared = Arc::new(Shared {
        scope: opts.scope.clone(),
        session: session.clone(),
        stop,
        wait: opts.wait,
        local: opts.local.clone(),
        bridge_id,
        lowlatency,
        wake_by: opts.wake_by,
        host_clock: HostClock::make(opts),
        injectors: Default::default(),
        world_clock: OnceLock::new(),
        ticks_on_clock: AtomicBool::new(false),
        tick_out: Mutex::new(None),
        tick_spin: opts.tick_spin,
        follow_wait: (opts.tick_spin != TickSpin::Off && opts.local.world).then(|| {
            // This host's processes: its robots, the world and the bridge.
            opts.wait.resolve(opts.local.robots.len() + 2)
        }),
        follow: Mutex::new(FollowOn::default()),
        stats: Mutex::new(BridgeStats::default()),
        hops: Mutex::new(HopLog::default()),
        marks: Mutex::new(TickMarks::default()),
    });
    let mut threads = Vec::new();
    // Out goes only what another host takes (`crate::inbound`): from the world's host the
    // world's services, from a robots' host its robots' states.
    let exported = FORWARDED
        .into_iter()
        .filter(|s| (*s == Service::RobotState) != opts.local.world);
    for service in exported {
        let s = shared.clone();
        let name = format!("bridge-out-{}", index_of(service));
        let spawned = std::thread::Builder::new()
            .name(name.clone())
            .spawn(move || match service {
                Service::WorldTick => export_tick(&s),
                Service::RobotState => export_fixed::<RobotState>(&s, service),
                Service::OracleTarget => export_fixed::<OracleTarget>(&s, service),
                _ => export_map(&s),
            });
        threads.push((name, spawned));
    }
    {
        let s = shared.clone();
        let inject_in = opts.inject_in;
        let spawned = std::thread::Builder::new()
            .name("bridge-in".into())
            .spawn(move || import(s, inject_in));
        threads.push(("bridge-in".into(), spawned));
    }
    let mut first_error = None;
    let mut handles = Vec::new();
    for (name, spawned) in threads {
        match spawned {
            Ok(h) => handles.push((name, h)),
            Err(e) => {
                shared.stop.store(true, Ordering::SeqCst);
                first_error.get_or_insert(BridgeError::Thread {
                    name,
                    reason: e.to_string(),
                });
            }
        }
    }
    for (name, h) in handles {
        let outcome = h.join();
        let failed = match outcome {
            Ok(Ok(())) => None,
            Ok(Err(e)) => Some(e),
            Err(_) => Some(BridgeError::Thread {
                name,
                reason: "panicked".into(),
            }),
        };
        if let Some(e) = failed {
            // One direction down means the bridge is broken: stop the others too.
            shared.stop.store(true, Ordering::SeqCst);
            first_error.get_or_insert(e);
        }
    }
    let _ = session.close().wait();
    if let Some(c) = &shared.host_clock {
        c.remove(&shared.scope);
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    let mut stats = shared.stats.lock().map(|s| s.clone()).unwrap_or_default();
    stats.hops = shared.hops.lock().map(|h| h.summary()).unwrap_or_default();
    Ok(stats)
}

fn node(shared: &Shared, name: &str) -> Result<SwarmNode, BridgeError> {
    Ok(SwarmNode::create_with_signal_handling(
        &shared.scope,
        name,
        SignalHandlingMode::Disabled,
    )?)
}

fn declare_publisher(
    shared: &Shared,
    service: Service,
) -> Result<zenoh::pubsub::Publisher<'static>, BridgeError> {
    let key = wire::key_of(shared.scope.swarm_id(), service)?;
    declare_publisher_on(&shared.session, key)
}

/// A publisher with the bridge's settings on `key`.
pub(crate) fn declare_publisher_on(
    session: &zenoh::Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, BridgeError> {
    session
        .declare_publisher(key.clone())
        // Never wait on a slow or cut link: a lost tick is resent, a lost state is a miss.
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(zenoh_err(format!("publisher on {key}")))
}

/// Puts `bytes` with this bridge's attachment (send time `sent_ns`); on the low-latency
/// transport a message over [`MAX_MESSAGE`] goes as consecutive parts ([`crate::parts`]),
/// counted in [`BridgeStats::split`].
fn put_checked(
    shared: &Shared,
    publisher: &zenoh::pubsub::Publisher<'static>,
    service: Service,
    bytes: &[u8],
    sent_ns: u64,
) {
    // A put fails only when the session is closing; the stop flag ends the loop then.
    if !shared.lowlatency || bytes.len() <= MAX_MESSAGE {
        let a = wire::attachment(shared.bridge_id, sent_ns);
        let _ = publisher.put(bytes.to_vec()).attachment(&a[..]).wait();
        return;
    }
    let count = bytes.len().div_ceil(MAX_MESSAGE) as u32;
    for (index, part) in parts::split(bytes, MAX_MESSAGE).enumerate() {
        let a = wire::part_attachment(shared.bridge_id, sent_ns, index as u32, count);
        if publisher
            .put(part.to_vec())
            .attachment(&a[..])
            .wait()
            .is_err()
        {
            return;
        }
    }
    shared.count(|s| *s.split.entry(topic_name(service)).or_default() += 1);
}

/// Ignores a wait interrupted by a signal (the stop flag decides).
fn tolerate_interrupt<T>(r: Result<T, IpcError>) -> Result<Option<T>, BridgeError> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(IpcError::Interrupted { .. }) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

fn export_fixed<T>(shared: &Shared, service: Service) -> Result<(), BridgeError>
where
    T: Wire + Debug + ZeroCopySend + 'static,
{
    let node = node(shared, &format!("bridge-out-{}", index_of(service)))?;
    let sub = node.subscriber::<T>(service)?;
    // The robots' pid by robot id, as their states name them (for `HostClock::all_count`).
    let mut speakers: BTreeMap<u32, u32> = BTreeMap::new();
    export_loop(shared, service, |deadline, on_sample| {
        // The answer word of the clock this bridge ticks, while every local robot raises it.
        let answers = match (service, &shared.host_clock) {
            (Service::RobotState, Some(c)) if c.all_count(&shared.local.robots, &speakers) => {
                Some(c.clock.answers())
            }
            _ => None,
        };
        sub.receive_until_from_on(deadline, shared.wait, answers, |v, from| {
            if let Some(pid) = from.pid {
                speakers.insert(v.header().robot_id, pid);
            }
            let sent = Sent {
                ns: v.header().timestamp_ns,
                tick: v.tick(),
            };
            on_sample(wire::to_bytes(v), from, sent)
        })
    })?;
    drop(sub);
    drop(node);
    Ok(())
}

fn export_tick(shared: &Shared) -> Result<(), BridgeError> {
    let service = Service::WorldTick;
    let node = node(shared, &format!("bridge-out-{}", index_of(service)))?;
    let sub = node.slice_subscriber::<RobotSlot, WorldTick>(service)?;
    let out = Exporter::new(shared, service)?;
    if let Ok(mut slot) = shared.tick_out.lock() {
        *slot = Some(TickOutCell(TickOut {
            out,
            sub,
            sender: None,
            newest: None,
            interval_ns: None,
            _node: node,
        }));
    }
    let name = topic_name(service);
    let mut wake = TickWake::new(shared);
    let mut result = Ok(());
    while !shared.stopped() && result.is_ok() {
        wake.retry_open(shared);
        let deadline = Instant::now() + POLL;
        let poll = || with_tick_out(shared, |t| t.poll(shared)).unwrap_or(Ok(false));
        let round = match wake.word(shared) {
            // Sleeps on the world's tick word, polling (behind the lock) each time it moves:
            // the injecting thread may have taken the tick already ([`follow_on`]).
            Some(word) => spin_ahead(shared, word, &name, &poll).and_then(|done| {
                if done {
                    return Ok(());
                }
                wait_loop_on(Wake::Clock(word), &name, deadline, shared.wait, poll).map(|_| ())
            }),
            // Waits on the listener holding the lock: the injecting thread follows only ticks
            // on the clock.
            None => with_tick_out(shared, |t| t.receive_until(shared, deadline)).unwrap_or(Ok(())),
        };
        result = tolerate_interrupt(round).map(|_| ());
        let sender = with_tick_out(shared, |t| {
            // The newest again if nothing new came for a while.
            t.out.flush(shared);
            t.sender
        });
        wake.saw_sender(shared, sender.flatten());
    }
    let taken = shared.tick_out.lock().ok().and_then(|mut t| t.take());
    if let Some(TickOutCell(t)) = taken {
        t.out.finish(shared);
        // The ports, then the node, on this thread.
        drop(t);
    }
    result
}

/// Runs `f` on the tick export's ports, if they are still there (they are taken at the stop).
fn with_tick_out<R>(shared: &Shared, f: impl FnOnce(&mut TickOut) -> R) -> Option<R> {
    let mut g = shared.tick_out.lock().ok()?;
    g.as_mut().map(|TickOutCell(t)| f(t))
}

/// The world's host's tick export: its ports and its Zenoh side. The tick export thread uses
/// them, and so does the injecting thread after a tick's last remote answer
/// ([`follow_on`]): both take ticks from the one subscriber, behind one lock, so each tick is
/// put once whichever thread finds it.
struct TickOut {
    out: Exporter,
    sub: SliceSubscriber<RobotSlot, WorldTick>,
    /// The pid of the newest tick's publisher.
    sender: Option<u32>,
    /// The newest tick taken and its publish time, and the time since the one before it
    /// (when that was the tick before), for [`TickSpin::Ahead`].
    newest: Option<(u64, u64)>,
    interval_ns: Option<u64>,
    // Held for the subscriber, which is made from it; dropped last.
    _node: SwarmNode,
}

/// [`TickOut`] behind its mutex.
struct TickOutCell(TickOut);

// SAFETY: as for `Exclusive`: a `TickOut` owns its node and the subscriber made from it, and
// it is reached only through `Shared::tick_out`'s mutex (and moved out of it only to be
// dropped), so the non-atomic reference counts between them are never touched by two threads
// at once.
unsafe impl Send for TickOutCell {}

impl TickOut {
    /// Takes every queued tick without waiting and puts the newest of this swarm's on Zenoh
    /// (or the newest again when due): whether a new one was put.
    fn poll(&mut self, shared: &Shared) -> Result<bool, IpcError> {
        let (out, sender) = (&mut self.out, &mut self.sender);
        let mut taken = None;
        // Every queued tick is offered, oldest first; the export keeps the newest eligible
        // one (in lock-step there is one at a time).
        self.sub.drain_from(|t, slots, from| {
            if out.offer(shared, &tick_bytes(t, slots), from, tick_sent(t), sender) == Flow::Stop {
                taken = Some((t.tick, slots.len(), t.header.timestamp_ns));
            }
            Flow::Continue
        })?;
        Ok(self.flush_taken(shared, taken))
    }

    /// Waits on the tick service's listener until a tick of this swarm's is taken (or
    /// `deadline`), then puts it.
    fn receive_until(&mut self, shared: &Shared, deadline: Instant) -> Result<(), IpcError> {
        let (out, sender) = (&mut self.out, &mut self.sender);
        let mut taken = None;
        self.sub
            .receive_until_from(deadline, shared.wait, |t, slots, from| {
                let flow = out.offer(shared, &tick_bytes(t, slots), from, tick_sent(t), sender);
                if flow == Flow::Stop {
                    taken = Some((t.tick, slots.len(), t.header.timestamp_ns));
                }
                flow
            })?;
        self.flush_taken(shared, taken);
        Ok(())
    }

    fn flush_taken(&mut self, shared: &Shared, taken: Option<(u64, usize, u64)>) -> bool {
        let put = self.out.flush(shared);
        if put && let Some((tick, robots, published_ns)) = taken {
            shared.follow(|f| f.tick_exported(tick, robots, &shared.local.robots));
            self.interval_ns = self
                .newest
                .filter(|(t, _)| t.wrapping_add(1) == tick)
                .and_then(|(_, ns)| published_ns.checked_sub(ns));
            self.newest = Some((tick, published_ns));
        }
        put
    }

    /// When the next tick is due, if the last two came one after the other, close enough
    /// ([`AHEAD_MAX_INTERVAL`]) for a spin to pay.
    fn next_due_ns(&self) -> Option<u64> {
        let (_, at) = self.newest?;
        self.interval_ns
            .filter(|i| *i <= AHEAD_MAX_INTERVAL.as_nanos() as u64)
            .map(|i| at + i)
    }
}

fn tick_bytes(t: &WorldTick, slots: &[RobotSlot]) -> Vec<u8> {
    wire::tick_to_bytes(t, slots)
}

fn tick_sent(t: &WorldTick) -> Sent {
    Sent {
        ns: t.header.timestamp_ns,
        tick: Some(t.tick),
    }
}

/// After the last remote answer to a tick was injected on the world's host
/// ([`crate::follow`]): spins on the world's tick word for the bridge's spin window and puts
/// the next tick from this thread, saving the tick export thread's wake-up. Spins only
/// where the bridge's wait strategy would (a [`WaitStrategy::SpinWhileIdle`] bridge while
/// the world sees the host idle), at most [`FOLLOW_MAX`]; a tick that comes later is the
/// export thread's, which sleeps on the same word.
fn follow_on(shared: &Shared) -> Result<(), BridgeError> {
    let (Some(wait), Some(clock)) = (shared.follow_wait, shared.world_clock.get()) else {
        return Ok(());
    };
    if !shared.ticks_on_clock.load(Ordering::SeqCst) {
        return Ok(());
    }
    let word = clock.tick();
    let Some(window) = follow_window(wait, word) else {
        return Ok(());
    };
    let name = topic_name(Service::WorldTick);
    let mut followed = false;
    let polled = wait_loop_on(
        Wake::Clock(word),
        &name,
        Instant::now() + window,
        WaitStrategy::Spin,
        || match shared.tick_out.try_lock() {
            Ok(mut g) => match g.as_mut() {
                Some(TickOutCell(t)) => {
                    followed = t.poll(shared)?;
                    Ok(followed)
                }
                None => Ok(true),
            },
            // The export thread has the ports: it is taking the tick.
            Err(TryLockError::WouldBlock) | Err(TryLockError::Poisoned(_)) => Ok(true),
        },
    );
    shared.count(|s| {
        if followed {
            s.followed += 1;
        } else {
            s.not_followed += 1;
        }
    });
    tolerate_interrupt(polled).map(|_| ())
}

/// With [`TickSpin::Ahead`]: sleeps on the tick word until [`AHEAD_LEAD`] before the next
/// tick is due (the last tick's publish time plus the interval before it), then spins on it
/// for [`AHEAD_LEAD`] and the bridge's spin window, so that the tick finds this thread (and
/// its vCPU) awake; true if a tick was put. Only where [`follow_window`] allows a spin.
fn spin_ahead(
    shared: &Shared,
    word: ClockWord<'_>,
    name: &str,
    poll: &dyn Fn() -> Result<bool, IpcError>,
) -> Result<bool, IpcError> {
    let (TickSpin::Ahead, Some(wait)) = (shared.tick_spin, shared.follow_wait) else {
        return Ok(false);
    };
    let Some(window) = follow_window(wait, word) else {
        return Ok(false);
    };
    let Some(due) = with_tick_out(shared, |t| t.next_due_ns()).flatten() else {
        return Ok(false);
    };
    let lead = AHEAD_LEAD.as_nanos() as u64;
    let now = monotonic_ns();
    if let Some(until) = due.saturating_sub(lead).checked_sub(now).filter(|d| *d > 0) {
        let slept = wait_loop_on(
            Wake::Clock(word),
            name,
            Instant::now() + Duration::from_nanos(until),
            WaitStrategy::Block,
            poll,
        )?;
        if slept == WaitOutcome::Done {
            return Ok(true);
        }
    }
    let spun = wait_loop_on(
        Wake::Clock(word),
        name,
        Instant::now() + (AHEAD_LEAD + window).min(FOLLOW_MAX),
        WaitStrategy::Spin,
        poll,
    )?;
    shared.count(|s| {
        if spun == WaitOutcome::Done {
            s.followed += 1;
        } else {
            s.not_followed += 1;
        }
    });
    Ok(spun == WaitOutcome::Done)
}

/// How long the injecting thread may spin for the next tick under `wait` ([`follow_on`]):
/// never for a blocking strategy, or for [`WaitStrategy::SpinWhileIdle`] while `word`'s clock
/// says the host has other work.
fn follow_window(wait: WaitStrategy, word: ClockWord<'_>) -> Option<Duration> {
    match wait {
        WaitStrategy::Spin => Some(FOLLOW_MAX),
        WaitStrategy::SpinThenBlock { spin } => Some(spin.min(FOLLOW_MAX)),
        WaitStrategy::SpinWhileIdle { spin } if word.host_idle() => Some(spin.min(FOLLOW_MAX)),
        _ => None,
    }
    .filter(|w| !w.is_zero())
}

/// How the world's host's tick export is woken: by the tick clock's tick word, which the
/// world raises after each tick with one futex broadcast for all its sleepers
/// (`hfc_runtime::ipc::clock`), instead of iceoryx2's listener, whose notification is a
/// datagram to this thread and whose wait is several system calls (BENCHMARKS.md, "Across
/// hosts", the hop "world → bridge"). As a robot does, the bridge sleeps on the clock only
/// while the ticks come from the clock's own world (`world_pid`); a world without the file,
/// or of another build, is waited for on the listener. The clock, once open, is the bridge's
/// ([`Shared`]'s `world_clock`), for the injecting thread's [`follow_on`] too.
struct TickWake {
    /// The pid of the last tick's publisher.
    sender: Option<u32>,
    tries: u32,
    /// [`WakeBy::Clock`] on the world's host.
    enabled: bool,
}

impl TickWake {
    /// Attempts to open the clock after the first tick, when the world that makes it is up.
    const TRIES: u32 = 16;

    fn new(shared: &Shared) -> Self {
        let enabled = shared.local.world && shared.wake_by == WakeBy::Clock;
        let wake = TickWake {
            sender: None,
            tries: 0,
            enabled,
        };
        wake.open(shared);
        wake
    }

    fn open(&self, shared: &Shared) {
        if self.enabled
            && shared.world_clock.get().is_none()
            && let Some(c) = TickClock::open(&shared.scope)
        {
            let _ = shared.world_clock.set(c);
        }
    }

    fn retry_open(&mut self, shared: &Shared) {
        if self.enabled
            && shared.world_clock.get().is_none()
            && self.sender.is_some()
            && self.tries < Self::TRIES
        {
            self.tries += 1;
            self.open(shared);
        }
    }

    fn saw_sender(&mut self, shared: &Shared, pid: Option<u32>) {
        if pid.is_some() {
            self.sender = pid;
        }
        shared
            .ticks_on_clock
            .store(self.word(shared).is_some(), Ordering::SeqCst);
    }

    fn word<'a>(&self, shared: &'a Shared) -> Option<ClockWord<'a>> {
        shared
            .world_clock
            .get()
            .filter(|c| self.sender.is_some_and(|p| p == c.world_pid()))
            .map(TickClock::tick)
    }
}

/// Whether a local sample's publisher belongs to this swarm (under a launcher, one of its
/// children: [`OsProcesses`]), remembered per publisher port: a port's process never
/// changes, and asking `/proc` for every sample cost ~20 µs of each hop.
struct Eligible {
    procs: OsProcesses,
    known: Vec<(PortOrigin, bool)>,
}

impl Eligible {
    /// More ports than a service ever has: the memory starts over when it is reached.
    const MAX_KNOWN: usize = 256;

    fn new() -> Self {
        Eligible {
            procs: OsProcesses::of_this_process(),
            known: Vec::new(),
        }
    }

    fn eligible(&mut self, from: Sender) -> bool {
        if let Some((_, ok)) = self.known.iter().find(|(o, _)| *o == from.origin) {
            return *ok;
        }
        // A publisher whose process is unknown (it left before it was looked up) is not
        // remembered: it may be looked up on its next sample.
        let Some(pid) = from.pid else {
            return false;
        };
        let ok = self.procs.eligible(pid);
        if self.known.len() >= Self::MAX_KNOWN {
            self.known.clear();
        }
        self.known.push((from.origin, ok));
        ok
    }
}

/// A local sample's send time (its header's) and the tick it is of or answers.
#[derive(Debug, Clone, Copy)]
struct Sent {
    ns: u64,
    tick: Option<u64>,
}

/// A local sample taken for export: its wire bytes, send time and when the bridge had it.
struct Fresh {
    bytes: Vec<u8>,
    sent: Sent,
    got_ns: u64,
}

/// The Zenoh side of one exported service: its publisher, which local samples may leave the
/// host (only this swarm's own processes' samples, never what this bridge injected), and the
/// newest put, which for a service with history goes out again after [`RESEND_AFTER`] of
/// silence. Times the hops [`Hop::BusToBridge`], [`Hop::Encode`] and [`Hop::PutCall`] (and
/// the cross-direction ones of [`TickMarks`]).
struct Exporter {
    service: Service,
    idx: usize,
    name: String,
    publisher: zenoh::pubsub::Publisher<'static>,
    resend: bool,
    latest: Option<Vec<u8>>,
    last_put: Instant,
    // Only what this swarm's own processes publish leaves the host: under a launcher, its
    // children (`hfc_runtime::ipc::OsProcesses`); a stranger's sample is not exported.
    procs: Eligible,
    /// The sample taken in this round, if any.
    fresh: Option<Fresh>,
    /// Samples of this round not exported because this bridge had injected them.
    looped: u64,
}

impl Exporter {
    fn new(shared: &Shared, service: Service) -> Result<Self, BridgeError> {
        Ok(Exporter {
            service,
            idx: index_of(service),
            name: topic_name(service),
            publisher: declare_publisher(shared, service)?,
            resend: TopicQos::for_service(service).history > 0,
            latest: None,
            last_put: Instant::now(),
            procs: Eligible::new(),
            fresh: None,
            looped: 0,
        })
    }

    /// A local sample (its wire bytes, sender and send time) offered for export:
    /// [`Flow::Stop`] if it is taken (the newest taken in a round is put), and its sender's
    /// pid noted in `sender`.
    fn offer(
        &mut self,
        shared: &Shared,
        v: &[u8],
        from: Sender,
        sent: Sent,
        sender: &mut Option<u32>,
    ) -> Flow {
        let got_ns = monotonic_ns();
        if from.pid.is_some() {
            *sender = from.pid;
        }
        if !self.procs.eligible(from) {
            shared.count(|s| s.strangers_not_exported += 1);
            return Flow::Continue;
        }
        // Read per sample: the injecting port may appear while this thread waits.
        let own = shared.injectors[self.idx].get().copied();
        if wire::export_local(from.origin, own) {
            self.fresh = Some(Fresh {
                bytes: v.to_vec(),
                sent,
                got_ns,
            });
            Flow::Stop
        } else {
            self.looped += 1;
            Flow::Continue
        }
    }

    fn put(&self, shared: &Shared, v: &[u8]) -> u64 {
        let sent_ns = monotonic_ns();
        put_checked(shared, &self.publisher, self.service, v, sent_ns);
        sent_ns
    }

    /// Ends a round: puts the sample taken, or else the newest again when it is due; whether
    /// a new sample was put.
    fn flush(&mut self, shared: &Shared) -> bool {
        if self.looped > 0 {
            let looped = std::mem::take(&mut self.looped);
            shared.count(|s| s.loops_prevented += looped);
        }
        if let Some(f) = self.fresh.take() {
            let put_ns = self.put(shared, &f.bytes);
            let done_ns = monotonic_ns();
            shared.hop(&self.name, Hop::BusToBridge, f.sent.ns, f.got_ns);
            shared.hop(&self.name, Hop::Encode, f.got_ns, put_ns);
            shared.hop(&self.name, Hop::PutCall, put_ns, done_ns);
            if let Some(tick) = f.sent.tick {
                cross_direction_hops(shared, self.service, tick, f.sent.ns);
            }
            self.latest = Some(f.bytes);
            self.last_put = Instant::now();
            shared.count(|s| *s.exported.entry(self.name.clone()).or_default() += 1);
            true
        } else {
            if self.resend
                && let Some(v) = &self.latest
                && self.last_put.elapsed() >= RESEND_AFTER
            {
                self.put(shared, v);
                self.last_put = Instant::now();
            }
            false
        }
    }

    /// At the stop: the last tick (the hunt's `done`) must reach hosts that missed it.
    fn finish(&self, shared: &Shared) {
        if self.resend
            && let Some(v) = &self.latest
        {
            self.put(shared, v);
        }
    }
}

/// Puts on Zenoh what `receive` hands over (a sample's wire bytes, its sender and send time)
/// through an [`Exporter`], until the stop flag.
fn export_loop(
    shared: &Shared,
    service: Service,
    mut receive: impl FnMut(
        Instant,
        &mut dyn FnMut(&[u8], Sender, Sent) -> Flow,
    ) -> Result<WaitOutcome, IpcError>,
) -> Result<(), BridgeError> {
    let mut out = Exporter::new(shared, service)?;
    let mut sender = None;
    while !shared.stopped() {
        tolerate_interrupt(receive(Instant::now() + POLL, &mut |v, from, sent| {
            out.offer(shared, v, from, sent, &mut sender)
        }))?;
        out.flush(shared);
    }
    out.finish(shared);
    Ok(())
}

/// The hops that span both directions, as a local sample of `tick` sent at `sent_ns` is
/// exported: on the world's host a new tick closes the previous one's bridged round trip; on
/// a robots' host a robot's state times its turnaround from the tick's injection.
fn cross_direction_hops(shared: &Shared, service: Service, tick: u64, sent_ns: u64) {
    match service {
        Service::WorldTick => {
            if let Some(Some((published, last_in))) =
                shared.marks(|m| m.tick_exported(tick, sent_ns))
            {
                shared.hop(
                    &topic_name(service),
                    Hop::BridgedRoundTrip,
                    published,
                    last_in,
                );
            }
        }
        Service::RobotState => {
            if let Some(Some(injected)) = shared.marks(|m| m.injected_at(tick)) {
                shared.hop(
                    &topic_name(service),
                    Hop::RobotTurnaround,
                    injected,
                    sent_ns,
                );
            }
        }
        _ => {}
    }
}

fn export_map(shared: &Shared) -> Result<(), BridgeError> {
    let idx = index_of(Service::Map);
    let node = node(shared, &format!("bridge-out-{idx}"))?;
    let sub = node.slice_subscriber::<Obstacle, MapInfo>(Service::Map)?;
    let publisher = declare_publisher(shared, Service::Map)?;
    let mut latest: Option<Vec<u8>> = None;
    let mut last_put = Instant::now();
    let mut procs = Eligible::new();
    while !shared.stopped() {
        let got = tolerate_interrupt(sub.receive_latest_admitted_until(
            Instant::now() + POLL,
            shared.wait,
            |_, _, from| {
                procs.eligible(from) && shared.injectors[idx].get().copied() != Some(from.origin)
            },
        ))?
        .flatten();
        if let Some((info, obstacles)) = got {
            latest = Some(wire::map_to_bytes(&info, &obstacles));
            shared.count(|s| *s.exported.entry(topic_name(Service::Map)).or_default() += 1);
        } else if last_put.elapsed() < RESEND_AFTER {
            continue;
        }
        if let Some(bytes) = &latest {
            put_checked(shared, &publisher, Service::Map, bytes, monotonic_ns());
            last_put = Instant::now();
        }
    }
    Ok(())
}

/// The bus side of injection: one lazily made publisher per service (a host that never
/// hears of a remote world never opens a tick publisher, so the world's capacity is intact).
/// The tick and map publishers are sized by the first sample injected (the swarm's size, the
/// map's obstacle count), as the world sizes its own.
struct Injectors {
    tick: Option<SlicePublisher<RobotSlot, WorldTick>>,
    state: Option<TopicPublisher<RobotState>>,
    oracle: Option<TopicPublisher<OracleTarget>>,
    map: Option<SlicePublisher<Obstacle, MapInfo>>,
}

fn inject_fixed<T>(
    shared: &Shared,
    node: &SwarmNode,
    slot: &mut Option<TopicPublisher<T>>,
    service: Service,
    value: &T,
) -> Result<(), BridgeError>
where
    T: Wire + Debug + ZeroCopySend + 'static,
{
    if slot.is_none() {
        let p = node.publisher::<T>(service)?;
        // Known to the export thread before the first injected sample can reach it.
        let _ = shared.injectors[index_of(service)].set(p.origin());
        *slot = Some(p);
    }
    if let Some(p) = slot {
        p.send(value)?;
    }
    Ok(())
}

/// `sample` if the injecting port (sized by the first sample) can carry its slice: a tick of
/// another team size or a map of another obstacle count than the first is refused.
fn fits<T, H, V>(
    port: &Option<SlicePublisher<T, H>>,
    sample: (V, Vec<T>),
) -> Result<(V, Vec<T>), Reject>
where
    T: Debug + Copy + ZeroCopySend + 'static,
    H: Debug + Copy + Default + ZeroCopySend + 'static,
{
    match port {
        Some(p) if !p.fits(sample.1.len()) => Err(Reject::WrongSize),
        _ => Ok(sample),
    }
}

/// Injects a slice sample: sent, then `wake` (the robots on the host's clock), then
/// iceoryx2's notification of the listeners, so a robot on the clock is not woken after a
/// system call per listener.
fn inject_slice<T, H>(
    shared: &Shared,
    node: &SwarmNode,
    slot: &mut Option<SlicePublisher<T, H>>,
    service: Service,
    head: &H,
    items: &[T],
    wake: impl FnOnce(),
) -> Result<(), BridgeError>
where
    T: Debug + Copy + ZeroCopySend + 'static,
    H: Debug + Copy + Default + ZeroCopySend + 'static,
{
    if slot.is_none() {
        let p = node.slice_publisher_sized::<T, H>(service, items.len())?;
        // Known to the export thread before the first injected sample can reach it.
        let _ = shared.injectors[index_of(service)].set(p.origin());
        *slot = Some(p);
    }
    if let Some(p) = slot {
        p.send_quiet(head, items)?;
        wake();
        p.notify()?;
    }
    Ok(())
}

/// The tick clock a robots' host's bridge ticks for its robots: the bridge is the
/// publisher of their ticks there, so it takes the world's part of `hfc_runtime::ipc::clock`
/// (the file names this process its `world_pid`): after injecting a tick it raises the tick
/// word (one futex broadcast instead of an iceoryx2 datagram to each robot's listener), and
/// its state export sleeps on the answer word, which every local robot raises after its
/// state. A robot uses it as it uses a world's clock: only while its ticks come from the
/// clock's `world_pid`. The bridge removes the file when it stops.
struct HostClock {
    clock: TickClock,
}

impl HostClock {
    fn make(opts: &BridgeOptions) -> Option<HostClock> {
        if opts.local.world || opts.wake_by != WakeBy::Clock {
            return None;
        }
        match TickClock::create(&opts.scope) {
            Ok(clock) => Some(HostClock { clock }),
            Err(e) => {
                eprintln!(
                    "swarm-bridge: no tick clock for the local robots ({e}); they wait on iceoryx2"
                );
                None
            }
        }
    }

    /// Whether every robot of `robots` raises the answer word: its process (the pid its
    /// last state came from, in `speakers`) registered for its slot. Until then (a robot
    /// not yet on the clock, or of a build without it) the state export waits on iceoryx2's
    /// listener, which every state notifies.
    fn all_count(&self, robots: &[u32], speakers: &BTreeMap<u32, u32>) -> bool {
        !robots.is_empty()
            && robots.iter().all(|id| {
                speakers
                    .get(id)
                    .is_some_and(|&pid| self.clock.counts(*id as usize, pid))
            })
    }

    /// After a tick was injected (`base`: the answer count read before): wake the robots,
    /// and have every answer from now on wake the state export (each state goes out as it
    /// comes; the world waits for all of them).
    fn ticked(&self, base: u32) {
        self.clock.ticked(base, 1);
    }

    fn remove(&self, scope: &SwarmScope) {
        // Only the file this bridge made: a world's clock names its own pid.
        if self.clock.world_pid() == std::process::id() {
            TickClock::remove(scope);
        }
    }
}

/// What wakes the bridge's bus side: on the world's host the export of the ticks, on a
/// robots' host the local robots (for the ticks the bridge injects) and the export of their
/// states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WakeBy {
    /// The tick clock (`hfc_runtime::ipc::clock`): on the world's host the world's tick word
    /// (`TickWake`); on a robots' host a clock the bridge ticks itself (`HostClock`).
    #[default]
    Clock,
    /// iceoryx2's listeners, as before the tick clock.
    Listener,
}

impl std::str::FromStr for WakeBy {
    type Err = String;
    /// `clock` or `listener`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "clock" => Ok(WakeBy::Clock),
            "listener" => Ok(WakeBy::Listener),
            _ => Err(format!("{s:?} is neither clock nor listener")),
        }
    }
}

/// On the world's host, who spins for the next tick so that it does not wait for a thread's
/// wake-up on a halted vCPU; each only where the bridge's wait strategy allows a spin
/// ([`WaitStrategy::SpinWhileIdle`] while the world's clock says the host is idle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TickSpin {
    /// Nobody: the tick export thread sleeps on the tick word. The default: neither spin
    /// shortened the split round trip measurably on the shared 2-core machine
    /// (BENCHMARKS.md, "The split path's wake-ups").
    #[default]
    Off,
    /// The thread that injected the tick's last remote answer ([`crate::follow`]).
    Follow,
    /// The tick export thread, from shortly before the next tick is due ([`AHEAD_LEAD`]).
    Ahead,
}

impl std::str::FromStr for TickSpin {
    type Err = String;
    /// `off`, `follow` or `ahead`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(TickSpin::Off),
            "follow" => Ok(TickSpin::Follow),
            "ahead" => Ok(TickSpin::Ahead),
            _ => Err(format!("{s:?} is none of off, follow, ahead")),
        }
    }
}

/// Where a message from Zenoh is injected on the local bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InjectIn {
    /// In Zenoh's subscriber callback, on Zenoh's receiving thread: no hand-off.
    #[default]
    Callback,
    /// On the bridge's own `bridge-in` thread, which the callback hands each message to
    /// (one more thread wake-up per message).
    Thread,
}

impl std::str::FromStr for InjectIn {
    type Err = String;
    /// `callback` or `thread`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "callback" => Ok(InjectIn::Callback),
            "thread" => Ok(InjectIn::Thread),
            _ => Err(format!("{s:?} is neither callback nor thread")),
        }
    }
}

/// The injecting side: the `bridge-in` node and every port made from it, with the admission
/// state. iceoryx2's `ipc::Service` ports are not `Send` because a node and its ports share
/// non-atomic reference counts; here they live and move only together, behind one mutex
/// ([`Exclusive`]), so no two threads ever touch them at once.
struct InjectSide {
    inj: Injectors,
    inbound: Inbound,
    /// Split messages being put back together ([`crate::parts`]).
    reassembly: Reassembly,
    refusals: RefusalReport,
    drops: BTreeMap<DropReason, u64>,
    last_connect: Instant,
    // Dropped last: the ports above are made from it.
    node: SwarmNode,
}

/// [`InjectSide`] behind its mutex.
struct Exclusive(InjectSide);

// SAFETY: an `InjectSide` owns its node and all ports made from it (nothing of them is
// shared with anything outside it), and it is only reached through one `Mutex`, which orders
// every access; so the non-atomic reference counts between them are never touched by two
// threads at once, which is all that makes iceoryx2's single-threaded ports `!Send`.
unsafe impl Send for Exclusive {}

type Guarded = Arc<Mutex<Option<Exclusive>>>;

fn import(shared: Arc<Shared>, mode: InjectIn) -> Result<(), BridgeError> {
    let node = node(&shared, "bridge-in")?;
    let swarm_id = shared.scope.swarm_id().to_string();
    let key_expr = wire::swarm_key_expr(&swarm_id)?;
    // Refused messages by reason, for `swarm-ctl status`; a local stranger's sample the
    // export threads did not send out counts as an impostor's.
    let refusals = RefusalReport::open(&node, SENDER_BRIDGE, 0)?;
    let side: Guarded = Arc::new(Mutex::new(Some(Exclusive(InjectSide {
        inj: Injectors {
            tick: None,
            state: None,
            oracle: None,
            map: None,
        },
        inbound: Inbound::new(shared.local.clone()),
        reassembly: Reassembly::default(),
        refusals,
        drops: BTreeMap::new(),
        last_connect: Instant::now(),
        node,
    }))));
    // The first error of an injection made in Zenoh's callback, for this thread to return.
    let failed: Arc<Mutex<Option<BridgeError>>> = Arc::default();
    // For the `thread` mode: bounded like Zenoh's own FIFO handler, which blocks when full.
    let (tx, rx) = std::sync::mpsc::sync_channel::<(zenoh::sample::Sample, u64)>(256);
    let sub = {
        let (shared, side, failed, swarm_id) = (
            shared.clone(),
            side.clone(),
            failed.clone(),
            swarm_id.clone(),
        );
        shared
            .clone()
            .session
            .declare_subscriber(key_expr.clone())
            .allowed_origin(Locality::Remote)
            .callback(move |sample| {
                let arrived_ns = monotonic_ns();
                if mode == InjectIn::Thread {
                    let _ = tx.send((sample, arrived_ns));
                    return;
                }
                let handled = with_side(&side, |s| {
                    handle(&shared, s, &swarm_id, &sample, arrived_ns, arrived_ns)
                })
                .and_then(|last| if last { follow_on(&shared) } else { Ok(()) });
                if let Err(e) = handled {
                    shared.stop.store(true, Ordering::SeqCst);
                    if let Ok(mut f) = failed.lock() {
                        f.get_or_insert(e);
                    }
                }
            })
            .wait()
            .map_err(zenoh_err(format!("subscriber on {key_expr}")))?
    };
    let mut result = Ok(());
    while !shared.stopped() && result.is_ok() {
        result = with_side(&side, |s| housekeeping(&shared, s));
        if result.is_err() {
            break;
        }
        match rx.recv_timeout(POLL) {
            Ok((sample, arrived_ns)) => {
                let got_ns = monotonic_ns();
                result = with_side(&side, |s| {
                    handle(&shared, s, &swarm_id, &sample, arrived_ns, got_ns)
                })
                .and_then(|last| if last { follow_on(&shared) } else { Ok(()) });
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                result = Err(BridgeError::Zenoh {
                    what: format!("receiving on {key_expr}"),
                    reason: "the subscriber is gone".into(),
                });
            }
        }
    }
    // No callback runs after this; then the ports and the node go, on this thread.
    let _ = sub.undeclare().wait();
    let taken = side.lock().ok().and_then(|mut s| s.take());
    drop(taken);
    if let Some(e) = failed.lock().ok().and_then(|mut f| f.take()) {
        return Err(e);
    }
    result
}

/// Runs `f` on the injecting side, if it is still there (it is taken at the stop).
fn with_side<R: Default>(
    side: &Guarded,
    f: impl FnOnce(&mut InjectSide) -> Result<R, BridgeError>,
) -> Result<R, BridgeError> {
    match side.lock() {
        Ok(mut g) => match g.as_mut() {
            Some(Exclusive(s)) => f(s),
            None => Ok(R::default()),
        },
        Err(_) => Err(BridgeError::Thread {
            name: "bridge-in".into(),
            reason: "an injection panicked".into(),
        }),
    }
}

/// The periodic work of the injecting side: the refusal report, and late local joiners get
/// the injected history (tick, map, oracle).
fn housekeeping(shared: &Shared, s: &mut InjectSide) -> Result<(), BridgeError> {
    if s.refusals.is_due() {
        let strangers = shared
            .stats
            .lock()
            .map(|s| s.strangers_not_exported)
            .unwrap_or(0);
        let mut all = s.drops.clone();
        if strangers > 0 {
            *all.entry(DropReason::Impostor).or_default() += strangers;
        }
        s.refusals.update(&all, false)?;
    }
    if s.last_connect.elapsed() >= POLL {
        s.last_connect = Instant::now();
        if let Some(p) = &s.inj.tick {
            let _ = p.update_connections();
        }
        if let Some(p) = &s.inj.map {
            let _ = p.update_connections();
        }
        if let Some(p) = &s.inj.oracle {
            let _ = p.update_connections();
        }
    }
    Ok(())
}

/// One message from Zenoh: checked, injected, counted and timed ([`Hop::Zenoh`] from the
/// attachment's send time to `arrived_ns` in the callback, [`Hop::Handoff`] to `got_ns` on
/// the injecting thread, [`Hop::Inject`]). True when it was the last remote answer to the
/// newest tick exported, for [`follow_on`] once the injecting side's lock is released.
fn handle(
    shared: &Shared,
    s: &mut InjectSide,
    swarm_id: &str,
    sample: &zenoh::sample::Sample,
    arrived_ns: u64,
    got_ns: u64,
) -> Result<bool, BridgeError> {
    let outcome = inject_one(
        shared,
        &s.node,
        &mut s.inj,
        &mut s.inbound,
        &mut s.reassembly,
        swarm_id,
        sample,
    )?;
    let dropped = s.reassembly.dropped;
    shared.count(|s| s.parts_dropped = dropped);
    let mut last = false;
    match outcome {
        // A part of a split message, kept until the last.
        Ok(None) => {}
        Ok(Some((service, tick, robot))) => {
            let done_ns = monotonic_ns();
            let name = topic_name(service);
            let sent_ns = sample
                .attachment()
                .and_then(|a| wire::sent_ns_of(&a.to_bytes()));
            if let Some(sent_ns) = sent_ns {
                shared.hop(&name, Hop::Zenoh, sent_ns, arrived_ns);
            }
            shared.hop(&name, Hop::Handoff, arrived_ns, got_ns);
            shared.hop(&name, Hop::Inject, got_ns, done_ns);
            match (service, tick) {
                (Service::WorldTick, Some(t)) => {
                    shared.marks(|m| m.tick_injected(t, done_ns));
                }
                (Service::RobotState, Some(t)) => {
                    shared.marks(|m| m.state_injected(t, done_ns));
                    last = shared.tick_spin == TickSpin::Follow
                        && shared.follow_wait.is_some()
                        && shared
                            .follow(|f| f.state_injected(t, robot))
                            .unwrap_or(false);
                }
                _ => {}
            }
            shared.count(|s| *s.injected.entry(name).or_default() += 1);
        }
        Err(reject) => {
            *s.drops.entry(reject).or_default() += 1;
            shared.count(|s| *s.rejected.entry(format!("{reject:?}")).or_default() += 1);
        }
    }
    Ok(last)
}

/// A message injected: its service, the tick it is of or answers, and the robot a state is
/// of (0 for the world's services). `None` in its place: a part of a split message, kept
/// until the last.
type Injected = (Service, Option<u64>, u32);

fn inject_one(
    shared: &Shared,
    node: &SwarmNode,
    inj: &mut Injectors,
    inbound: &mut Inbound,
    reassembly: &mut Reassembly,
    swarm_id: &str,
    sample: &zenoh::sample::Sample,
) -> Result<Result<Option<Injected>, Reject>, BridgeError> {
    let Some(service) = wire::service_of_key(swarm_id, sample.key_expr().as_str()) else {
        return Ok(Err(Reject::NotForwarded));
    };
    let attachment = sample.attachment().map(|a| a.to_bytes());
    let origin = match wire::accept_origin(attachment.as_deref(), shared.bridge_id) {
        Ok(o) => o,
        Err(r) => return Ok(Err(r)),
    };
    let payload = sample.payload().to_bytes();
    let whole = match attachment.as_deref().and_then(parts::part_of) {
        None => None,
        Some((index, count)) => {
            let part = Part {
                origin,
                sent_ns: attachment
                    .as_deref()
                    .and_then(wire::sent_ns_of)
                    .unwrap_or(0),
                index,
                count,
                bytes: &payload[..],
            };
            match reassembly.add(index_of(service), part) {
                Some(whole) => Some(whole),
                None => return Ok(Ok(None)),
            }
        }
    };
    let bytes: &[u8] = whole.as_deref().unwrap_or(&payload);
    // Well formed, then wanted here and from the bridge bound to its sender, then injected.
    let mut admit = |robot: u32| inbound.admit(service, robot, origin, Instant::now());
    let checked = match service {
        Service::WorldTick => wire::tick_from_bytes(bytes)
            .and_then(|t| fits(&inj.tick, t))
            .and_then(|t| admit(0).map(|()| t))
            .map(|(t, slots)| {
                let base = shared.host_clock.as_ref().map(|c| c.clock.answers().mark());
                // The robots on the clock are woken first, then iceoryx2's listeners.
                let wake = || {
                    if let (Some(c), Some(base)) = (&shared.host_clock, base) {
                        c.ticked(base);
                    }
                };
                inject_slice(shared, node, &mut inj.tick, service, &t, &slots, wake)?;
                Ok((t.tick(), 0))
            }),
        Service::RobotState => wire::from_bytes::<RobotState>(bytes)
            .and_then(|v| admit(v.header.robot_id).map(|()| v))
            .map(|v| {
                inject_fixed(shared, node, &mut inj.state, service, &wire::as_remote(v))
                    .map(|()| (v.tick(), v.header.robot_id))
            }),
        Service::OracleTarget => wire::from_bytes::<OracleTarget>(bytes)
            .and_then(|v| admit(0).map(|()| v))
            .map(|v| {
                inject_fixed(shared, node, &mut inj.oracle, service, &v).map(|()| (v.tick(), 0))
            }),
        _ => wire::map_from_bytes(bytes)
            .and_then(|m| fits(&inj.map, m))
            .and_then(|m| admit(0).map(|()| m))
            .map(|(info, obstacles)| {
                inject_slice(
                    shared,
                    node,
                    &mut inj.map,
                    service,
                    &info,
                    &obstacles,
                    || {},
                )
                .map(|()| (None, 0))
            }),
    };
    match checked {
        Ok(sent) => sent.map(|(tick, robot)| Ok(Some((service, tick, robot)))),
        Err(r) => Ok(Err(r)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_runtime::ipc::testing::TestSwarm;

    fn options(scope: &SwarmScope, world: bool, wake_by: WakeBy) -> BridgeOptions {
        BridgeOptions {
            scope: scope.clone(),
            listen: Vec::new(),
            connect: Vec::new(),
            wait: WaitStrategy::Block,
            local: LocalParts {
                world,
                robots: vec![2, 3],
            },
            zenoh_overrides: Vec::new(),
            inject_in: InjectIn::Callback,
            wake_by,
            tick_spin: TickSpin::default(),
        }
    }

    #[test]
    fn tick_spin_reads_its_three_names_only() {
        assert_eq!("off".parse::<TickSpin>(), Ok(TickSpin::Off));
        assert_eq!("follow".parse::<TickSpin>(), Ok(TickSpin::Follow));
        assert_eq!("ahead".parse::<TickSpin>(), Ok(TickSpin::Ahead));
        assert!("on".parse::<TickSpin>().is_err());
    }

    #[test]
    fn wake_by_reads_clock_and_listener_only() {
        assert_eq!("clock".parse::<WakeBy>(), Ok(WakeBy::Clock));
        assert_eq!("listener".parse::<WakeBy>(), Ok(WakeBy::Listener));
        assert!("futex".parse::<WakeBy>().is_err());
        assert_eq!(WakeBy::default(), WakeBy::Clock);
    }

    #[test]
    fn only_a_robots_host_bridge_ticks_a_clock_and_removes_it() {
        let swarm = TestSwarm::new("host-clock");
        let path = TickClock::path_of(&swarm.scope);
        assert!(HostClock::make(&options(&swarm.scope, true, WakeBy::Clock)).is_none());
        assert!(HostClock::make(&options(&swarm.scope, false, WakeBy::Listener)).is_none());
        assert!(!path.exists());
        let host = HostClock::make(&options(&swarm.scope, false, WakeBy::Clock)).expect("clock");
        // The robots find it and see the bridge as the process that ticks it.
        let robot = TickClock::open(&swarm.scope).expect("the robots open the bridge's clock");
        assert_eq!(robot.world_pid(), std::process::id());
        let tick = robot.tick().mark();
        host.ticked(host.clock.answers().mark());
        assert_eq!(robot.tick().mark(), tick.wrapping_add(1));
        host.remove(&swarm.scope);
        assert!(!path.exists());
    }

    #[test]
    fn the_state_export_sleeps_on_the_clock_only_when_every_local_robot_counts() {
        let swarm = TestSwarm::new("host-count");
        let host = HostClock::make(&options(&swarm.scope, false, WakeBy::Clock)).expect("clock");
        let robot = TickClock::open(&swarm.scope).expect("open");
        let speakers = BTreeMap::from([(2, 4242), (3, 4243)]);
        assert!(!host.all_count(&[2, 3], &speakers), "nobody registered");
        robot.count_for(2, 4242);
        assert!(
            !host.all_count(&[2, 3], &speakers),
            "robot 3 does not count"
        );
        robot.count_for(3, 9999);
        assert!(
            !host.all_count(&[2, 3], &speakers),
            "slot 3 is another process's"
        );
        robot.count_for(3, 4243);
        assert!(host.all_count(&[2, 3], &speakers));
        assert!(
            !host.all_count(&[2, 3, 4], &speakers),
            "robot 4 never spoke"
        );
        assert!(!host.all_count(&[], &speakers), "no local robot");
        host.remove(&swarm.scope);
    }

    #[test]
    fn after_a_tick_every_answer_wakes_the_state_export() {
        let swarm = TestSwarm::new("host-wake");
        let host = HostClock::make(&options(&swarm.scope, false, WakeBy::Clock)).expect("clock");
        let robot = TickClock::open(&swarm.scope).expect("open");
        host.ticked(host.clock.answers().mark());
        for _ in 0..2 {
            let mark = host.clock.answers().mark();
            let started = Instant::now();
            std::thread::scope(|s| {
                let sleeper = s.spawn(|| host.clock.answers().sleep(mark, Duration::from_secs(20)));
                // The answer may come before or after the sleep begins: either ends it.
                std::thread::sleep(Duration::from_millis(20));
                robot.answered();
                assert!(sleeper.join().expect("sleeper").is_ok());
            });
            assert!(
                started.elapsed() < Duration::from_secs(10),
                "the answer did not wake the sleeper; it timed out"
            );
            assert_eq!(host.clock.answers().mark(), mark.wrapping_add(1));
        }
        host.remove(&swarm.scope);
    }
}
