//! Attaching the view to a running swarm: it subscribes to the world ticks, the robots'
//! states, the target and the map over iceoryx2 like any other observer, asks the launcher
//! for its process table twice a second (the `swarm-ctl` request/reply), and sends kill and
//! restart requests for the selected robot. It never publishes anything the hunt reads, so
//! attaching or leaving changes nothing in the hunt.

use super::ViewError;
use super::state::{ProcessKind, ProcessRow, RobotView, ViewState};
use crate::ipc::{Flow, SwarmNode, SwarmScope, monotonic_ns};
use crate::swarm::convert::map_from_shm;
use glam::Vec2;
use hfc_core::hfc::Role;
use iceoryx2::prelude::SignalHandlingMode;
use shm_layout::control::{REQUEST_KILL, REQUEST_RESTART, REQUEST_STATUS, TARGET_ALL};
use shm_layout::header::SENDER_CONTROL;
use shm_layout::{ControlReply, ControlRequest, Header, Service};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The role of a shared-memory role code.
pub fn role_of(code: u8) -> Role {
    use shm_layout::robot_to_world::role;
    match code {
        role::LEADER => Role::Leader,
        role::FOLLOWER => Role::Follower,
        role::ANTAGONIST => Role::Antagonist,
        _ => Role::None,
    }
}

/// The swarm as the view sees it: its ports and what they delivered.
pub struct LiveSwarm {
    node: SwarmNode,
    ticks: crate::ipc::SliceSubscriber<shm_layout::RobotSlot, shm_layout::WorldTick>,
    states: crate::ipc::TopicSubscriber<shm_layout::RobotState>,
    target: crate::ipc::TopicSubscriber<shm_layout::TargetState>,
    map: crate::ipc::SliceSubscriber<shm_layout::Obstacle, shm_layout::MapInfo>,
    requests: crate::ipc::TopicPublisher<ControlRequest>,
    replies: crate::ipc::TopicSubscriber<ControlReply>,
    /// The slots of the newest tick drained.
    slots: Vec<shm_layout::RobotSlot>,
    /// Requests not answered yet: (sequence, kind, robot, first sent).
    pending: Vec<(u64, u8, u32, Instant)>,
    last_status: Instant,
    last_reply: Option<Instant>,
    started: Instant,
    recent: VecDeque<(Instant, u64)>,
    seq: u64,
    scope: SwarmScope,
}

impl LiveSwarm {
    /// Open the swarm's services as an observer.
    pub fn attach(scope: &SwarmScope) -> Result<LiveSwarm, ViewError> {
        Self::attach_with(scope, SignalHandlingMode::HandleTerminationRequests)
    }

    /// As [`LiveSwarm::attach`], choosing whether iceoryx2 installs its SIGINT/SIGTERM
    /// handlers (`Disabled` inside `swarm-launch --view`, whose own handler must stay).
    pub fn attach_with(
        scope: &SwarmScope,
        signals: SignalHandlingMode,
    ) -> Result<LiveSwarm, ViewError> {
        let node = SwarmNode::create_with_signal_handling(
            scope,
            &format!("top-{}", std::process::id()),
            signals,
        )?;
        Ok(LiveSwarm {
            ticks: node.slice_subscriber(Service::WorldTick)?,
            states: node.subscriber(Service::RobotState)?,
            target: node.subscriber(Service::TargetState)?,
            map: node.slice_subscriber(Service::Map)?,
            requests: node.publisher(Service::ControlRequest)?,
            replies: node.subscriber(Service::ControlReply)?,
            node,
            slots: Vec::new(),
            pending: Vec::new(),
            last_status: Instant::now() - Duration::from_secs(1),
            last_reply: None,
            started: Instant::now(),
            recent: VecDeque::new(),
            seq: monotonic_ns() ^ ((std::process::id() as u64) << 40),
            scope: scope.clone(),
        })
    }

    /// Whether SIGINT/SIGTERM asked this process to stop.
    pub fn termination_requested(&self) -> bool {
        self.node.termination_requested()
    }

    /// The launcher's control token, read when a request is sent (the launcher may have
    /// written it after the view attached); zeros without one (only status is answered).
    fn token(&self) -> [u64; 2] {
        crate::launch::token::ControlToken::read(&self.scope).map_or([0; 2], |t| t.value)
    }

    fn request(&mut self, kind: u8, robot: u32) -> Result<(), ViewError> {
        self.seq = self.seq.wrapping_add(1);
        let req = ControlRequest {
            header: Header::new(SENDER_CONTROL, 0, self.seq, monotonic_ns()),
            kind,
            _pad: [0; 3],
            robot_id: robot,
            token: self.token(),
        };
        self.requests.send(&req)?;
        self.pending.push((self.seq, kind, robot, Instant::now()));
        Ok(())
    }

    /// Ask the launcher to kill (SIGKILL) robot `id`.
    pub fn kill(&mut self, id: usize) -> Result<(), ViewError> {
        self.request(REQUEST_KILL, id as u32)
    }

    /// Ask the launcher to restart robot `id`.
    pub fn restart(&mut self, id: usize) -> Result<(), ViewError> {
        self.request(REQUEST_RESTART, id as u32)
    }

    /// Take in everything that arrived; update `s` unless it is paused.
    pub fn poll(&mut self, s: &mut ViewState) -> Result<(), ViewError> {
        let frozen = s.paused;
        self.map.drain(|info, obstacles| {
            if !frozen && let Some(m) = map_from_shm(info, obstacles) {
                s.map = Some(m);
            }
            Flow::Continue
        })?;
        // The newest tick's header; its slots are copied into `self.slots` (no allocation per
        // tick once it has grown).
        let mut newest: Option<shm_layout::WorldTick> = None;
        let slots = &mut self.slots;
        self.ticks.drain(|t, ts| {
            if newest.is_none_or(|n| t.tick >= n.tick) {
                newest = Some(*t);
                slots.clear();
                slots.extend_from_slice(ts);
            }
            Flow::Continue
        })?;
        let now = Instant::now();
        if let Some(t) = newest {
            self.recent.push_back((now, t.tick));
            let age = monotonic_ns().saturating_sub(t.header.timestamp_ns);
            if !frozen {
                let n = (t.robot_count as usize).min(self.slots.len());
                s.robots.resize(
                    n,
                    RobotView {
                        pose: Vec2::ZERO,
                        fitness: 0.0,
                        alive: false,
                        generation: 0,
                        role: Role::None,
                        dp: None,
                    },
                );
                for (r, slot) in s.robots.iter_mut().zip(&self.slots[..n]) {
                    r.pose = Vec2::from(slot.pose);
                    r.fitness = slot.fitness;
                    r.alive = slot.alive != 0;
                    r.generation = slot.generation;
                }
                s.tick = t.tick;
                s.iteration = t.iteration;
                s.captured = t.captured != 0;
                s.done = t.done != 0;
                s.latency_us = Some(age as f64 / 1e3);
            }
        }
        while self
            .recent
            .front()
            .is_some_and(|(at, _)| now.duration_since(*at) > Duration::from_secs(1))
        {
            self.recent.pop_front();
        }
        if let (Some(a), Some(b)) = (self.recent.front(), self.recent.back()) {
            let dt = b.0.duration_since(a.0).as_secs_f64();
            if dt > 0.05 && !frozen {
                s.tick_rate = (b.1 - a.1) as f64 / dt;
            }
        }
        self.states.drain(|st| {
            let id = st.header.robot_id as usize;
            if !frozen && let Some(r) = s.robots.get_mut(id) {
                r.role = role_of(st.role);
                r.dp = (st.flags & shm_layout::robot_to_world::flags::DP_VALID != 0)
                    .then(|| Vec2::from(st.dp));
            }
            Flow::Continue
        })?;
        self.target.drain(|t| {
            if !frozen {
                let m = crate::swarm::convert::target_msg_from_shm(t);
                s.target = Some(m.position);
                s.targets.clear();
                s.targets.extend(
                    m.targets
                        .iter()
                        .map(|p| (p.position, p.capture_iteration.is_some())),
                );
            }
            Flow::Continue
        })?;
        if now.duration_since(self.last_status) >= Duration::from_millis(500) {
            self.last_status = now;
            self.pending.retain(|p| {
                p.1 != REQUEST_STATUS && now.duration_since(p.3) < Duration::from_secs(5)
            });
            // Kill and restart requests are resent until answered: the launcher acts on a
            // sequence number once.
            for p in self.pending.clone() {
                let req = ControlRequest {
                    header: Header::new(SENDER_CONTROL, 0, p.0, monotonic_ns()),
                    kind: p.1,
                    _pad: [0; 3],
                    robot_id: p.2,
                    token: self.token(),
                };
                self.requests.send(&req)?;
            }
            self.request(REQUEST_STATUS, TARGET_ALL)?;
        }
        let mut answered = Vec::new();
        self.replies.drain(|r| {
            answered.push(*r);
            Flow::Continue
        })?;
        for r in answered {
            let Some(k) = self.pending.iter().position(|p| p.0 == r.request_sequence) else {
                continue;
            };
            let (_, kind, robot, _) = self.pending.remove(k);
            self.last_reply = Some(now);
            let n = (r.entry_count as usize).min(r.entries.len());
            s.processes = r.entries[..n]
                .iter()
                .map(|e| ProcessRow {
                    kind: ProcessKind::from_code(e.kind),
                    id: e.id,
                    pid: e.pid,
                    generation: e.generation,
                    restarts: e.restarts,
                    last_tick: e.last_tick,
                    alive: e.alive != 0,
                })
                .collect();
            match kind {
                REQUEST_KILL | REQUEST_RESTART => {
                    let what = if kind == REQUEST_KILL {
                        "kill"
                    } else {
                        "restart"
                    };
                    s.message = if r.accepted != 0 {
                        format!("{what} robot {robot}: done")
                    } else {
                        format!("{what} robot {robot}: refused (not running)")
                    };
                }
                _ => {}
            }
        }
        let silent = self
            .last_reply
            .map_or(now.duration_since(self.started), |t| now.duration_since(t));
        if silent > Duration::from_secs(3) && s.message.is_empty() {
            s.message = "no launcher answers (is the swarm running?)".into();
        } else if silent <= Duration::from_secs(3) && s.message.starts_with("no launcher") {
            s.message.clear();
        }
        Ok(())
    }
}
