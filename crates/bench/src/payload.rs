//! `swarm bench payload`: one-way latency against payload size, 64 B to 4 MiB (a robot state
//! up to a point cloud or a policy-weights message), iceoryx2 against the socket baselines.
//!
//! One sender (this process) and one receiver (a child). Per message:
//! - the sender produces the payload in place — in a loaned shared-memory slice for iceoryx2
//!   (`loan_slice_uninit`, filled, sent: no copy), in its own buffer for a socket — and only
//!   then reads the clock; producing is not timed in either;
//! - the receiver reads the clock as soon as it holds the whole payload: iceoryx2 hands it a
//!   view of the sender's shared memory (no copy on receive); a socket reader must first
//!   copy every byte out of the kernel;
//! - the receiver checks the first and last byte in place and acknowledges with its receive
//!   time; the sender sends the next message only after the acknowledgement, so no message
//!   ever waits behind another.
//!
//! Both ends wait with the swarm's default strategy (iceoryx2) or in a blocking read
//! (sockets). The iceoryx2 service is the benchmark's own (`…/bench/payload`, `[u8]` slices
//! with the [`Header`] as user header), sized for the largest payload up front so that no
//! segment is re-mapped while measuring.

use super::child::{ChildSpec, Children, Spawner};
use super::transport::{SocketServer, Stream, connect};
use super::wire::{as_bytes, from_bytes, read_value, write_value};
use super::{BenchError, MachineInfo, Percentiles, Transport};
use hfc_runtime::ipc::wait_loop;
use hfc_runtime::ipc::{Flow, IpcError, SwarmNode, SwarmScope, WaitStrategy, monotonic_ns};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{AllocationStrategy, BackpressureStrategy, ServiceName, ipc};
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use serde::{Deserialize, Serialize};
use shm_layout::header::SENDER_WORLD;
use shm_layout::{Header, LAYOUT_VERSION, RobotState, Service};
use std::io::Read;
use std::time::{Duration, Instant};

/// The default sizes: 64 B to 4 MiB in steps of four.
pub const DEFAULT_SIZES: [usize; 9] = [
    64,
    256,
    1 << 10,
    4 << 10,
    16 << 10,
    64 << 10,
    256 << 10,
    1 << 20,
    4 << 20,
];
/// Largest payload accepted.
pub const MAX_PAYLOAD: usize = 64 << 20;
/// Default measured messages per size and transport.
pub const DEFAULT_MESSAGES: usize = 2_000;
/// `Header::sequence` of the message that stops the receiver.
const STOP: u64 = u64::MAX;
const CHILD_IDLE: Duration = Duration::from_secs(20);
const STARTUP: Duration = Duration::from_secs(30);

/// Settings of `swarm bench payload`.
#[derive(Debug, Clone)]
pub struct PayloadBenchOptions {
    /// Payload sizes in bytes, each `1..=MAX_PAYLOAD`.
    pub sizes: Vec<usize>,
    /// Measured messages per size.
    pub messages: usize,
    /// Unmeasured messages per size first; default a tenth, 5..=200.
    pub warmup: Option<usize>,
    /// Transports, in order (default iceoryx2 and uds).
    pub transports: Vec<Transport>,
    /// A message not acknowledged within this fails the run.
    pub timeout: Duration,
    /// iceoryx2 swarm id of the benchmark's services.
    pub swarm_id: String,
}

impl Default for PayloadBenchOptions {
    fn default() -> Self {
        PayloadBenchOptions {
            sizes: DEFAULT_SIZES.to_vec(),
            messages: DEFAULT_MESSAGES,
            warmup: None,
            transports: vec![Transport::Iceoryx2, Transport::Uds],
            timeout: Duration::from_secs(5),
            swarm_id: super::unique_swarm_id("payload"),
        }
    }
}

impl PayloadBenchOptions {
    fn warmup(&self) -> usize {
        self.warmup.unwrap_or((self.messages / 10).clamp(5, 200))
    }

    /// Rejects empty lists, zero or oversized payloads, zero messages.
    pub fn validate(&self) -> Result<(), BenchError> {
        if self.sizes.is_empty() || self.transports.is_empty() {
            return Err(BenchError::BadInput(
                "--sizes and --transports must not be empty".into(),
            ));
        }
        if let Some(s) = self.sizes.iter().find(|s| **s == 0 || **s > MAX_PAYLOAD) {
            return Err(BenchError::BadInput(format!(
                "--sizes {s}: each size must be in 1..={MAX_PAYLOAD} bytes"
            )));
        }
        if self.messages == 0 {
            return Err(BenchError::BadInput("--messages must be at least 1".into()));
        }
        Ok(())
    }
}

/// One transport at one payload size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PayloadResult {
    pub transport: Transport,
    pub payload_bytes: usize,
    /// Measured messages.
    pub messages: usize,
    /// Clock read after producing → receiver holds the whole payload.
    pub one_way: Percentiles,
    /// How the receiver waited.
    pub wait: String,
    /// This one-way p50 divided by iceoryx2's at the same size (absent without iceoryx2).
    pub p50_ratio_to_iceoryx2: Option<f64>,
}

/// The result of `swarm bench payload`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PayloadReport {
    pub machine: MachineInfo,
    pub results: Vec<PayloadResult>,
}

/// Measures every size over every transport (sizes inner, so one receiver per transport).
pub fn run(
    opts: &PayloadBenchOptions,
    spawner: Spawner<'_>,
    on_result: &mut dyn FnMut(&PayloadResult),
) -> Result<PayloadReport, BenchError> {
    opts.validate()?;
    let machine = MachineInfo::current();
    let mut results = Vec::new();
    let outcome = (|| {
        for &t in &opts.transports {
            measure_transport(opts, t, spawner, &mut |r| {
                on_result(&r);
                results.push(r);
            })?;
        }
        Ok::<(), BenchError>(())
    })();
    if opts.transports.iter().any(|t| t.wait_strategy().is_some()) {
        let scope = SwarmScope::new(&opts.swarm_id)?;
        let _ = scope.remove_dead_nodes();
    }
    outcome?;
    let base: Vec<(usize, f64)> = results
        .iter()
        .filter(|r| r.transport == Transport::Iceoryx2)
        .map(|r| (r.payload_bytes, r.one_way.p50_us))
        .collect();
    for r in &mut results {
        r.p50_ratio_to_iceoryx2 = base
            .iter()
            .find(|(s, _)| *s == r.payload_bytes)
            .map(|(_, b)| r.one_way.p50_us / b);
    }
    Ok(PayloadReport { machine, results })
}

/// The sender's side of one transport.
trait Sender {
    /// Sends one message of `len` bytes with sequence `seq`; returns its one-way latency in
    /// nanoseconds (from the receiver's acknowledgement).
    fn send(&mut self, len: usize, seq: u64) -> Result<u64, BenchError>;
    /// Stops the receiver.
    fn stop(&mut self) -> Result<(), BenchError>;
}

fn measure_transport(
    opts: &PayloadBenchOptions,
    transport: Transport,
    spawner: Spawner<'_>,
    on_result: &mut dyn FnMut(PayloadResult),
) -> Result<(), BenchError> {
    let max = opts.sizes.iter().copied().max().unwrap_or(1);
    let mut children = Children::new(Duration::from_secs(10));
    match transport.wait_strategy() {
        Some(strategy) => {
            let scope = SwarmScope::new(&opts.swarm_id)?;
            let node = SwarmNode::create(&scope, "bench-sender")?;
            let (pubsub, events, name) = payload_service(&node, &opts.swarm_id)?;
            let publisher = pubsub
                .publisher_builder()
                .initial_max_slice_len(max)
                .allocation_strategy(AllocationStrategy::Static)
                .max_loaned_samples(1)
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(|e| port_error(&name, "publisher", e))?;
            let notifier = events
                .notifier_builder()
                .create()
                .map_err(|e| port_error(&name, "notifier", e))?;
            let acks = node.subscriber::<RobotState>(Service::RobotState)?;
            children.spawn(
                spawner,
                &ChildSpec::PayloadReceiver {
                    transport,
                    swarm_id: opts.swarm_id.clone(),
                    address: String::new(),
                },
            )?;
            let mut sender = IceSender {
                publisher,
                notifier,
                acks,
                strategy,
                timeout: opts.timeout,
            };
            // The receiver subscribes some time after starting: repeat a first message
            // until it is acknowledged.
            let give_up = Instant::now() + STARTUP;
            let mut seq = 0;
            loop {
                children.check_running()?;
                seq += 1;
                sender.timeout = Duration::from_millis(50);
                match sender.send(1, seq) {
                    Ok(_) => break,
                    Err(BenchError::Child(_)) if Instant::now() < give_up => continue,
                    Err(e) => return Err(e),
                }
            }
            sender.timeout = opts.timeout;
            sweep(opts, transport, &mut sender, &mut seq, on_result)?;
            sender.stop()?;
            children.reap();
        }
        None => {
            let server = SocketServer::bind(transport, &opts.swarm_id)?;
            children.spawn(
                spawner,
                &ChildSpec::PayloadReceiver {
                    transport,
                    swarm_id: opts.swarm_id.clone(),
                    address: server.address()?,
                },
            )?;
            let mut streams =
                server.accept(1, Instant::now() + STARTUP, || children.check_running())?;
            let stream = streams
                .pop()
                .ok_or_else(|| BenchError::Child("no receiver".into()))?;
            stream
                .set_timeout(opts.timeout)
                .map_err(BenchError::io("socket timeout"))?;
            let mut sender = SocketSender {
                stream,
                frame: vec![0; FRAME_HEAD + max],
                ack: Vec::new(),
            };
            let mut seq = 0;
            sweep(opts, transport, &mut sender, &mut seq, on_result)?;
            sender.stop()?;
            drop(sender);
            children.reap();
        }
    }
    Ok(())
}

fn sweep(
    opts: &PayloadBenchOptions,
    transport: Transport,
    sender: &mut dyn Sender,
    seq: &mut u64,
    on_result: &mut dyn FnMut(PayloadResult),
) -> Result<(), BenchError> {
    for &len in &opts.sizes {
        for _ in 0..opts.warmup() {
            *seq += 1;
            sender.send(len, *seq)?;
        }
        let mut samples = Vec::with_capacity(opts.messages);
        for _ in 0..opts.messages {
            *seq += 1;
            samples.push(sender.send(len, *seq)?);
        }
        on_result(PayloadResult {
            transport,
            payload_bytes: len,
            messages: samples.len(),
            one_way: Percentiles::of_ns(&mut samples),
            wait: transport.wait_description(),
            p50_ratio_to_iceoryx2: None,
        });
    }
    Ok(())
}

/// The byte every payload of message `seq` is filled with.
fn pattern(seq: u64) -> u8 {
    (seq % 251) as u8
}

type Factories = (
    PubSubFactory<ipc::Service, [u8], Header>,
    EventFactory<ipc::Service>,
    String,
);

/// The benchmark's payload service (publish-subscribe and its event), identical on both ends.
fn payload_service(node: &SwarmNode, swarm_id: &str) -> Result<Factories, BenchError> {
    let text = format!("hfc/{swarm_id}/v{LAYOUT_VERSION}/bench/payload");
    let name = ServiceName::new(&text).map_err(|e| IpcError::Iceoryx2Name {
        what: "service name",
        value: text.clone(),
        reason: format!("{e:?}"),
    })?;
    let open_error = |pattern: &'static str, e: &dyn std::fmt::Debug| IpcError::OpenService {
        service: text.clone(),
        pattern,
        reason: format!("{e:?}"),
    };
    let pubsub = node
        .inner()
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .user_header::<Header>()
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(2)
        .subscriber_max_buffer_size(2)
        .subscriber_max_borrowed_samples(1)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| open_error("publish-subscribe", &e))?;
    let events = node
        .inner()
        .service_builder(&name)
        .event()
        .max_notifiers(1)
        .max_listeners(1)
        .max_nodes(2)
        .open_or_create()
        .map_err(|e| open_error("event", &e))?;
    Ok((pubsub, events, text))
}

fn port_error(service: &str, port: &'static str, e: impl std::fmt::Debug) -> BenchError {
    BenchError::Ipc(IpcError::CreatePort {
        service: service.to_string(),
        port,
        reason: format!("{e:?}"),
    })
}

struct IceSender {
    publisher: Publisher<ipc::Service, [u8], Header>,
    notifier: Notifier<ipc::Service>,
    acks: hfc_runtime::ipc::TopicSubscriber<RobotState>,
    strategy: WaitStrategy,
    timeout: Duration,
}

impl IceSender {
    fn publish(&mut self, len: usize, seq: u64) -> Result<u64, BenchError> {
        let service = || "bench/payload".to_string();
        let mut sample =
            self.publisher
                .loan_slice_uninit(len)
                .map_err(|source| IpcError::Loan {
                    service: service(),
                    source,
                })?;
        let payload = sample.payload_mut();
        // SAFETY: the loaned slice holds `payload.len()` writable bytes; `MaybeUninit<u8>`
        // has the layout of `u8`.
        unsafe {
            std::ptr::write_bytes(
                payload.as_mut_ptr().cast::<u8>(),
                pattern(seq),
                payload.len(),
            );
        }
        let sent = monotonic_ns();
        *sample.user_header_mut() = Header::new(SENDER_WORLD, 0, seq, sent);
        // SAFETY: every byte of the payload was written just above.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|source| IpcError::Send {
            service: service(),
            source,
        })?;
        self.notifier.notify().map_err(|source| IpcError::Notify {
            service: service(),
            source,
        })?;
        Ok(sent)
    }
}

impl Sender for IceSender {
    fn send(&mut self, len: usize, seq: u64) -> Result<u64, BenchError> {
        let sent = self.publish(len, seq)?;
        let mut received = None;
        self.acks
            .receive_until(Instant::now() + self.timeout, self.strategy, |a| {
                if a.tick == seq {
                    received = Some(a.header.timestamp_ns);
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            })?;
        received
            .map(|r| r.saturating_sub(sent))
            .ok_or_else(|| BenchError::Child(format!("message {seq} not acknowledged in time")))
    }

    fn stop(&mut self) -> Result<(), BenchError> {
        self.publish(1, STOP).map(|_| ())
    }
}

/// A socket frame: payload length (u64, little endian), the [`Header`], the payload.
const FRAME_HEAD: usize = 8 + size_of::<Header>();

struct SocketSender {
    stream: Box<dyn Stream>,
    /// Reused frame buffer, sized for the largest payload.
    frame: Vec<u8>,
    ack: Vec<u8>,
}

impl SocketSender {
    fn write_frame(&mut self, len: usize, seq: u64) -> Result<u64, BenchError> {
        self.frame[FRAME_HEAD..FRAME_HEAD + len].fill(pattern(seq));
        let sent = monotonic_ns();
        self.frame[..8].copy_from_slice(&(len as u64).to_le_bytes());
        self.frame[8..FRAME_HEAD].copy_from_slice(as_bytes(&Header::new(
            SENDER_WORLD,
            0,
            seq,
            sent,
        )));
        std::io::Write::write_all(&mut *self.stream, &self.frame[..FRAME_HEAD + len])
            .map_err(BenchError::io("send a payload"))?;
        Ok(sent)
    }
}

impl Sender for SocketSender {
    fn send(&mut self, len: usize, seq: u64) -> Result<u64, BenchError> {
        let sent = self.write_frame(len, seq)?;
        let ack: RobotState = read_value(&mut *self.stream, &mut self.ack)
            .map_err(BenchError::io("receive an acknowledgement"))?;
        if ack.tick != seq {
            return Err(BenchError::Child(format!(
                "acknowledgement of {} for message {seq}",
                ack.tick
            )));
        }
        Ok(ack.header.timestamp_ns.saturating_sub(sent))
    }

    fn stop(&mut self) -> Result<(), BenchError> {
        self.write_frame(1, STOP).map(|_| ())
    }
}

/// Checks the payload of message `seq` in place (first and last byte), without copying it.
fn check_payload(bytes: &[u8], seq: u64) -> Result<(), BenchError> {
    let want = pattern(seq);
    match (bytes.first(), bytes.last()) {
        (Some(a), Some(b)) if *a == want && *b == want => Ok(()),
        _ => Err(BenchError::Child(format!(
            "payload of message {seq} ({} bytes) arrived corrupted",
            bytes.len()
        ))),
    }
}

/// The receiver child: until the stop message or [`CHILD_IDLE`] of silence.
pub(crate) fn run_receiver(
    transport: Transport,
    swarm_id: &str,
    address: &str,
) -> Result<(), BenchError> {
    let ack = |seq: u64, received: u64| RobotState {
        header: Header::new(0, 0, seq, received),
        tick: seq,
        pid: std::process::id(),
        ..RobotState::default()
    };
    match transport.wait_strategy() {
        Some(strategy) => {
            let scope = SwarmScope::new(swarm_id)?;
            let node = SwarmNode::create(&scope, "bench-receiver")?;
            let (pubsub, events, name) = payload_service(&node, swarm_id)?;
            let subscriber: Subscriber<ipc::Service, [u8], Header> = pubsub
                .subscriber_builder()
                .buffer_size(2)
                .create()
                .map_err(|e| port_error(&name, "subscriber", e))?;
            let listener: Listener<ipc::Service> = events
                .listener_builder()
                .create()
                .map_err(|e| port_error(&name, "listener", e))?;
            let acks = node.publisher::<RobotState>(Service::RobotState)?;
            loop {
                let mut got: Option<(u64, u64)> = None;
                let mut check = Ok(());
                wait_loop(
                    &listener,
                    &name,
                    Instant::now() + CHILD_IDLE,
                    strategy,
                    || {
                        let sample = subscriber.receive().map_err(|source| IpcError::Receive {
                            service: name.clone(),
                            source,
                        })?;
                        let Some(sample) = sample else {
                            return Ok(false);
                        };
                        let received = monotonic_ns();
                        let seq = sample.user_header().sequence;
                        if seq != STOP {
                            check = check_payload(sample.payload(), seq);
                        }
                        got = Some((seq, received));
                        Ok(true)
                    },
                )?;
                check?;
                match got {
                    None | Some((STOP, _)) => return Ok(()),
                    Some((seq, received)) => {
                        acks.send(&ack(seq, received))?;
                    }
                }
            }
        }
        None => {
            let mut stream = connect(transport, address, CHILD_IDLE)?;
            let mut head = [0u8; FRAME_HEAD];
            let mut payload = Vec::new();
            loop {
                if stream.read_exact(&mut head).is_err() {
                    return Ok(());
                }
                let len = u64::from_le_bytes(head[..8].try_into().unwrap_or([0; 8])) as usize;
                let header: Header = from_bytes(&head[8..])
                    .ok_or_else(|| BenchError::Child("short frame header".into()))?;
                if len > MAX_PAYLOAD {
                    return Err(BenchError::Child(format!("frame of {len} bytes")));
                }
                payload.resize(len, 0);
                stream
                    .read_exact(&mut payload)
                    .map_err(BenchError::io("receive a payload"))?;
                let received = monotonic_ns();
                if header.sequence == STOP {
                    return Ok(());
                }
                check_payload(&payload, header.sequence)?;
                write_value(&mut *stream, &ack(header.sequence, received))
                    .map_err(BenchError::io("send an acknowledgement"))?;
            }
        }
    }
}

/// The results as an aligned text table.
pub fn table(results: &[PayloadResult]) -> String {
    let mut out = format!(
        "{:<14} {:>9} {:>7}  {:>9} {:>9} {:>9} {:>9}  {:>9}\n",
        "transport", "bytes", "msgs", "p50 µs", "p99 µs", "p99.9 µs", "max µs", "p50 ratio"
    );
    for r in results {
        let p = &r.one_way;
        let ratio = r
            .p50_ratio_to_iceoryx2
            .map_or_else(|| "-".to_string(), |x| format!("{x:.2}×"));
        out.push_str(&format!(
            "{:<14} {:>9} {:>7}  {:>9.1} {:>9.1} {:>9.1} {:>9.1}  {:>9}\n",
            r.transport.name(),
            r.payload_bytes,
            r.messages,
            p.p50_us,
            p.p99_us,
            p.p999_us,
            p.max_us,
            ratio
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_refuse_empty_and_oversized() {
        let mut o = PayloadBenchOptions::default();
        assert!(o.validate().is_ok());
        o.sizes = vec![MAX_PAYLOAD + 1];
        assert!(matches!(o.validate(), Err(BenchError::BadInput(_))));
        o.sizes = vec![];
        assert!(o.validate().is_err());
    }

    #[test]
    fn corrupted_payloads_are_caught() {
        assert!(check_payload(&[pattern(7); 10], 7).is_ok());
        let mut bytes = vec![pattern(7); 10];
        bytes[9] ^= 1;
        assert!(check_payload(&bytes, 7).is_err());
        assert!(check_payload(&[], 7).is_err());
    }
}
