//! `swarm-launch --foxglove [HOST:PORT]`: the hunt live in Foxglove, over the Foxglove
//! WebSocket protocol (`foxglove.websocket.v1`), with the channels, schemas and message bytes
//! of a recording, so one layout (`docs/foxglove-layout.json`) works for both.
//!
//! A thin transport: the server (the `foxglove` crate's) advertises the recording channels
//! that have a message at the start or at every tick ([`hfc_record::encode`]'s
//! `START_CHANNELS` and `TICK_CHANNELS`, each with its [`Channel`] topic, schema name, encoding
//! and schema); a thread of the launcher observes the swarm with its own iceoryx2 node, like
//! `swarm top`, puts the ticks back together ([`hfc_runtime::view::frames`]) and encodes each
//! with the recorder's encoders. Message times are simulated time, as in a recording; the
//! start messages (map, scenario, the scene's floor and obstacles) are sent again whenever a
//! client subscribes, so a client that connects mid-hunt sees the map.
//!
//! Invariants: with no client subscribed the hunt pays nothing — the thread holds no iceoryx2
//! subscriber (so the world publishes to no extra queue), drains nothing and encodes nothing
//! (it checks the channels' subscribers first, [`foxglove::RawChannel::has_sinks`]); a
//! channel no client subscribed to is never encoded. The observer only subscribes, so a client
//! cannot change the hunt. The address is bound before any process starts: a port in use is
//! a clear error ([`LiveError::Bind`]), never a panic.

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use hfc_core::config::Config;
use hfc_record::encode::{self, StartMessages, TickMessages};
use hfc_record::schema::Channel;
use hfc_runtime::ipc::{
    Flow, IpcError, SignalHandlingMode, SliceSubscriber, SwarmNode, SwarmScope, TopicQos,
    TopicSubscriber,
};
use hfc_runtime::view::frames::TickAssembler;
use shm_layout::Service;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// The address `--foxglove` serves on when given none (Foxglove's default).
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8765";

/// How often the observer drains the swarm while a client is subscribed (its subscriber
/// buffers hold 8 ticks: a paced hunt is seen whole, an unpaced one sampled).
const POLL: Duration = Duration::from_millis(2);
/// How often it looks for a client while none is subscribed.
const IDLE: Duration = Duration::from_millis(20);

/// Why the live server could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// `--foxglove` is not `HOST:PORT`.
    #[error("--foxglove {0:?}: expected HOST:PORT, e.g. {DEFAULT_ADDRESS}")]
    Address(String),
    /// The address is in use or cannot be bound here.
    #[error("--foxglove: cannot serve on {addr}: {source}")]
    Bind {
        addr: String,
        source: std::io::Error,
    },
    /// The server or a channel could not be set up.
    #[error("--foxglove: {0}")]
    Server(String),
    /// The hunt's map and start positions could not be derived from its config and seed.
    #[error("--foxglove: {0}")]
    Record(#[from] hfc_record::RecordError),
    /// The observer could not attach to the swarm.
    #[error("--foxglove: {0}")]
    Ipc(#[from] IpcError),
}

impl LiveError {
    /// Whether the user's input is at fault (an address that is malformed or taken).
    pub fn is_bad_input(&self) -> bool {
        matches!(self, LiveError::Address(_) | LiveError::Bind { .. })
    }
}

/// `HOST:PORT` (`[::1]:PORT` for an IPv6 host) as host and port.
pub fn parse_address(text: &str) -> Result<(String, u16), LiveError> {
    let bad = || LiveError::Address(text.to_string());
    let (host, port) = text.rsplit_once(':').ok_or_else(bad)?;
    let host = host
        .strip_prefix('[')
        .and_then(|h| h.strip_suffix(']'))
        .unwrap_or(host);
    if host.is_empty() {
        return Err(bad());
    }
    Ok((host.to_string(), port.parse().map_err(|_| bad())?))
}

/// The channels served, in order: those with a start or a tick message.
pub fn live_channels() -> Vec<Channel> {
    Channel::ALL
        .into_iter()
        .filter(|c| encode::START_CHANNELS.contains(c) || encode::TICK_CHANNELS.contains(c))
        .collect()
}

/// Sets a flag when a client subscribes: the start messages are due again.
struct OnSubscribe(Arc<AtomicBool>);

impl ServerListener for OnSubscribe {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// A running server and what it serves.
pub struct LiveServer {
    handle: Option<foxglove::WebSocketServerHandle>,
    /// One per [`Channel::ALL`] index; None for a channel not served.
    channels: Vec<Option<Arc<RawChannel>>>,
    _context: Arc<Context>,
    subscribed: Arc<AtomicBool>,
    start: StartMessages,
    ns_per_tick: f64,
    /// Ticks sent (any channel), for the launcher's summary line.
    ticks_sent: AtomicU64,
    addr: String,
}

impl LiveServer {
    /// Serve the hunt of `cfg` and `seed` on `addr` (`HOST:PORT`; port 0 picks a free one).
    /// The map and start positions are derived here as the recorder derives them.
    pub fn start(addr: &str, cfg: &Config, seed: u64) -> Result<LiveServer, LiveError> {
        let (host, port) = parse_address(addr)?;
        let world = hfc_core::world::World::new(cfg, seed).map_err(|e| {
            LiveError::Record(hfc_record::RecordError::Encode(format!(
                "cannot build the hunt's world: {e}"
            )))
        })?;
        let start = StartMessages {
            map: hfc_record::writer::map_of(&world),
            scenario: hfc_record::writer::scenario_of(&world)?,
        };
        let context = Context::new();
        let mut channels = vec![None; Channel::ALL.len()];
        for c in live_channels() {
            let e = c.encoding();
            let ch = ChannelBuilder::new(c.topic())
                .context(&context)
                .message_encoding(e.message_encoding())
                .schema(Schema::new(
                    c.schema_name(),
                    e.schema_encoding(),
                    c.schema_data(),
                ))
                .build_raw()
                .map_err(|e| LiveError::Server(format!("channel {}: {e}", c.topic())))?;
            channels[c as usize] = Some(ch);
        }
        let subscribed = Arc::new(AtomicBool::new(false));
        let handle = WebSocketServer::new()
            .context(&context)
            .name(format!("hfc-swarm {}", env!("CARGO_PKG_VERSION")))
            .bind(host, port)
            .listener(Arc::new(OnSubscribe(subscribed.clone())))
            .start_blocking()
            .map_err(|e| match e {
                foxglove::FoxgloveError::Bind(source) => LiveError::Bind {
                    addr: addr.to_string(),
                    source,
                },
                other => LiveError::Server(other.to_string()),
            })?;
        Ok(LiveServer {
            addr: format!("{}:{}", parse_address(addr)?.0, handle.port()),
            handle: Some(handle),
            channels,
            _context: context,
            subscribed,
            start,
            ns_per_tick: encode::ns_per_tick(cfg.world.tick_dt),
            ticks_sent: AtomicU64::new(0),
        })
    }

    /// The address served (with the port bound, when 0 was asked for).
    pub fn address(&self) -> &str {
        &self.addr
    }

    /// Ticks sent so far.
    pub fn ticks_sent(&self) -> u64 {
        self.ticks_sent.load(Ordering::Relaxed)
    }

    fn channel(&self, c: Channel) -> Option<&Arc<RawChannel>> {
        self.channels[c as usize].as_ref()
    }

    fn any_subscribed(&self) -> bool {
        self.channels.iter().flatten().any(|c| c.has_sinks())
    }

    /// Send the start messages to the subscribed channels, at time `ns`.
    fn send_start(&self, buf: &mut Vec<u8>, ns: u64) -> Result<(), LiveError> {
        for c in encode::START_CHANNELS {
            if let Some(ch) = self.channel(c).filter(|ch| ch.has_sinks()) {
                buf.clear();
                if encode::start(c, &self.start, buf)? {
                    ch.log_with_meta(buf, PartialMetadata::with_log_time(ns));
                }
            }
        }
        Ok(())
    }

    /// Send a tick to the subscribed channels.
    fn send_tick(&self, buf: &mut Vec<u8>, t: &TickMessages) {
        let ns = encode::tick_ns(t.world.tick, self.ns_per_tick);
        for c in encode::TICK_CHANNELS {
            if let Some(ch) = self.channel(c).filter(|ch| ch.has_sinks()) {
                buf.clear();
                encode::tick(c, &self.start.map, t, ns, buf);
                ch.log_with_meta(buf, PartialMetadata::with_log_time(ns));
            }
        }
        self.ticks_sent.fetch_add(1, Ordering::Relaxed);
    }

    /// Observe the swarm of `scope` and serve it until `done` is set (the hunt is over); a
    /// last drain then sends the final tick to clients still subscribed.
    pub fn serve(&self, scope: &SwarmScope, done: &AtomicBool) -> Result<(), LiveError> {
        let mut observer: Option<Observer> = None;
        let mut frames = TickAssembler::new();
        let mut msgs = TickMessages::default();
        let mut buf = Vec::with_capacity(4096);
        let mut last_ns = 0;
        loop {
            let finished = done.load(Ordering::SeqCst);
            if !self.any_subscribed() {
                // Nobody watches: hold no subscriber, drain and encode nothing.
                observer = None;
                if finished {
                    return Ok(());
                }
                std::thread::sleep(IDLE);
                continue;
            }
            if observer.is_none() {
                observer = Some(Observer::attach(scope)?);
                frames = TickAssembler::new();
            }
            if self.subscribed.swap(false, Ordering::SeqCst) {
                self.send_start(&mut buf, last_ns)?;
            }
            if let Some(o) = &observer {
                o.drain(&mut frames)?;
            }
            frames.complete(&mut msgs, |t| {
                last_ns = encode::tick_ns(t.world.tick, self.ns_per_tick);
                self.send_tick(&mut buf, t);
            });
            if finished {
                return Ok(());
            }
            std::thread::sleep(POLL);
        }
    }

    /// Close the server (clients see the connection end).
    pub fn stop(mut self) {
        if let Some(h) = self.handle.take() {
            h.stop().wait_blocking();
        }
    }
}

/// Run `hunt` while `live` (if any) serves the swarm of `scope` from a thread of its own,
/// which ends after a last drain once `hunt` has returned. A failure of the server is
/// reported and leaves the hunt running.
pub fn while_serving<R>(
    live: Option<&LiveServer>,
    scope: &SwarmScope,
    hunt: impl FnOnce() -> R,
) -> R {
    let Some(live) = live else {
        return hunt();
    };
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        let server = std::thread::Builder::new()
            .name("foxglove".into())
            .spawn_scoped(s, || live.serve(scope, &done));
        let out = hunt();
        done.store(true, Ordering::SeqCst);
        match server.map(|h| h.join()) {
            Ok(Ok(Ok(()))) => {}
            Ok(Ok(Err(e))) => eprintln!("swarm-launch: {e}"),
            Ok(Err(_)) => eprintln!("swarm-launch: the Foxglove server thread panicked"),
            Err(e) => eprintln!("swarm-launch: cannot start the Foxglove server thread: {e}"),
        }
        out
    })
}

/// The observer's ports on the swarm.
struct Observer {
    ticks: SliceSubscriber<shm_layout::RobotSlot, shm_layout::WorldTick>,
    states: TopicSubscriber<shm_layout::RobotState>,
    target: TopicSubscriber<shm_layout::TargetState>,
    _node: SwarmNode,
}

/// A subscriber's capacities with the largest buffer the service allows.
fn deepest(service: Service) -> TopicQos {
    let q = TopicQos::for_service(service);
    TopicQos {
        subscriber_buffer: q.subscriber_max_buffer,
        ..q
    }
}

impl Observer {
    fn attach(scope: &SwarmScope) -> Result<Observer, LiveError> {
        // The launcher's Ctrl-C handler stays: iceoryx2 installs none here.
        let node = SwarmNode::create_with_signal_handling(
            scope,
            &format!("foxglove-{}", std::process::id()),
            SignalHandlingMode::Disabled,
        )?;
        Ok(Observer {
            ticks: node
                .slice_subscriber_with_qos(Service::WorldTick, deepest(Service::WorldTick))?,
            states: node.subscriber_with_qos(Service::RobotState, deepest(Service::RobotState))?,
            target: node
                .subscriber_with_qos(Service::TargetState, deepest(Service::TargetState))?,
            _node: node,
        })
    }

    fn drain(&self, frames: &mut TickAssembler) -> Result<(), LiveError> {
        // Targets and states first: a world tick arriving last finds its pieces there.
        self.target.drain(|t| {
            frames.target(t);
            Flow::Continue
        })?;
        self.states.drain(|s| {
            frames.robot_state(s);
            Flow::Continue
        })?;
        self.ticks.drain(|t, slots| {
            frames.world_tick(t, slots);
            Flow::Continue
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_host_and_port() {
        assert_eq!(
            parse_address("127.0.0.1:8765").unwrap(),
            ("127.0.0.1".into(), 8765)
        );
        assert_eq!(parse_address("[::1]:9").unwrap(), ("::1".into(), 9));
        for bad in ["8765", ":8765", "host:", "host:99999", "host:x"] {
            assert!(parse_address(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_live_channels_are_the_recordings_start_and_tick_channels() {
        let topics: Vec<_> = live_channels().iter().map(|c| c.topic()).collect();
        assert_eq!(
            topics,
            [
                "/hfc/map",
                "/hfc/scenario",
                "/hfc/world_tick",
                "/hfc/robot_state",
                "/hfc/target",
                "/scene"
            ]
        );
    }

    #[test]
    fn the_shipped_layout_reads_only_served_channels() {
        let layout: serde_json::Value =
            serde_json::from_str(include_str!("../../../docs/foxglove-layout.json")).unwrap();
        let served: Vec<_> = live_channels().iter().map(|c| c.topic()).collect();
        let mut seen = 0;
        let mut check = |path: &str| {
            let topic = path.split('.').next().unwrap();
            assert!(served.contains(&topic), "{path}: {topic} is not served");
            seen += 1;
        };
        for panel in layout["configById"].as_object().unwrap().values() {
            for p in panel["paths"].as_array().into_iter().flatten() {
                check(p["value"].as_str().unwrap());
            }
            for t in panel["topics"]
                .as_object()
                .into_iter()
                .flat_map(|o| o.keys())
            {
                check(t);
            }
            if let Some(t) = panel["topicPath"].as_str() {
                check(t);
            }
        }
        assert!(seen >= 4, "{seen} topics read");
    }

    #[test]
    fn a_port_in_use_is_a_bind_error_naming_the_address() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap().to_string();
        let cfg = Config::default();
        match LiveServer::start(&addr, &cfg, 1) {
            Err(e @ LiveError::Bind { .. }) => {
                assert!(e.to_string().contains(&addr), "{e}");
                assert!(e.is_bad_input());
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("bound a port in use"),
        }
    }
}
