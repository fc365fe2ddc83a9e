//! The client side of a swarm's control service: one request (status, kill, restart, stop)
//! sent to the swarm's launcher and its reply awaited, as `swarm-ctl` does it.
//!
//! Invariants: a request is resent until its reply (matched by sequence number) arrives or
//! the timeout passes; the launcher acts on a sequence number once, so resending is safe.
//! When nobody answers, the node counter this client's own node made is released again, so
//! asking a stopped swarm leaves nothing behind in shared memory.

use crate::ipc::monotonic_ns;
use crate::ipc::{Flow, IpcError, SwarmNode, SwarmScope, TopicSubscriber, WaitStrategy};
use hfc_core::lockstep::DropReason;
use shm_layout::header::SENDER_CONTROL;
use shm_layout::{ControlReply, ControlRequest, Header, Service, WorldHealth};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// How long a status request waits for the world's health report after the launcher
/// answered.
pub const HEALTH_WAIT: Duration = Duration::from_millis(1000);

/// What the launcher answered.
#[derive(Debug, Clone, Copy)]
pub struct Answer {
    pub reply: ControlReply,
    /// The world's newest health report (asked for with `with_health`; None if none came).
    pub health: Option<WorldHealth>,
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
    let requests = node.publisher::<ControlRequest>(Service::ControlRequest)?;
    let seq = monotonic_ns() ^ ((std::process::id() as u64) << 40);
    let req = ControlRequest {
        header: Header::new(SENDER_CONTROL, 0, seq, monotonic_ns()),
        kind,
        _pad: [0; 3],
        robot_id,
    };
    let give_up = Instant::now() + timeout;
    let mut reply: Option<ControlReply> = None;
    while reply.is_none() && Instant::now() < give_up {
        // Resent until answered: the launcher acts on a sequence number once.
        requests.send(&req)?;
        let until = (Instant::now() + Duration::from_millis(200)).min(give_up);
        replies.receive_until(until, WaitStrategy::Block, |r| {
            if r.request_sequence == seq {
                reply = Some(*r);
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
    }
    let Some(reply) = reply else {
        drop((replies, health, requests, node));
        let _ = scope.release_namespace();
        return Ok(None);
    };
    let health = match &health {
        Some(sub) => newest_health(sub, Instant::now() + HEALTH_WAIT)?,
        None => None,
    };
    Ok(Some(Answer { reply, health }))
}

/// The newest health report: one already there, else the first to arrive before `until`.
fn newest_health(
    sub: &TopicSubscriber<WorldHealth>,
    until: Instant,
) -> Result<Option<WorldHealth>, IpcError> {
    let mut newest: Option<WorldHealth> = None;
    sub.drain(|h| {
        newest = Some(*h);
        Flow::Continue
    })?;
    if newest.is_none() {
        sub.receive_until(until, WaitStrategy::Block, |h| {
            newest = Some(*h);
            Flow::Stop
        })?;
    }
    Ok(newest)
}

/// A health report's non-zero drop counters by reason name (`NonFinite`, `WrongId`, …).
pub fn drops_by_name(h: &WorldHealth) -> BTreeMap<String, u64> {
    DropReason::ALL
        .iter()
        .filter(|r| h.drops[r.index()] > 0)
        .map(|r| (format!("{r:?}"), h.drops[r.index()]))
        .collect()
}
