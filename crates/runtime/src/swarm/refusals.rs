//! A process's report of the messages it refused, for observers (`swarm-ctl status`): the
//! counts by reason, published on the swarm's refusals service when they changed, at most
//! every [`REPORT_EVERY`]; in between, observers that connected get the newest report from
//! the service's history, handed over at the same pace.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use hfc_core::lockstep::DropReason;
use shm_layout::{Header, MAX_DROP_REASONS, Refusals, Service};

use crate::ipc::{IpcError, SwarmNode, TopicPublisher, monotonic_ns};

/// The shortest time between two reports.
pub const REPORT_EVERY: Duration = Duration::from_millis(200);

/// Publishes one process's refusal counts.
#[derive(Debug)]
pub struct RefusalReport {
    publisher: TopicPublisher<Refusals>,
    sender_id: u32,
    generation: u32,
    sequence: u64,
    sent: [u64; MAX_DROP_REASONS],
    last: Option<Instant>,
}

impl RefusalReport {
    /// A report of the process `sender_id` (a robot id or a `SENDER_*` constant).
    pub fn open(node: &SwarmNode, sender_id: u32, generation: u32) -> Result<Self, IpcError> {
        Ok(Self {
            publisher: node.publisher(Service::Refusals)?,
            sender_id,
            generation,
            sequence: 0,
            sent: [0; MAX_DROP_REASONS],
            last: None,
        })
    }

    /// Whether a report would be published now if the counts changed.
    pub fn is_due(&self) -> bool {
        self.last.is_none_or(|t| t.elapsed() >= REPORT_EVERY)
    }

    /// Publishes `drops` if they changed since the last report and [`REPORT_EVERY`] passed
    /// (`force`: whenever they changed).
    pub fn update(
        &mut self,
        drops: &BTreeMap<DropReason, u64>,
        force: bool,
    ) -> Result<(), IpcError> {
        let counts = counts_of(drops);
        let due = force || self.is_due();
        if !due {
            return Ok(());
        }
        if counts == self.sent {
            // Nothing new: only hand the newest report (history) to observers that
            // connected since.
            self.last = Some(Instant::now());
            return self.publisher.update_connections();
        }
        self.sequence += 1;
        let header = Header::new(
            self.sender_id,
            self.generation,
            self.sequence,
            monotonic_ns(),
        );
        self.publisher.send(&Refusals {
            header,
            pid: std::process::id(),
            _pad: 0,
            drops: counts,
        })?;
        self.sent = counts;
        self.last = Some(Instant::now());
        Ok(())
    }
}

/// The counters of `drops` by reason index.
pub fn counts_of(drops: &BTreeMap<DropReason, u64>) -> [u64; MAX_DROP_REASONS] {
    let mut out = [0; MAX_DROP_REASONS];
    for (reason, n) in drops {
        out[reason.index()] = *n;
    }
    out
}

/// The non-zero counters of a report, by reason name.
pub fn by_name(drops: &[u64; MAX_DROP_REASONS]) -> BTreeMap<String, u64> {
    DropReason::ALL
        .iter()
        .filter(|r| drops[r.index()] > 0)
        .map(|r| (format!("{r:?}"), drops[r.index()]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_round_trip_by_reason() {
        let mut drops = BTreeMap::new();
        drops.insert(DropReason::Impostor, 7);
        drops.insert(DropReason::BadField, 2);
        let counts = counts_of(&drops);
        let named = by_name(&counts);
        assert_eq!(named.len(), 2);
        assert_eq!(named["Impostor"], 7);
        assert_eq!(named["BadField"], 2);
    }
}
