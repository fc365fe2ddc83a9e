//! The world's side of the lock-step protocol, as a pure state machine: which robot states
//! are admitted to tick t, which robots the world still waits for, who missed a deadline,
//! who is lost, who (re)joins.
//!
//! Rules (docs/ARCHITECTURE.md, "Generations and faults"):
//! - A slot accepts commands only from its registered generation. A message of an older
//!   generation is dropped and counted (`dropped_stale`); one of a newer generation is an
//!   announcement: the new incarnation is registered at the start of the next tick, never in
//!   the middle of one.
//! - A message for another tick than the current one, a repeated or decreasing sequence
//!   number, a non-finite or out-of-world pose, a velocity above the speed limit, a wrong
//!   layout version or a robot id that does not match its slot is dropped and counted by
//!   reason; the slot's state is unaffected.
//! - Only the process that owns a slot speaks for it ([`crate::sender`]): a message published
//!   by any other process while the owner lives is dropped as `Impostor` before any field is
//!   read, so no header it writes (generation, sequence, tick) can change the slot. A slot
//!   changes owner only when its owner has ended: at a new generation's registration, or when
//!   the first message after a world restart arrives. A state's `pid` must be its publisher's
//!   (or [`PID_REMOTE`], from a bridge).
//! - A state whose role or flags a robot never sends is dropped as `BadField`, as is one of
//!   another iteration than the tick's.
//! - `lost_after` missed deadlines in a row mark a robot lost: it takes no role and its body
//!   stays as an obstacle. A lost robot that speaks again (same generation, current tick)
//!   rejoins at the next tick.

use crate::sender::{Processes, Rejection, SenderGate};
use glam::Vec2;
use serde::Serialize;
use std::collections::BTreeMap;

/// [`RobotReport::pid`] of a state that reached this host through a bridge: its process runs
/// on another host and cannot be probed here (no process has pid 0).
pub const PID_REMOTE: u32 = 0;

/// Why a robot message was not admitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DropReason {
    /// From an older generation than the slot's registered one.
    StaleGeneration,
    /// For another tick than the current one.
    WrongTick,
    /// Sequence number not above the last admitted one of that generation.
    RepeatedSequence,
    /// Layout version of another build.
    WrongLayout,
    /// Header robot id does not match the slot, or is out of range.
    WrongId,
    /// NaN or infinity in a float.
    NonFinite,
    /// The echoed pose lies outside the world.
    OutOfWorld,
    /// The commanded velocity exceeds the robot's speed limit.
    TooFast,
    /// A second state for a tick that already has one.
    Duplicate,
    /// Published by another process than the slot's live owner, or by one that may not own
    /// it ([`crate::sender`]).
    Impostor,
    /// The transport could not name the publishing process.
    UnknownSender,
    /// A field holds a value its sender never sends (an unknown flag or role, another
    /// iteration than the tick's).
    BadField,
    /// Bridge: a Zenoh message this host does not take from the network (its key is not a
    /// forwarded service of this layout, or this host publishes that service itself: the
    /// world's services where the world runs, the states of its own robots).
    NotForwarded,
    /// Bridge: a Zenoh message whose length does not fit its payload's layout.
    WrongSize,
    /// Bridge: a Zenoh message without another bridge's origin marker.
    Unmarked,
}

impl From<Rejection> for DropReason {
    fn from(r: Rejection) -> Self {
        match r {
            Rejection::Impostor => DropReason::Impostor,
            Rejection::UnknownSender => DropReason::UnknownSender,
        }
    }
}

impl DropReason {
    /// Every reason, in the order of their indices in `WorldHealth::drops`.
    pub const ALL: [DropReason; 15] = [
        DropReason::StaleGeneration,
        DropReason::WrongTick,
        DropReason::RepeatedSequence,
        DropReason::WrongLayout,
        DropReason::WrongId,
        DropReason::NonFinite,
        DropReason::OutOfWorld,
        DropReason::TooFast,
        DropReason::Duplicate,
        DropReason::Impostor,
        DropReason::UnknownSender,
        DropReason::BadField,
        DropReason::NotForwarded,
        DropReason::WrongSize,
        DropReason::Unmarked,
    ];

    /// This reason's index in `WorldHealth::drops`: its declaration order, which `ALL`
    /// follows (checked below).
    pub fn index(self) -> usize {
        self as usize
    }
}

const _: () = {
    let mut i = 0;
    while i < DropReason::ALL.len() {
        assert!(
            DropReason::ALL[i] as usize == i,
            "ALL follows the declaration order"
        );
        i += 1;
    }
};

/// A robot's message as the world sees it (transport-independent).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotReport {
    pub layout_version: u32,
    pub robot_id: u32,
    pub generation: u32,
    pub sequence: u64,
    pub tick: u64,
    pub iteration: u32,
    pub pose: Vec2,
    pub velocity: Vec2,
    pub fitness: f32,
    /// The pid the state claims (its own, or [`PID_REMOTE`]).
    pub pid: u32,
    /// The process that published the state, as the transport knows it (None: unknown).
    pub sender: Option<u32>,
    /// Role and flags hold only values a robot sends (checked by the layer that knows the
    /// layout).
    pub well_formed: bool,
}

/// What became of an offered message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The state is this tick's command for the slot.
    Accepted,
    /// A new incarnation (or a lost robot) asks to (re)join; it is registered next tick.
    Joining,
    /// Not admitted, for this reason.
    Dropped(DropReason),
}

/// A registration that takes effect at the start of a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Registration {
    pub slot: usize,
    pub generation: u32,
}

#[derive(Debug, Clone, Default)]
struct SlotState {
    generation: u32,
    alive: bool,
    misses: u32,
    last_sequence: Option<u64>,
    command: Option<Vec2>,
    joining: Option<u32>,
    joining_pid: Option<u32>,
    /// The process that asked to join (it owns the slot from its registration on).
    joining_sender: Option<u32>,
    pid: Option<u32>,
    /// The process that speaks for the slot.
    sender: SenderGate,
    /// Given up on for this tick (deadline missed).
    skipped: bool,
    /// Sequence numbers skipped by this incarnation (messages lost in transport).
    gaps: u64,
}

/// Admission of robot states to ticks.
#[derive(Debug, Clone)]
pub struct Admission {
    slots: Vec<SlotState>,
    layout_version: u32,
    world: Vec2,
    max_speed: f32,
    lost_after: u32,
    tick: u64,
    iteration: u32,
    drops: BTreeMap<DropReason, u64>,
    deadline_misses: u64,
}

impl Admission {
    /// `n` slots, all alive at generation 0 (the first start), for a world of `world` size.
    pub fn new(
        n: usize,
        layout_version: u32,
        world: Vec2,
        max_speed: f32,
        lost_after: u32,
    ) -> Self {
        Admission {
            slots: (0..n)
                .map(|_| SlotState {
                    alive: true,
                    ..SlotState::default()
                })
                .collect(),
            layout_version,
            world,
            max_speed,
            lost_after,
            tick: 0,
            iteration: 0,
            drops: BTreeMap::new(),
            deadline_misses: 0,
        }
    }

    /// Restore registrations (after a world restart): each slot's generation and liveness.
    pub fn restore(&mut self, generations: &[u32], alive: &[bool]) {
        for (i, s) in self.slots.iter_mut().enumerate() {
            s.generation = generations.get(i).copied().unwrap_or(0);
            s.alive = alive.get(i).copied().unwrap_or(false);
        }
    }

    /// Start tick `tick` of iteration `iteration`: clear last tick's commands and register
    /// the robots that asked to join. Returns the registrations (the world marks those slots
    /// alive with the generation).
    pub fn begin_tick(&mut self, tick: u64, iteration: u32) -> Vec<Registration> {
        self.tick = tick;
        self.iteration = iteration;
        let mut out = Vec::new();
        for (i, s) in self.slots.iter_mut().enumerate() {
            s.command = None;
            s.skipped = false;
            if let Some(g) = s.joining.take() {
                if g != s.generation {
                    s.last_sequence = None;
                    s.gaps = 0;
                }
                s.generation = g;
                s.alive = true;
                s.misses = 0;
                if let Some(pid) = s.joining_pid.take() {
                    s.pid = Some(pid);
                }
                if let Some(sender) = s.joining_sender.take() {
                    s.sender = SenderGate::owned_by(sender);
                }
                out.push(Registration {
                    slot: i,
                    generation: g,
                });
            }
        }
        out
    }

    /// Offer a message that arrived on slot `slot`'s service; `procs` says which processes
    /// exist and may own a slot.
    pub fn offer(&mut self, slot: usize, r: &RobotReport, procs: &dyn Processes) -> Verdict {
        let verdict = self.judge(slot, r, procs);
        if let Verdict::Dropped(reason) = verdict {
            *self.drops.entry(reason).or_insert(0) += 1;
        }
        verdict
    }

    fn judge(&mut self, slot: usize, r: &RobotReport, procs: &dyn Processes) -> Verdict {
        let verdict = self.judge_message(slot, r, procs);
        // A registered robot that answered this tick with a state that cannot be admitted
        // (NaN, outside the world, too fast) has answered: it is not waited for until the
        // deadline, and the tick counts towards the lost rule like a miss.
        if let Verdict::Dropped(
            DropReason::NonFinite | DropReason::OutOfWorld | DropReason::TooFast,
        ) = verdict
            && let Some(s) = self.slots.get_mut(slot)
            && r.generation == s.generation
            && r.tick == self.tick
            && s.alive
            && s.command.is_none()
            && !s.skipped
        {
            s.skipped = true;
            s.misses += 1;
            if s.misses >= self.lost_after {
                s.alive = false;
            }
        }
        verdict
    }

    fn judge_message(&mut self, slot: usize, r: &RobotReport, procs: &dyn Processes) -> Verdict {
        use DropReason::*;
        if slot >= self.slots.len() {
            return Verdict::Dropped(WrongId);
        }
        // Who published it comes first: nothing another process wrote is read any further.
        if let Err(rejection) = self.slots[slot].sender.would_admit(r.sender, procs) {
            return Verdict::Dropped(rejection.into());
        }
        if r.sender.is_some_and(|p| r.pid != p && r.pid != PID_REMOTE) {
            return Verdict::Dropped(Impostor);
        }
        if r.layout_version != self.layout_version {
            return Verdict::Dropped(WrongLayout);
        }
        if r.robot_id as usize != slot {
            return Verdict::Dropped(WrongId);
        }
        let (world, max_speed, tick, iteration) =
            (self.world, self.max_speed, self.tick, self.iteration);
        let s = &mut self.slots[slot];
        if !r.well_formed {
            return Verdict::Dropped(BadField);
        }
        if r.generation < s.generation {
            return Verdict::Dropped(StaleGeneration);
        }
        if !(r.pose.is_finite() && r.velocity.is_finite() && r.fitness.is_finite()) {
            return Verdict::Dropped(NonFinite);
        }
        if r.pose.x < 0.0 || r.pose.y < 0.0 || r.pose.x > world.x || r.pose.y > world.y {
            return Verdict::Dropped(OutOfWorld);
        }
        if r.velocity.length() > max_speed * 1.0001 {
            return Verdict::Dropped(TooFast);
        }
        if r.generation > s.generation {
            s.joining = Some(s.joining.map_or(r.generation, |g| g.max(r.generation)));
            s.joining_pid = Some(r.pid);
            s.joining_sender = r.sender;
            // The registered incarnation is superseded: do not wait for it any more.
            s.skipped = true;
            return Verdict::Joining;
        }
        if let Some(last) = s.last_sequence
            && r.sequence <= last
        {
            return Verdict::Dropped(RepeatedSequence);
        }
        if let Some(last) = s.last_sequence
            && r.sequence > last + 1
        {
            s.gaps += r.sequence - last - 1;
        }
        if r.tick != tick {
            s.last_sequence = Some(r.sequence);
            return Verdict::Dropped(WrongTick);
        }
        if r.iteration != iteration {
            s.last_sequence = Some(r.sequence);
            return Verdict::Dropped(BadField);
        }
        s.last_sequence = Some(r.sequence);
        s.pid = Some(r.pid);
        // The owner already, or the first process to speak for the slot at its registered
        // generation (first start, world restart, its owner ended).
        if let Some(sender) = r.sender {
            s.sender = SenderGate::owned_by(sender);
        }
        if !s.alive {
            s.joining = Some(s.generation);
            return Verdict::Joining;
        }
        if s.command.is_some() {
            return Verdict::Dropped(Duplicate);
        }
        s.command = Some(r.velocity);
        s.misses = 0;
        Verdict::Accepted
    }

    /// The current tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Alive slots that have no admitted state for this tick yet.
    pub fn waiting(&self) -> Vec<usize> {
        (0..self.slots.len())
            .filter(|&i| {
                let s = &self.slots[i];
                s.alive && s.command.is_none() && !s.skipped
            })
            .collect()
    }

    /// No alive slot is waiting any more ([`Admission::waiting`] is empty), without
    /// allocating: asked once per received state.
    pub fn all_answered(&self) -> bool {
        !self
            .slots
            .iter()
            .any(|s| s.alive && s.command.is_none() && !s.skipped)
    }

    /// Slots whose robot has spoken at least once (reported a pid).
    pub fn joined(&self) -> usize {
        self.slots.iter().filter(|s| s.pid.is_some()).count()
    }

    /// The pid slot `slot` last reported, if any.
    pub fn pid(&self, slot: usize) -> Option<u32> {
        self.slots.get(slot).and_then(|s| s.pid)
    }

    /// Slot `slot` missed this tick's deadline; returns true when that made it lost.
    pub fn miss(&mut self, slot: usize) -> bool {
        let lost_after = self.lost_after;
        let Some(s) = self.slots.get_mut(slot) else {
            return false;
        };
        if !s.alive || s.command.is_some() {
            return false;
        }
        self.deadline_misses += 1;
        s.misses += 1;
        if s.misses >= lost_after {
            s.alive = false;
            return true;
        }
        false
    }

    /// Stop waiting for slot `slot` this tick (it missed its deadline).
    pub fn skip(&mut self, slot: usize) {
        if let Some(s) = self.slots.get_mut(slot) {
            s.skipped = true;
        }
    }

    /// Mark a slot lost at once (its process is known dead).
    pub fn mark_lost(&mut self, slot: usize) {
        if let Some(s) = self.slots.get_mut(slot) {
            s.alive = false;
            s.command = None;
        }
    }

    /// This tick's commands in slot order (None: nothing admitted).
    pub fn commands(&self) -> Vec<Option<Vec2>> {
        self.slots.iter().map(|s| s.command).collect()
    }

    /// Per slot: alive (not lost).
    pub fn alive(&self) -> Vec<bool> {
        self.slots.iter().map(|s| s.alive).collect()
    }

    /// Per slot: the registered generation.
    pub fn generations(&self) -> Vec<u32> {
        self.slots.iter().map(|s| s.generation).collect()
    }

    /// Messages dropped for a stale generation.
    pub fn dropped_stale(&self) -> u64 {
        self.drops
            .get(&DropReason::StaleGeneration)
            .copied()
            .unwrap_or(0)
    }

    /// Every drop, by reason.
    pub fn drops(&self) -> &BTreeMap<DropReason, u64> {
        &self.drops
    }

    /// Per slot: sequence numbers its current incarnation skipped.
    pub fn sequence_gaps(&self) -> Vec<u64> {
        self.slots.iter().map(|s| s.gaps).collect()
    }

    /// Deadlines missed so far (all slots).
    pub fn deadline_misses(&self) -> u64 {
        self.deadline_misses
    }
}

/// How long the world waits for robots that never spoke: the start-up allowance, counted
/// from the last time a robot joined rather than from the tick's start. A host starts robot
/// processes a few per second (docs/ARCHITECTURE.md, "Limits of a host"), so a fixed
/// allowance that suits 4 robots gives up on most of 1,024 while they are still starting;
/// while robots keep joining nobody is given up on, and a robot that never comes is given
/// up on one allowance after the last one that did. Time is passed in, so the rule is
/// tested without a clock.
#[derive(Debug, Clone, Copy)]
pub struct StartupClock {
    joined: usize,
    last_join: std::time::Instant,
}

impl StartupClock {
    /// A clock for a world that started at `now` with `joined` robots already spoken.
    pub fn new(joined: usize, now: std::time::Instant) -> Self {
        StartupClock {
            joined,
            last_join: now,
        }
    }

    /// `joined` robots have spoken as of `now` (from [`Admission::joined`]); more than
    /// before restarts the allowance.
    pub fn observe(&mut self, joined: usize, now: std::time::Instant) {
        if joined > self.joined {
            self.last_join = now;
        }
        self.joined = joined;
    }

    /// Whether a robot that never spoke is given up on: the tick has waited `waited` and
    /// nobody joined for `allowance` either.
    pub fn expired(
        &self,
        waited: std::time::Duration,
        allowance: std::time::Duration,
        now: std::time::Instant,
    ) -> bool {
        waited >= allowance && now.saturating_duration_since(self.last_join) >= allowance
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sender::TrustAll;

    fn report(id: u32, generation: u32, seq: u64, tick: u64) -> RobotReport {
        RobotReport {
            layout_version: 1,
            robot_id: id,
            generation,
            sequence: seq,
            tick,
            iteration: 0,
            pose: Vec2::new(1.0, 1.0),
            velocity: Vec2::new(1.0, 0.0),
            fitness: -3.0,
            pid: 42,
            sender: Some(42),
            well_formed: true,
        }
    }

    #[test]
    fn generations_stale_and_joining() {
        let mut a = Admission::new(2, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(0, 0);
        assert_eq!(
            a.offer(0, &report(0, 0, 1, 0), &TrustAll),
            Verdict::Accepted
        );
        assert_eq!(a.waiting(), vec![1]);
        // Robot 1 restarted as generation 1: it joins at the next tick, not this one.
        assert_eq!(a.offer(1, &report(1, 1, 1, 0), &TrustAll), Verdict::Joining);
        assert_eq!(a.commands()[1], None);
        assert!(
            a.waiting().is_empty(),
            "the superseded incarnation is not waited for"
        );
        let regs = a.begin_tick(1, 0);
        assert_eq!(
            regs,
            vec![Registration {
                slot: 1,
                generation: 1
            }]
        );
        // The old incarnation's late message is stale.
        assert_eq!(
            a.offer(1, &report(1, 0, 9, 1), &TrustAll),
            Verdict::Dropped(DropReason::StaleGeneration)
        );
        assert_eq!(
            a.offer(1, &report(1, 1, 2, 1), &TrustAll),
            Verdict::Accepted
        );
        assert_eq!(a.dropped_stale(), 1);
    }

    #[test]
    fn bad_messages_are_dropped_by_reason() {
        let mut a = Admission::new(2, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(5, 0);
        let mut r = report(0, 0, 1, 5);
        r.layout_version = 2;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::WrongLayout)
        );
        assert_eq!(
            a.offer(1, &report(0, 0, 1, 5), &TrustAll),
            Verdict::Dropped(DropReason::WrongId)
        );
        let mut r = report(0, 0, 1, 5);
        r.velocity.x = f32::NAN;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::NonFinite)
        );
        let mut r = report(0, 0, 1, 5);
        r.pose.x = 25.0;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::OutOfWorld)
        );
        let mut r = report(0, 0, 1, 5);
        r.velocity.x = 9.0;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::TooFast)
        );
        assert_eq!(
            a.offer(0, &report(0, 0, 1, 4), &TrustAll),
            Verdict::Dropped(DropReason::WrongTick)
        );
        assert_eq!(
            a.offer(0, &report(0, 0, 1, 5), &TrustAll),
            Verdict::Dropped(DropReason::RepeatedSequence)
        );
        assert_eq!(
            a.offer(0, &report(0, 0, 2, 5), &TrustAll),
            Verdict::Accepted
        );
        assert_eq!(
            a.offer(0, &report(0, 0, 3, 5), &TrustAll),
            Verdict::Dropped(DropReason::Duplicate)
        );
        assert_eq!(a.commands()[0], Some(Vec2::new(1.0, 0.0)));
    }

    #[test]
    fn a_robot_answering_with_bad_states_is_not_waited_for_and_goes_lost() {
        let mut a = Admission::new(2, 1, Vec2::new(20.0, 20.0), 4.0, 3);
        for tick in 0..3u64 {
            a.begin_tick(tick, 0);
            let mut bad = report(1, 0, tick + 1, tick);
            bad.velocity = Vec2::new(f32::NAN, 0.0);
            assert_eq!(
                a.offer(1, &bad, &TrustAll),
                Verdict::Dropped(DropReason::NonFinite)
            );
            assert_eq!(
                a.waiting(),
                vec![0],
                "tick {tick}: robot 1 answered, not waited for"
            );
            assert_eq!(a.alive()[1], tick < 2, "lost after 3 bad ticks");
        }
        // Lost: further bad states do not rejoin it, a good one does.
        a.begin_tick(3, 0);
        let mut bad = report(1, 0, 4, 3);
        bad.pose = Vec2::new(-1.0, 5.0);
        assert_eq!(
            a.offer(1, &bad, &TrustAll),
            Verdict::Dropped(DropReason::OutOfWorld)
        );
        assert!(!a.alive()[1]);
        assert_eq!(a.offer(1, &report(1, 0, 5, 3), &TrustAll), Verdict::Joining);
        a.begin_tick(4, 0);
        assert!(a.alive()[1]);
    }

    #[test]
    fn misses_make_a_robot_lost_and_speaking_again_rejoins() {
        let mut a = Admission::new(1, 1, Vec2::splat(20.0), 4.0, 2);
        a.begin_tick(0, 0);
        assert!(!a.miss(0));
        a.begin_tick(1, 0);
        assert!(a.miss(0));
        assert_eq!(a.alive(), vec![false]);
        a.begin_tick(2, 0);
        assert!(a.waiting().is_empty());
        assert_eq!(a.offer(0, &report(0, 0, 7, 2), &TrustAll), Verdict::Joining);
        assert_eq!(a.begin_tick(3, 0).len(), 1);
        assert_eq!(a.alive(), vec![true]);
        assert_eq!(a.deadline_misses(), 2);
    }

    /// A process table for the sender rules: which pids exist, which may own a slot.
    struct Procs {
        alive: Vec<u32>,
        eligible: Vec<u32>,
    }

    impl Processes for Procs {
        fn exists(&self, pid: u32) -> bool {
            self.alive.contains(&pid)
        }
        fn eligible(&self, pid: u32) -> bool {
            self.eligible.contains(&pid)
        }
    }

    fn from(mut r: RobotReport, pid: u32) -> RobotReport {
        r.pid = pid;
        r.sender = Some(pid);
        r
    }

    #[test]
    fn only_the_owner_speaks_for_a_slot() {
        let procs = Procs {
            alive: vec![42, 66],
            eligible: vec![42, 66],
        };
        let mut a = Admission::new(2, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(0, 0);
        assert_eq!(a.offer(1, &report(1, 0, 1, 0), &procs), Verdict::Accepted);
        a.begin_tick(1, 0);
        // A stranger claiming robot 1 with a huge sequence, a newer generation, or the real
        // robot's pid: dropped before any field is read; the real robot is unaffected.
        let mut rogue = from(report(1, 0, u64::MAX - 1, 1), 66);
        assert_eq!(
            a.offer(1, &rogue, &procs),
            Verdict::Dropped(DropReason::Impostor)
        );
        rogue.generation = 7;
        assert_eq!(
            a.offer(1, &rogue, &procs),
            Verdict::Dropped(DropReason::Impostor)
        );
        rogue.pid = 42;
        assert_eq!(
            a.offer(1, &rogue, &procs),
            Verdict::Dropped(DropReason::Impostor)
        );
        assert!(a.begin_tick(2, 0).is_empty(), "nobody registered");
        assert_eq!(a.offer(1, &report(1, 0, 2, 2), &procs), Verdict::Accepted);
        assert_eq!(a.generations(), vec![0, 0]);
        assert_eq!(a.drops()[&DropReason::Impostor], 3);
    }

    #[test]
    fn a_state_must_carry_its_publishers_pid() {
        let mut a = Admission::new(1, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(0, 0);
        let mut r = report(0, 0, 1, 0);
        r.pid = 41;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::Impostor)
        );
        r.pid = PID_REMOTE;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Accepted,
            "a bridge's state"
        );
    }

    #[test]
    fn a_slot_changes_owner_only_when_its_owner_ended() {
        let mut procs = Procs {
            alive: vec![42, 43],
            eligible: vec![42, 43],
        };
        let mut a = Admission::new(1, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(0, 0);
        assert_eq!(a.offer(0, &report(0, 0, 1, 0), &procs), Verdict::Accepted);
        let restart = from(report(0, 1, 1, 0), 43);
        assert_eq!(
            a.offer(0, &restart, &procs),
            Verdict::Dropped(DropReason::Impostor),
            "a second live process cannot take over"
        );
        procs.alive.retain(|&p| p != 42);
        assert_eq!(a.offer(0, &restart, &procs), Verdict::Joining);
        assert_eq!(a.begin_tick(1, 0).len(), 1);
        assert_eq!(
            a.offer(0, &from(report(0, 1, 2, 1), 43), &procs),
            Verdict::Accepted
        );
        // The old pid, were it reused, is now a stranger.
        procs.alive.push(42);
        a.begin_tick(2, 0);
        assert_eq!(
            a.offer(0, &report(0, 1, 3, 2), &procs),
            Verdict::Dropped(DropReason::Impostor)
        );
    }

    #[test]
    fn an_ineligible_process_never_owns_a_slot() {
        let procs = Procs {
            alive: vec![42, 66],
            eligible: vec![42],
        };
        let mut a = Admission::new(1, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(0, 0);
        assert_eq!(
            a.offer(0, &from(report(0, 0, 1, 0), 66), &procs),
            Verdict::Dropped(DropReason::Impostor)
        );
        assert_eq!(a.offer(0, &report(0, 0, 1, 0), &procs), Verdict::Accepted);
    }

    #[test]
    fn unknown_senders_and_bad_fields_are_dropped() {
        let mut a = Admission::new(1, 1, Vec2::splat(20.0), 4.0, 3);
        a.begin_tick(4, 1);
        let mut r = report(0, 0, 1, 4);
        r.iteration = 1;
        r.sender = None;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::UnknownSender)
        );
        r.sender = Some(42);
        r.well_formed = false;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::BadField)
        );
        r.well_formed = true;
        r.iteration = 2;
        assert_eq!(
            a.offer(0, &r, &TrustAll),
            Verdict::Dropped(DropReason::BadField)
        );
        r.iteration = 1;
        r.sequence = 2;
        assert_eq!(a.offer(0, &r, &TrustAll), Verdict::Accepted);
    }

    #[test]
    fn the_startup_allowance_runs_from_the_last_join() {
        use std::time::{Duration, Instant};
        let t0 = Instant::now();
        let allowance = Duration::from_secs(30);
        let mut clock = StartupClock::new(0, t0);
        // Robots keep joining for a minute: nobody is given up on.
        for s in 1..=60u64 {
            clock.observe(s as usize, t0 + Duration::from_secs(s));
            let now = t0 + Duration::from_secs(s);
            assert!(!clock.expired(now - t0, allowance, now), "at {s} s");
        }
        // The last one joined at 60 s: a robot that never comes is given up on at 90 s.
        let at = |s: u64| t0 + Duration::from_secs(s);
        clock.observe(60, at(89));
        assert!(!clock.expired(Duration::from_secs(89), allowance, at(89)));
        assert!(clock.expired(Duration::from_secs(90), allowance, at(90)));
        // A tick that has itself waited less than the allowance waits on.
        assert!(!clock.expired(Duration::from_secs(29), allowance, at(120)));
    }

    proptest::proptest! {
        /// Random bit patterns never admit a non-finite, out-of-world or too-fast state.
        #[test]
        fn random_bits_never_admit_a_bad_state(words in proptest::collection::vec(proptest::prelude::any::<u32>(), 9)) {
            let f = |w: u32| f32::from_bits(w);
            let r = RobotReport {
                layout_version: if words[0] % 2 == 0 { 1 } else { words[0] },
                robot_id: words[1] % 4,
                generation: words[2] % 2,
                sequence: words[3] as u64,
                tick: (words[4] % 2) as u64,
                iteration: 0,
                pose: Vec2::new(f(words[5]), f(words[6])),
                velocity: Vec2::new(f(words[7]), f(words[8])),
                fitness: f(words[8].rotate_left(7)),
                pid: 1,
                sender: Some(1),
                well_formed: true,
            };
            let mut a = Admission::new(4, 1, Vec2::splat(20.0), 4.0, 3);
            a.begin_tick(0, 0);
            if a.offer(r.robot_id as usize, &r, &TrustAll) == Verdict::Accepted {
                let cmd = a.commands()[r.robot_id as usize].expect("command");
                proptest::prop_assert!(cmd.is_finite() && cmd.length() <= 4.0 * 1.0001);
                proptest::prop_assert!(r.pose.is_finite());
                proptest::prop_assert!(r.pose.x >= 0.0 && r.pose.x <= 20.0 && r.pose.y >= 0.0 && r.pose.y <= 20.0);
            }
        }
    }
}
