//! Where a forwarded sample's time goes, hop by hop, as the bridge sees it: the publisher's
//! send time (the [`Header`](shm_layout::Header)'s `timestamp_ns`), the export thread taking
//! the sample from the bus, the put on Zenoh (its time travels in the attachment), the other
//! bridge's Zenoh callback, its injecting thread and the injection; and across the two
//! directions, a robot's turnaround (tick injected → its state published) and the world host's
//! bridged round trip (tick published → the last remote state for it injected).
//!
//! Every time is `CLOCK_MONOTONIC` ([`hfc_runtime::ipc::monotonic_ns`]): comparable between
//! the processes of one machine, so also between the network-namespace "hosts" of
//! `swarm bench bridge`, but not between real hosts, where the [`Hop::Zenoh`] figure means
//! nothing (a difference that is negative or over [`MAX_NS`] is not recorded). The others are
//! taken on one host each. Pure bookkeeping: no I/O.

use std::collections::BTreeMap;

/// A difference above this (10 s) is a clock of another host or a start-up wait: not a hop.
pub const MAX_NS: u64 = 10_000_000_000;

/// Samples kept per hop and service; later ones are not recorded (a long hunt's first
/// million samples are its figures).
pub const MAX_SAMPLES: usize = 1 << 20;

/// One stretch of a sample's way from its publisher to its subscriber on another host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hop {
    /// The publisher's send (header timestamp) → the bridge's export thread has the sample
    /// (iceoryx2 and the thread's wake-up).
    BusToBridge,
    /// The export thread has the sample → `put` is called (copies, checks, encoding).
    Encode,
    /// Time spent inside `put` (part of [`Hop::Zenoh`]).
    PutCall,
    /// `put` called → the other bridge's Zenoh callback has the message (Zenoh's transmit
    /// path, the link, Zenoh's receive path). Needs one clock on both sides.
    Zenoh,
    /// The Zenoh callback → the bridge's injecting thread has the message.
    Handoff,
    /// The injecting thread has the message → it is on the local bus (decoding, admission,
    /// the iceoryx2 send and notification).
    Inject,
    /// On a robots' host: a tick injected → a local robot's state for that tick published
    /// (the robot's wake-up, policy and send).
    RobotTurnaround,
    /// On the world's host: the world published a tick → the last remote robot state for
    /// that tick injected by this bridge.
    BridgedRoundTrip,
}

impl Hop {
    /// The name used in the statistics (`snake_case`, as serialized).
    pub fn name(self) -> &'static str {
        match self {
            Hop::BusToBridge => "bus_to_bridge",
            Hop::Encode => "encode",
            Hop::PutCall => "put_call",
            Hop::Zenoh => "zenoh",
            Hop::Handoff => "handoff",
            Hop::Inject => "inject",
            Hop::RobotTurnaround => "robot_turnaround",
            Hop::BridgedRoundTrip => "bridged_round_trip",
        }
    }
}

/// Percentiles of one hop, µs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HopSummary {
    pub samples: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
}

impl HopSummary {
    /// The percentiles (nearest rank) of durations in nanoseconds; all zero for none.
    pub fn of(ns: &mut [u32]) -> HopSummary {
        if ns.is_empty() {
            return HopSummary {
                samples: 0,
                p50_us: 0.0,
                p90_us: 0.0,
                p99_us: 0.0,
            };
        }
        ns.sort_unstable();
        let at = |q: f64| {
            let i = ((ns.len() - 1) as f64 * q).round() as usize;
            f64::from(ns[i.min(ns.len() - 1)]) / 1e3
        };
        HopSummary {
            samples: ns.len() as u64,
            p50_us: at(0.5),
            p90_us: at(0.9),
            p99_us: at(0.99),
        }
    }
}

/// The recorded durations, by service (topic name tail, e.g. `world/tick`) and hop.
#[derive(Debug, Clone, Default)]
pub struct HopLog {
    samples: BTreeMap<String, BTreeMap<Hop, Vec<u32>>>,
}

impl HopLog {
    /// Records `to_ns - from_ns` for `hop` of `service`, unless it is negative or over
    /// [`MAX_NS`] (another host's clock, a start-up wait) or the hop has [`MAX_SAMPLES`].
    pub fn record(&mut self, service: &str, hop: Hop, from_ns: u64, to_ns: u64) {
        let Some(d) = to_ns.checked_sub(from_ns).filter(|d| *d <= MAX_NS) else {
            return;
        };
        // No allocation once the service is known: this runs for every forwarded sample.
        let hops = match self.samples.get_mut(service) {
            Some(h) => h,
            None => self.samples.entry(service.to_string()).or_default(),
        };
        let v = hops.entry(hop).or_default();
        if v.len() < MAX_SAMPLES {
            v.push(u32::try_from(d).unwrap_or(u32::MAX));
        }
    }

    /// Percentiles per `<service>/<hop>` (e.g. `world/tick/bus_to_bridge`).
    pub fn summary(&self) -> BTreeMap<String, HopSummary> {
        self.samples
            .iter()
            .flat_map(|(service, hops)| hops.iter().map(move |(hop, v)| (service, hop, v)))
            .filter(|(_, _, v)| !v.is_empty())
            .map(|(service, hop, v)| {
                (
                    format!("{service}/{}", hop.name()),
                    HopSummary::of(&mut v.clone()),
                )
            })
            .collect()
    }
}

/// What one bridge thread must know of another's samples to time the hops that span both
/// directions ([`Hop::RobotTurnaround`], [`Hop::BridgedRoundTrip`]).
#[derive(Debug, Clone, Default)]
pub struct TickMarks {
    /// World's host: the newest tick exported, its publish time, and when this bridge last
    /// injected a remote robot's state for it.
    exported: Option<(u64, u64, Option<u64>)>,
    /// Robots' host: the newest tick injected and when.
    injected: Option<(u64, u64)>,
}

impl TickMarks {
    /// The world's host exported tick `tick` published at `published_ns`: the previous tick's
    /// bridged round trip is complete, and returned as (publish, last state injected).
    pub fn tick_exported(&mut self, tick: u64, published_ns: u64) -> Option<(u64, u64)> {
        if self.exported.is_some_and(|(t, _, _)| t == tick) {
            return None;
        }
        let (_, published, last) = self.exported.replace((tick, published_ns, None))?;
        last.map(|l| (published, l))
    }

    /// The world's host injected a remote robot's state for `tick` at `now_ns`.
    pub fn state_injected(&mut self, tick: u64, now_ns: u64) {
        if let Some((t, _, last)) = &mut self.exported
            && *t == tick
        {
            *last = Some(now_ns);
        }
    }

    /// A robots' host injected tick `tick` at `now_ns`.
    pub fn tick_injected(&mut self, tick: u64, now_ns: u64) {
        self.injected = Some((tick, now_ns));
    }

    /// When a robots' host injected `tick`, if that is the newest it injected.
    pub fn injected_at(&self, tick: u64) -> Option<u64> {
        self.injected.filter(|(t, _)| *t == tick).map(|(_, at)| at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_per_service_and_hop() {
        let mut log = HopLog::default();
        for us in 1..=100u64 {
            log.record("world/tick", Hop::Zenoh, 1_000, 1_000 + us * 1_000);
        }
        // Another host's clock, or a wait of minutes: not a hop.
        log.record("world/tick", Hop::Zenoh, 5_000, 1_000);
        log.record("world/tick", Hop::Zenoh, 0, MAX_NS + 1);
        log.record("robot/state", Hop::Inject, 0, 2_500);
        let s = log.summary();
        let z = s["world/tick/zenoh"];
        assert_eq!(z.samples, 100);
        assert_eq!((z.p50_us, z.p90_us, z.p99_us), (51.0, 90.0, 99.0));
        assert_eq!(s["robot/state/inject"].p50_us, 2.5);
        assert_eq!(s.len(), 2);
    }

    #[test]
    fn marks_pair_a_tick_with_its_answers() {
        let mut m = TickMarks::default();
        assert_eq!(m.tick_exported(1, 100), None);
        m.state_injected(0, 150); // an answer to an older tick: ignored
        m.state_injected(1, 180);
        m.state_injected(1, 220);
        assert_eq!(m.tick_exported(2, 300), Some((100, 220)));
        // No answer to tick 2 came: nothing for it.
        assert_eq!(m.tick_exported(3, 400), None);
        m.tick_injected(7, 50);
        assert_eq!(m.injected_at(7), Some(50));
        assert_eq!(m.injected_at(6), None);
    }
}
