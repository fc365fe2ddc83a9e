//! Zenoh's own floor between two bridges' sessions: a ping-pong of fixed-size messages with
//! the bridge's Zenoh configuration and publisher settings (peer mode, the same overrides,
//! express, `RealTime`, `CongestionControl::Drop`), so that the bridge's Zenoh hop
//! ([`Hop::Zenoh`](crate::hops::Hop::Zenoh): `put()` → the other side's callback) can be
//! told apart from what the bridge adds around it (`swarm bench bridge-floor`).
//!
//! The ping puts a message carrying its put time; the pong's callback stamps its arrival and
//! hands it to a plain thread that puts the answer, as a bridge's callback hands a tick to the
//! robots and its export thread puts their states (a put made inside a Zenoh callback would
//! run on Zenoh's own receive thread, which the bridge never does). Every time is
//! `CLOCK_MONOTONIC`, which the benchmark's namespace hosts share; on real hosts only the
//! round trip is meaningful. The ping sends the next message `gap` after an answer, so each
//! message finds Zenoh's threads asleep, as a lock-step tick does.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, sync_channel};
use std::time::{Duration, Instant};

use hfc_runtime::ipc::monotonic_ns;
use zenoh::Wait;
use zenoh::sample::Locality;

use super::BridgeError;
use super::hops::HopSummary;

/// The key the ping puts on (and the pong takes).
const PING_KEY: &str = "hfc-probe/ping";
/// The key the pong answers on.
const PONG_KEY: &str = "hfc-probe/pong";
/// The bytes a message needs for its stamps (sequence number and three times).
pub const MIN_SIZE: usize = 32;
/// A sequence number that tells the pong to stop.
const LAST: u64 = u64::MAX;
/// How long the ping waits for the pong to come up (it connects, retried by Zenoh).
const CONNECT_WITHIN: Duration = Duration::from_secs(30);
/// How long the ping waits for one answer before it counts the message as lost.
const ANSWER_WITHIN: Duration = Duration::from_secs(1);

/// One side of a ping-pong.
#[derive(Debug, Clone)]
pub struct ProbeOptions {
    /// Zenoh endpoints to listen on (`tcp/ADDR:PORT`).
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to.
    pub connect: Vec<String>,
    /// Zenoh configuration entries set after the bridge's own, as for a bridge.
    pub zenoh_overrides: Vec<(String, String)>,
    /// Message size, bytes (at least [`MIN_SIZE`]); a 4-hunter world tick is 136.
    pub size: usize,
    /// Timed messages (the ping only), after `warmup` untimed ones.
    pub pings: usize,
    pub warmup: usize,
    /// Pause between an answer and the next message (the ping only).
    pub gap: Duration,
}

/// What the ping measured, µs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ProbeReport {
    pub size: usize,
    /// Messages timed; the lost ones (no answer within a second) are counted apart.
    pub pings: usize,
    pub lost: usize,
    /// Ping's `put()` called → the pong's callback has the message.
    pub out: HopSummary,
    /// Pong's `put()` called → the ping's callback has the answer.
    pub back: HopSummary,
    /// Time inside the ping's `put()` (part of `out`).
    pub put_call: HopSummary,
    /// Ping's `put()` → the answer in the ping's callback (includes the pong's hand-off to
    /// its putting thread).
    pub round_trip: HopSummary,
}

/// The stamps of one message: sequence number, ping's put, pong's arrival, pong's put.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Stamps {
    seq: u64,
    ping_put: u64,
    pong_arrived: u64,
    pong_put: u64,
}

impl Stamps {
    fn write(&self, size: usize) -> Vec<u8> {
        let mut v = vec![0u8; size.max(MIN_SIZE)];
        for (i, x) in [self.seq, self.ping_put, self.pong_arrived, self.pong_put]
            .into_iter()
            .enumerate()
        {
            v[i * 8..i * 8 + 8].copy_from_slice(&x.to_le_bytes());
        }
        v
    }

    fn read(bytes: &[u8]) -> Option<Stamps> {
        let at = |i: usize| -> Option<u64> {
            Some(u64::from_le_bytes(
                bytes.get(i * 8..i * 8 + 8)?.try_into().ok()?,
            ))
        };
        Some(Stamps {
            seq: at(0)?,
            ping_put: at(1)?,
            pong_arrived: at(2)?,
            pong_put: at(3)?,
        })
    }
}

fn session(opts: &ProbeOptions) -> Result<zenoh::Session, BridgeError> {
    let config = super::run::session_config(&opts.listen, &opts.connect, &opts.zenoh_overrides)?;
    zenoh::open(config)
        .wait()
        .map_err(super::run::zenoh_err("opening the session"))
}

/// A subscriber and the messages its callback hands over, each with its arrival time.
type Arrivals = (zenoh::pubsub::Subscriber<()>, Receiver<(Stamps, u64)>);

/// Messages from Zenoh with their arrival time, handed from the callback to a plain thread.
fn subscribe(session: &zenoh::Session, key: &'static str) -> Result<Arrivals, BridgeError> {
    let (tx, rx) = sync_channel::<(Stamps, u64)>(64);
    let sub = session
        .declare_subscriber(key)
        .allowed_origin(Locality::Remote)
        .callback(move |sample| {
            let arrived = monotonic_ns();
            if let Some(s) = Stamps::read(&sample.payload().to_bytes()) {
                let _ = tx.try_send((s, arrived));
            }
        })
        .wait()
        .map_err(super::run::zenoh_err(format!("subscriber on {key}")))?;
    Ok((sub, rx))
}

/// Answers every ping until the ping says it is done or `stop` is set; returns how many.
pub fn run_pong(opts: &ProbeOptions, stop: &AtomicBool) -> Result<u64, BridgeError> {
    let session = session(opts)?;
    let publisher = super::run::declare_publisher_on(&session, PONG_KEY.to_string())?;
    let (sub, rx) = subscribe(&session, PING_KEY)?;
    let mut answered = 0u64;
    while !stop.load(Ordering::SeqCst) {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok((s, _)) if s.seq == LAST => break,
            Ok((mut s, arrived)) => {
                s.pong_arrived = arrived;
                s.pong_put = monotonic_ns();
                let _ = publisher.put(s.write(opts.size)).wait();
                answered += 1;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
    }
    drop(sub);
    let _ = session.close().wait();
    Ok(answered)
}

/// Pings the pong `warmup + pings` times, one message at a time, and says how long they took.
pub fn run_ping(opts: &ProbeOptions) -> Result<ProbeReport, BridgeError> {
    if opts.size < MIN_SIZE {
        return Err(BridgeError::Config {
            key: "size".into(),
            value: opts.size.to_string(),
            reason: format!("a probe message needs at least {MIN_SIZE} bytes"),
        });
    }
    let session = session(opts)?;
    let publisher = super::run::declare_publisher_on(&session, PING_KEY.to_string())?;
    let (sub, rx) = subscribe(&session, PONG_KEY)?;
    let put = |seq: u64| -> u64 {
        let at = monotonic_ns();
        let s = Stamps {
            seq,
            ping_put: at,
            ..Stamps::default()
        };
        let _ = publisher.put(s.write(opts.size)).wait();
        at
    };
    // Until the pong answers: the link may not be up and its subscriber not yet known.
    let started = Instant::now();
    let mut seq = 0u64;
    loop {
        put(seq);
        if let Ok((s, _)) = rx.recv_timeout(Duration::from_millis(100))
            && s.seq == seq
        {
            break;
        }
        seq += 1;
        if started.elapsed() > CONNECT_WITHIN {
            return Err(BridgeError::Zenoh {
                what: "probe".into(),
                reason: format!("no answer from the pong within {CONNECT_WITHIN:?}"),
            });
        }
    }
    let (mut out, mut back, mut call, mut rtt) = (vec![], vec![], vec![], vec![]);
    let mut lost = 0;
    for k in 0..opts.warmup + opts.pings {
        std::thread::sleep(opts.gap);
        seq += 1;
        let sent = put(seq);
        let returned = monotonic_ns();
        // An answer to an older message (one counted lost) is skipped.
        let deadline = Instant::now() + ANSWER_WITHIN;
        let answer = loop {
            match rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok((s, arrived)) if s.seq == seq => break Some((s, arrived)),
                Ok(_) => {}
                Err(_) => break None,
            }
        };
        if k < opts.warmup {
            continue;
        }
        let Some((s, arrived)) = answer else {
            lost += 1;
            continue;
        };
        let ns = |from: u64, to: u64| u32::try_from(to.saturating_sub(from)).unwrap_or(u32::MAX);
        out.push(ns(s.ping_put, s.pong_arrived));
        back.push(ns(s.pong_put, arrived));
        call.push(ns(sent, returned));
        rtt.push(ns(sent, arrived));
    }
    let _ = put(LAST);
    // Time for the last message to leave before the session closes.
    std::thread::sleep(Duration::from_millis(50));
    drop(sub);
    let _ = session.close().wait();
    Ok(ProbeReport {
        size: opts.size,
        pings: out.len(),
        lost,
        out: HopSummary::of(&mut out),
        back: HopSummary::of(&mut back),
        put_call: HopSummary::of(&mut call),
        round_trip: HopSummary::of(&mut rtt),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_survive_the_wire_and_short_messages_are_refused() {
        let s = Stamps {
            seq: 7,
            ping_put: 1,
            pong_arrived: 2,
            pong_put: u64::MAX - 1,
        };
        let bytes = s.write(136);
        assert_eq!(bytes.len(), 136);
        assert_eq!(Stamps::read(&bytes), Some(s));
        assert_eq!(Stamps::read(&bytes[..MIN_SIZE - 1]), None);
        assert_eq!(s.write(4).len(), MIN_SIZE);
    }

    #[test]
    fn a_ping_pong_over_tcp_loopback_answers_every_message() {
        // A free port, taken from the OS, so parallel tests do not collide.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .expect("a free port");
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let opts = ProbeOptions {
            listen: vec![endpoint.clone()],
            connect: Vec::new(),
            zenoh_overrides: Vec::new(),
            size: 136,
            pings: 20,
            warmup: 2,
            gap: Duration::from_millis(1),
        };
        let pong_opts = ProbeOptions {
            listen: Vec::new(),
            connect: vec![endpoint],
            ..opts.clone()
        };
        let stop = AtomicBool::new(false);
        let report = std::thread::scope(|s| {
            let pong = s.spawn(|| run_pong(&pong_opts, &stop));
            let report = run_ping(&opts);
            stop.store(true, Ordering::SeqCst);
            let answered = pong.join().expect("pong thread").expect("pong");
            assert!(answered >= 22, "the pong answered {answered}");
            report
        })
        .expect("ping");
        assert_eq!(report.pings + report.lost, 20);
        assert!(report.pings >= 18, "{report:?}");
        assert!(report.out.p50_us > 0.0 && report.round_trip.p50_us >= report.out.p50_us);
    }
}
