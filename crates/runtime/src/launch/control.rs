//! The client side of a swarm's control service: one request (status, kill, restart, stop)
//! sent to the swarm's launcher and its reply awaited, as `swarm-ctl` does it.
//!
//! Invariants: a request is resent until its reply (matched by sequence number) arrives or
//! the timeout passes; the launcher acts on a sequence number once, so resending is safe.
//! Asking a stopped swarm leaves nothing behind: the client's node and ports go when it
//! returns.

use super::token::ControlToken;
use crate::ipc::monotonic_ns;
use crate::ipc::{Flow, IpcError, SwarmNode, SwarmScope, TopicSubscriber, WaitStrategy};
use shm_layout::header::SENDER_CONTROL;
use shm_layout::{ControlReply, ControlRequest, Header, Refusals, Service, WorldHealth};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// How long a status request waits for the world's health report after the launcher
/// answered.
pub const HEALTH_WAIT: Duration = Duration::from_millis(1000);

/// What the launcher answered.
#[derive(Debug, Clone)]
pub struct Answer {
    pub reply: ControlReply,
    /// The world's newest health report (asked for with `with_health`; None if none came).
    pub health: Option<WorldHealth>,
    /// With `with_health`: each process's newest refusal report, from the processes the
    /// launcher lists (checked against the publisher's pid).
    pub refusals: Vec<Refusals>,
}

/// Send request `kind` (a `shm_layout::control::REQUEST_*`) for `robot_id` to the launcher
/// of `scope`, as node `ctl-<pid>`, and wait up to `timeout` for its reply; with
/// `with_health`, also the world's newest health report. `Ok(None)`: nobody answered.
pub fn request(
    scope: &SwarmScope,
    kind: u8,
    robot_id: u32,
    timeout: Duration,
    with_health: bool,
) -> Result<Option<Answer>, IpcError> {
    let node = SwarmNode::create(scope, &format!("ctl-{}", std::process::id()))?;
    let replies = node.subscriber::<ControlReply>(Service::ControlReply)?;
    // The world's counters arrive through the health service's history meanwhile.
    let health = if with_health {
        Some(node.subscriber::<WorldHealth>(Service::WorldHealth)?)
    } else {
        None
    };
    let refusals = if with_health {
        Some(node.subscriber::<Refusals>(Service::Refusals)?)
    } else {
        None
    };
    let requests = node.publisher::<ControlRequest>(Service::ControlRequest)?;
    let seq = monotonic_ns() ^ ((std::process::id() as u64) << 40);
    // Without the launcher's token file a status can still be asked; anything else is
    // refused by the launcher (`super::token`).
    let token = ControlToken::read(scope);
    let req = ControlRequest {
        header: Header::new(SENDER_CONTROL, 0, seq, monotonic_ns()),
        kind,
        _pad: [0; 3],
        robot_id,
        token: token.map_or([0; 2], |t| t.value),
    };
    // Replies are taken only from the launcher the token names (any launcher without it).
    let launcher = token.map(|t| t.launcher_pid);
    let give_up = Instant::now() + timeout;
    let mut reply: Option<ControlReply> = None;
    while reply.is_none() && Instant::now() < give_up {
        // Resent until answered: the launcher acts on a sequence number once.
        requests.send(&req)?;
        let until = (Instant::now() + Duration::from_millis(200)).min(give_up);
        replies.receive_until_from(until, WaitStrategy::Block, |r, from| {
            let from_launcher = launcher.is_none_or(|pid| from.pid == Some(pid));
            if from_launcher && r.request_sequence == seq {
                reply = Some(*r);
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
    }
    let Some(reply) = reply else {
        drop((replies, health, refusals, requests, node));
        return Ok(None);
    };
    // The world's health only from the world the launcher reports.
    let world_pid = reply.entries[..(reply.entry_count as usize).min(reply.entries.len())]
        .iter()
        .find(|e| e.kind == shm_layout::control::PROCESS_WORLD && e.alive != 0)
        .map(|e| e.pid);
    let health = match &health {
        Some(sub) => newest_health(sub, Instant::now() + HEALTH_WAIT, world_pid)?,
        None => None,
    };
    let refusals = match &refusals {
        Some(sub) => newest_refusals(sub, &reply, launcher)?,
        None => Vec::new(),
    };
    Ok(Some(Answer {
        reply,
        health,
        refusals,
    }))
}

/// The newest refusal report of every process in `reply`'s table and of the launcher, each
/// taken only from that process's own publisher. Processes hand their newest report to a new
/// observer within [`REPORT_EVERY`](crate::swarm::refusals::REPORT_EVERY), so this listens
/// for twice that.
fn newest_refusals(
    sub: &TopicSubscriber<Refusals>,
    reply: &ControlReply,
    launcher: Option<u32>,
) -> Result<Vec<Refusals>, IpcError> {
    let entries = &reply.entries[..(reply.entry_count as usize).min(reply.entries.len())];
    let mut newest: BTreeMap<u32, Refusals> = BTreeMap::new();
    let until = Instant::now() + 2 * crate::swarm::refusals::REPORT_EVERY;
    sub.receive_until_from(until, WaitStrategy::Block, |r, from| {
        let listed = entries.iter().any(|e| e.pid == r.pid && e.pid != 0);
        if (listed || launcher == Some(r.pid)) && from.pid == Some(r.pid) {
            newest.insert(r.pid, *r);
        }
        Flow::Continue
    })?;
    Ok(newest.into_values().collect())
}

/// The newest health report: one already there, else the first to arrive before `until`.
fn newest_health(
    sub: &TopicSubscriber<WorldHealth>,
    until: Instant,
    world_pid: Option<u32>,
) -> Result<Option<WorldHealth>, IpcError> {
    let mut newest: Option<WorldHealth> = None;
    let from_world = |from: crate::ipc::Sender| world_pid.is_none_or(|p| from.pid == Some(p));
    sub.drain_from(|h, from| {
        if from_world(from) {
            newest = Some(*h);
        }
        Flow::Continue
    })?;
    if newest.is_none() {
        sub.receive_until_from(until, WaitStrategy::Block, |h, from| {
            if from_world(from) {
                newest = Some(*h);
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
    }
    Ok(newest)
}

/// A health report's non-zero drop counters by reason name (`NonFinite`, `WrongId`, …).
pub fn drops_by_name(h: &WorldHealth) -> BTreeMap<String, u64> {
    crate::swarm::refusals::by_name(&h.drops)
}
