//! The bridge's transport: one Zenoh session, one thread per forwarded service reading the
//! local bus and putting on Zenoh, and one thread taking everything of the swarm from Zenoh
//! and injecting it locally. iceoryx2 ports are not `Send`, so each thread has its own node.

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use iceoryx2::prelude::ZeroCopySend;
use shm_layout::{MapInfo, Obstacle, OracleTarget, RobotSlot, RobotState, Service, WorldTick};
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::Locality;

use super::BridgeError;
use super::inbound::{Inbound, LocalParts};
use super::wire::{self, FORWARDED, Reject, Wire};
use hfc_core::lockstep::DropReason;
use hfc_core::sender::Processes as _;
use hfc_runtime::ipc::{
    Flow, IpcError, OsProcesses, PortOrigin, Sender, SignalHandlingMode, SlicePublisher, SwarmNode,
    SwarmScope, TopicPublisher, TopicQos, WaitOutcome, WaitStrategy,
};
use hfc_runtime::swarm::refusals::RefusalReport;
use hfc_runtime::topics::topic_name;
use shm_layout::header::SENDER_BRIDGE;

/// A service with history (tick, map, oracle) has its newest sample put on Zenoh again when
/// nothing new came for this long: a host that (re)connects gets the current state.
pub const RESEND_AFTER: Duration = Duration::from_millis(200);

/// How long a thread waits for traffic before it looks at the stop flag again.
const POLL: Duration = Duration::from_millis(50);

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
}

/// What a bridge forwarded, by service name tail, and what it refused, by reason.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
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
}

struct Shared {
    scope: SwarmScope,
    session: zenoh::Session,
    stop: Arc<AtomicBool>,
    wait: WaitStrategy,
    local: LocalParts,
    bridge_id: u64,
    /// Per forwarded service, the origin of this bridge's injecting port, once it exists.
    injectors: [OnceLock<PortOrigin>; FORWARDED.len()],
    stats: Mutex<BridgeStats>,
}

impl Shared {
    fn count(&self, f: impl FnOnce(&mut BridgeStats)) {
        if let Ok(mut s) = self.stats.lock() {
            f(&mut s);
        }
    }
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

fn index_of(service: Service) -> usize {
    FORWARDED.iter().position(|s| *s == service).unwrap_or(0)
}

fn zenoh_err(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> BridgeError {
    let what = what.into();
    move |e| BridgeError::Zenoh {
        what,
        reason: e.to_string(),
    }
}

fn zenoh_config(opts: &BridgeOptions) -> Result<zenoh::Config, BridgeError> {
    let mut c = zenoh::Config::default();
    let mut set = |key: &'static str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| BridgeError::Config {
                key,
                value: value.clone(),
                reason: e.to_string(),
            })
    };
    set("mode", "\"peer\"".into())?;
    // Only the endpoints given: no multicast discovery on whatever network the host has.
    set("scouting/multicast/enabled", "false".into())?;
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    set("listen/endpoints", list(&opts.listen))?;
    set("connect/endpoints", list(&opts.connect))?;
    // A peer that is not up yet, or a cut link, is retried forever (zenoh's peer default:
    // every 1 s, backing off to 4 s).
    Ok(c)
}

/// Run a bridge until `stop` is set (or a thread fails); returns what it forwarded.
pub fn run_bridge(opts: &BridgeOptions, stop: Arc<AtomicBool>) -> Result<BridgeStats, BridgeError> {
    let session = zenoh::open(zenoh_config(opts)?)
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
        injectors: Default::default(),
        stats: Mutex::new(BridgeStats::default()),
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
        let spawned = std::thread::Builder::new()
            .name("bridge-in".into())
            .spawn(move || import(&s));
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
    if let Some(e) = first_error {
        return Err(e);
    }
    let stats = shared.stats.lock().map(|s| s.clone()).unwrap_or_default();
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
    shared
        .session
        .declare_publisher(key.clone())
        // Never wait on a slow or cut link: a lost tick is resent, a lost state is a miss.
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(zenoh_err(format!("publisher on {key}")))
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
    export_loop(shared, service, |deadline, on_sample| {
        sub.receive_until_from(deadline, shared.wait, |v, from| {
            on_sample(wire::to_bytes(v), from)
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
    export_loop(shared, service, |deadline, on_sample| {
        sub.receive_until_from(deadline, shared.wait, |t, slots, from| {
            on_sample(&wire::tick_to_bytes(t, slots), from)
        })
    })?;
    drop(sub);
    drop(node);
    Ok(())
}

/// Puts on Zenoh what `receive` hands over (a sample's wire bytes and its sender), until the
/// stop flag: only this swarm's own processes' samples, never what this bridge injected, and
/// for a service with history its newest sample again after [`RESEND_AFTER`] of silence.
fn export_loop(
    shared: &Shared,
    service: Service,
    mut receive: impl FnMut(
        Instant,
        &mut dyn FnMut(&[u8], Sender) -> Flow,
    ) -> Result<WaitOutcome, IpcError>,
) -> Result<(), BridgeError> {
    let idx = index_of(service);
    let publisher = declare_publisher(shared, service)?;
    let marker = wire::origin_marker(shared.bridge_id);
    let resend = TopicQos::for_service(service).history > 0;
    let name = topic_name(service);
    let mut latest: Option<Vec<u8>> = None;
    let mut last_put = Instant::now();
    // Only what this swarm's own processes publish leaves the host: under a launcher, its
    // children (`hfc_runtime::ipc::OsProcesses`); a stranger's sample is not exported.
    let procs = OsProcesses::of_this_process();
    let put = |v: &[u8]| {
        // A put fails only when the session is closing; the stop flag ends the loop then.
        let _ = publisher.put(v.to_vec()).attachment(&marker[..]).wait();
    };
    while !shared.stopped() {
        let mut fresh: Option<Vec<u8>> = None;
        let mut looped = 0u64;
        tolerate_interrupt(receive(Instant::now() + POLL, &mut |v, from| {
            if !from.pid.is_some_and(|p| procs.eligible(p)) {
                shared.count(|s| s.strangers_not_exported += 1);
                return Flow::Continue;
            }
            // Read per sample: the injecting port may appear while this thread waits.
            let own = shared.injectors[idx].get().copied();
            if wire::export_local(from.origin, own) {
                fresh = Some(v.to_vec());
                Flow::Stop
            } else {
                looped += 1;
                Flow::Continue
            }
        }))?;
        if looped > 0 {
            shared.count(|s| s.loops_prevented += looped);
        }
        if let Some(v) = fresh {
            put(&v);
            latest = Some(v);
            last_put = Instant::now();
            shared.count(|s| *s.exported.entry(name.clone()).or_default() += 1);
        } else if resend
            && let Some(v) = &latest
            && last_put.elapsed() >= RESEND_AFTER
        {
            put(v);
            last_put = Instant::now();
        }
    }
    // The last tick (the hunt's `done`) must reach hosts that missed it.
    if resend && let Some(v) = &latest {
        put(v);
    }
    Ok(())
}

fn export_map(shared: &Shared) -> Result<(), BridgeError> {
    let idx = index_of(Service::Map);
    let node = node(shared, &format!("bridge-out-{idx}"))?;
    let sub = node.slice_subscriber::<Obstacle, MapInfo>(Service::Map)?;
    let publisher = declare_publisher(shared, Service::Map)?;
    let marker = wire::origin_marker(shared.bridge_id);
    let mut latest: Option<Vec<u8>> = None;
    let mut last_put = Instant::now();
    let procs = OsProcesses::of_this_process();
    while !shared.stopped() {
        let got = tolerate_interrupt(sub.receive_latest_admitted_until(
            Instant::now() + POLL,
            shared.wait,
            |_, _, from| {
                from.pid.is_some_and(|p| procs.eligible(p))
                    && shared.injectors[idx].get().copied() != Some(from.origin)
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
            let _ = publisher.put(bytes.clone()).attachment(&marker[..]).wait();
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

fn inject_slice<T, H>(
    shared: &Shared,
    node: &SwarmNode,
    slot: &mut Option<SlicePublisher<T, H>>,
    service: Service,
    head: &H,
    items: &[T],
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
        p.send(head, items)?;
    }
    Ok(())
}

fn import(shared: &Shared) -> Result<(), BridgeError> {
    let node = node(shared, "bridge-in")?;
    let swarm_id = shared.scope.swarm_id().to_string();
    let key_expr = wire::swarm_key_expr(&swarm_id)?;
    let sub = shared
        .session
        .declare_subscriber(key_expr.clone())
        .allowed_origin(Locality::Remote)
        .wait()
        .map_err(zenoh_err(format!("subscriber on {key_expr}")))?;
    let mut inj = Injectors {
        tick: None,
        state: None,
        oracle: None,
        map: None,
    };
    let mut inbound = Inbound::new(shared.local.clone());
    // Refused messages by reason, for `swarm-ctl status`; a local stranger's sample the
    // export threads did not send out counts as an impostor's.
    let mut refusals = RefusalReport::open(&node, SENDER_BRIDGE, 0)?;
    let mut drops: BTreeMap<DropReason, u64> = BTreeMap::new();
    let mut last_connect = Instant::now();
    while !shared.stopped() {
        if refusals.is_due() {
            let strangers = shared
                .stats
                .lock()
                .map(|s| s.strangers_not_exported)
                .unwrap_or(0);
            let mut all = drops.clone();
            if strangers > 0 {
                *all.entry(DropReason::Impostor).or_default() += strangers;
            }
            refusals.update(&all, false)?;
        }
        if last_connect.elapsed() >= POLL {
            // Late local joiners get the injected history (tick, map, oracle).
            last_connect = Instant::now();
            if let Some(p) = &inj.tick {
                let _ = p.update_connections();
            }
            if let Some(p) = &inj.map {
                let _ = p.update_connections();
            }
            if let Some(p) = &inj.oracle {
                let _ = p.update_connections();
            }
        }
        let sample = match sub.recv_timeout(POLL) {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => {
                return Err(BridgeError::Zenoh {
                    what: format!("receiving on {key_expr}"),
                    reason: e.to_string(),
                });
            }
        };
        let outcome = inject_one(shared, &node, &mut inj, &mut inbound, &swarm_id, &sample)?;
        match outcome {
            Ok(service) => {
                shared.count(|s| *s.injected.entry(topic_name(service)).or_default() += 1)
            }
            Err(reject) => {
                *drops.entry(reject).or_default() += 1;
                shared.count(|s| *s.rejected.entry(format!("{reject:?}")).or_default() += 1)
            }
        }
    }
    drop((inj, refusals));
    drop(node);
    Ok(())
}

fn inject_one(
    shared: &Shared,
    node: &SwarmNode,
    inj: &mut Injectors,
    inbound: &mut Inbound,
    swarm_id: &str,
    sample: &zenoh::sample::Sample,
) -> Result<Result<Service, Reject>, BridgeError> {
    let Some(service) = wire::service_of_key(swarm_id, sample.key_expr().as_str()) else {
        return Ok(Err(Reject::NotForwarded));
    };
    let attachment = sample.attachment().map(|a| a.to_bytes());
    let origin = match wire::accept_origin(attachment.as_deref(), shared.bridge_id) {
        Ok(o) => o,
        Err(r) => return Ok(Err(r)),
    };
    let bytes = sample.payload().to_bytes();
    // Well formed, then wanted here and from the bridge bound to its sender, then injected.
    let mut admit = |robot: u32| inbound.admit(service, robot, origin, Instant::now());
    let checked = match service {
        Service::WorldTick => wire::tick_from_bytes(&bytes)
            .and_then(|t| fits(&inj.tick, t))
            .and_then(|t| admit(0).map(|()| t))
            .map(|(t, slots)| inject_slice(shared, node, &mut inj.tick, service, &t, &slots)),
        Service::RobotState => wire::from_bytes::<RobotState>(&bytes)
            .and_then(|v| admit(v.header.robot_id).map(|()| v))
            .map(|v| inject_fixed(shared, node, &mut inj.state, service, &wire::as_remote(v))),
        Service::OracleTarget => wire::from_bytes::<OracleTarget>(&bytes)
            .and_then(|v| admit(0).map(|()| v))
            .map(|v| inject_fixed(shared, node, &mut inj.oracle, service, &v)),
        _ => wire::map_from_bytes(&bytes)
            .and_then(|m| fits(&inj.map, m))
            .and_then(|m| admit(0).map(|()| m))
            .map(|(info, obstacles)| {
                inject_slice(shared, node, &mut inj.map, service, &info, &obstacles)
            }),
    };
    match checked {
        Ok(sent) => {
            sent?;
            Ok(Ok(service))
        }
        Err(r) => Ok(Err(r)),
    }
}
