//! Observed ticks put back together as a recording's tick messages: an observer of a running
//! swarm (the live Foxglove server of `swarm-launch --foxglove`) hands in the world ticks,
//! robot states and target messages it drained from shared memory, in whatever order and
//! with whatever gaps its subscriber buffers left, and takes out complete
//! [`TickMessages`] in tick order, to encode exactly as the recorder does
//! ([`hfc_record::encode`]).
//!
//! A tick's decisions are those the world admits: per slot, the first state that answers that
//! tick with the slot's generation, from a slot alive at that tick (the recorder's rule, so the
//! messages of a tick observed whole are the recorded ones; a robot's velocity is the one it
//! commanded, which is the one the world applies). A tick is complete when every alive slot
//! has decided, when a later world tick arrived (the world moved on: whoever did not answer
//! missed the deadline), or when it is the hunt's last. Pure: no clock, no I/O.
//!
//! Invariants: ticks come out strictly increasing, each at most once; a tick whose world
//! tick was never seen is skipped; what is kept is bounded ([`KEEP`] ticks behind the newest).

use glam::Vec2;
use hfc_record::encode::{TickMessages, leader_of};
use hfc_record::messages::{DecisionMsg, SlotMsg, TargetMsg, WorldTickMsg};
use std::collections::BTreeMap;

/// Ticks kept behind the newest world tick seen; older pieces are dropped.
pub const KEEP: u64 = 64;

/// Assembles observed pieces into whole ticks (see the module doc).
#[derive(Debug, Default)]
pub struct TickAssembler {
    worlds: BTreeMap<u64, WorldTickMsg>,
    decisions: BTreeMap<u64, Vec<DecisionMsg>>,
    targets: BTreeMap<u64, TargetMsg>,
    /// The newest target seen, for a tick whose own target sample was lost.
    last_target: Option<TargetMsg>,
    newest_world: Option<u64>,
    /// The last tick handed out.
    emitted: Option<u64>,
}

impl TickAssembler {
    pub fn new() -> TickAssembler {
        TickAssembler::default()
    }

    fn is_past(&self, tick: u64) -> bool {
        self.emitted.is_some_and(|e| tick <= e)
            || self
                .newest_world
                .is_some_and(|n| tick.saturating_add(KEEP) < n)
    }

    /// A world tick as published.
    pub fn world_tick(&mut self, t: &shm_layout::WorldTick, slots: &[shm_layout::RobotSlot]) {
        if self.is_past(t.tick) {
            return;
        }
        let core = crate::swarm::convert::tick_from_shm(t, slots);
        let msg = WorldTickMsg {
            tick: core.tick,
            iteration: core.iteration,
            tick_in_iteration: core.tick_in_iteration,
            captured: core.captured,
            done: core.done,
            leader: None,
            slots: core.slots.iter().map(SlotMsg::from).collect(),
        };
        self.newest_world = Some(self.newest_world.map_or(t.tick, |n| n.max(t.tick)));
        self.worlds.entry(t.tick).or_insert(msg);
    }

    /// A robot's state (its decision for the tick it answers).
    pub fn robot_state(&mut self, s: &shm_layout::RobotState) {
        use shm_layout::robot_to_world::flags::DP_VALID;
        if self.is_past(s.tick) {
            return;
        }
        let list = self.decisions.entry(s.tick).or_default();
        let id = s.header.robot_id as usize;
        // The first state of a slot and generation is the admitted one.
        if list
            .iter()
            .any(|d| d.id == id && d.generation == s.header.generation)
        {
            return;
        }
        list.push(DecisionMsg {
            id,
            generation: s.header.generation,
            role: super::live::role_of(s.role),
            dp: (s.flags & DP_VALID != 0).then(|| Vec2::from(s.dp)),
            velocity: Vec2::from(s.velocity),
        });
    }

    /// The targets at a tick.
    pub fn target(&mut self, t: &shm_layout::TargetState) {
        let msg = crate::swarm::convert::target_msg_from_shm(t);
        if !self.is_past(t.tick) {
            self.targets.insert(t.tick, msg.clone());
        }
        if self.last_target.as_ref().is_none_or(|l| l.tick <= t.tick) {
            self.last_target = Some(msg);
        }
    }

    /// Whether every alive slot of `w` has decided.
    fn all_decided(w: &WorldTickMsg, decisions: Option<&Vec<DecisionMsg>>) -> bool {
        w.slots.iter().enumerate().all(|(i, s)| {
            !s.alive
                || decisions
                    .is_some_and(|ds| ds.iter().any(|d| d.id == i && d.generation == s.generation))
        })
    }

    /// Hand every complete tick to `out`, oldest first, through `msgs` (refilled for each:
    /// no allocation per tick once it has grown).
    pub fn complete(&mut self, msgs: &mut TickMessages, mut out: impl FnMut(&TickMessages)) {
        while let Some((&tick, w)) = self.worlds.first_key_value() {
            let later = self.newest_world.is_some_and(|n| n > tick);
            if !(later || w.done || Self::all_decided(w, self.decisions.get(&tick))) {
                break;
            }
            let Some((_, w)) = self.worlds.pop_first() else {
                break;
            };
            let decided = self.decisions.remove(&tick).unwrap_or_default();
            let target = self
                .targets
                .remove(&tick)
                .or_else(|| self.last_target.clone())
                .unwrap_or_default();
            msgs.world = w;
            msgs.robots.tick = tick;
            msgs.robots.iteration = msgs.world.iteration;
            msgs.robots.robots.clear();
            // Slot order, admitted states only (alive at the tick, its generation).
            for (i, s) in msgs.world.slots.iter().enumerate() {
                if let Some(d) = decided
                    .iter()
                    .find(|d| s.alive && d.id == i && d.generation == s.generation)
                {
                    msgs.robots.robots.push(*d);
                }
            }
            msgs.world.leader = leader_of(&msgs.robots.robots);
            // A tick whose own target sample was lost shows the newest one seen.
            msgs.target = TargetMsg {
                tick,
                iteration: msgs.world.iteration,
                ..target
            };
            self.emitted = Some(tick);
            out(msgs);
        }
        // Pieces of ticks handed out or too old are of no use any more.
        let floor = self
            .emitted
            .map_or(0, |e| e + 1)
            .max(self.newest_world.map_or(0, |n| n.saturating_sub(KEEP)));
        self.decisions = self.decisions.split_off(&floor);
        self.targets = self.targets.split_off(&floor);
        self.worlds = self.worlds.split_off(&floor);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shm_layout::robot_to_world::{flags, role};

    fn world(
        tick: u64,
        alive: &[bool],
        done: bool,
    ) -> (shm_layout::WorldTick, Vec<shm_layout::RobotSlot>) {
        let t = shm_layout::WorldTick {
            tick,
            iteration: (tick / 10) as u32,
            robot_count: alive.len() as u32,
            done: done as u8,
            ..Default::default()
        };
        let slots = alive
            .iter()
            .enumerate()
            .map(|(i, a)| shm_layout::RobotSlot {
                alive: *a as u8,
                generation: 1,
                pose: [i as f32, tick as f32],
                ..Default::default()
            })
            .collect();
        (t, slots)
    }

    fn state(tick: u64, id: u32, generation: u32, r: u8) -> shm_layout::RobotState {
        let mut s: shm_layout::RobotState = bytemuck::Zeroable::zeroed();
        s.tick = tick;
        s.header.robot_id = id;
        s.header.generation = generation;
        s.role = r;
        s.flags = flags::DP_VALID;
        s.dp = [id as f32, 1.0];
        s.velocity = [0.5, tick as f32];
        s
    }

    fn target(tick: u64) -> shm_layout::TargetState {
        shm_layout::TargetState {
            tick,
            position: [tick as f32, 2.0],
            ..bytemuck::Zeroable::zeroed()
        }
    }

    fn drain(a: &mut TickAssembler) -> Vec<TickMessages> {
        let mut got = Vec::new();
        a.complete(&mut TickMessages::default(), |m| got.push(m.clone()));
        got
    }

    #[test]
    fn a_tick_is_whole_once_every_alive_robot_decided() {
        let mut a = TickAssembler::new();
        a.target(&target(3));
        {
            let (w, s) = world(3, &[true, true, false], false);
            a.world_tick(&w, &s);
        }
        a.robot_state(&state(3, 1, 1, role::FOLLOWER));
        assert!(drain(&mut a).is_empty(), "robot 0 has not decided yet");
        // A stale generation's state does not count.
        a.robot_state(&state(3, 0, 0, role::LEADER));
        assert!(drain(&mut a).is_empty());
        a.robot_state(&state(3, 0, 1, role::LEADER));
        // The second state of a slot is not admitted.
        a.robot_state(&state(3, 0, 1, role::FOLLOWER));
        let got = drain(&mut a);
        assert_eq!(got.len(), 1);
        let m = &got[0];
        assert_eq!(m.world.tick, 3);
        assert_eq!(m.world.leader, Some(0));
        let ids: Vec<_> = m.robots.robots.iter().map(|d| (d.id, d.role)).collect();
        use hfc_core::hfc::Role;
        assert_eq!(ids, [(0, Role::Leader), (1, Role::Follower)]);
        assert_eq!(m.robots.robots[0].dp, Some(Vec2::new(0.0, 1.0)));
        assert_eq!(m.target.position, Vec2::new(3.0, 2.0));
        assert_eq!(m.robots.tick, 3);
        // Late pieces of a tick handed out are ignored.
        a.robot_state(&state(3, 1, 1, role::LEADER));
        {
            let (w, s) = world(3, &[true], false);
            a.world_tick(&w, &s);
        }
        assert!(drain(&mut a).is_empty());
    }

    #[test]
    fn a_later_tick_or_the_last_one_completes_a_tick_and_gaps_are_skipped() {
        let mut a = TickAssembler::new();
        {
            let (w, s) = world(5, &[true, true], false);
            a.world_tick(&w, &s);
        }
        a.robot_state(&state(5, 0, 1, role::FOLLOWER));
        assert!(drain(&mut a).is_empty());
        // Tick 6 was lost; tick 7 arrives: 5 is complete without robot 1, 7 waits.
        a.target(&target(7));
        {
            let (w, s) = world(7, &[true, true], false);
            a.world_tick(&w, &s);
        }
        let got = drain(&mut a);
        assert_eq!(got.iter().map(|m| m.world.tick).collect::<Vec<_>>(), [5]);
        assert_eq!(got[0].robots.robots.len(), 1);
        assert_eq!(got[0].world.leader, None);
        // Tick 5's own target was never seen: the newest known one stands in.
        assert_eq!(got[0].target.tick, 5);
        assert_eq!(got[0].target.position, Vec2::new(7.0, 2.0));
        {
            let (w, s) = world(8, &[true, true], true);
            a.world_tick(&w, &s);
        }
        let got = drain(&mut a);
        assert_eq!(got.iter().map(|m| m.world.tick).collect::<Vec<_>>(), [7, 8]);
        assert!(got[1].world.done);
    }

    #[test]
    fn what_is_kept_stays_bounded() {
        let mut a = TickAssembler::new();
        for t in 0..1000 {
            a.robot_state(&state(t, 0, 1, role::FOLLOWER));
            a.target(&target(t));
        }
        {
            let (w, s) = world(1000, &[true], false);
            a.world_tick(&w, &s);
        }
        drain(&mut a);
        assert!(a.decisions.len() as u64 <= KEEP + 1);
        assert!(a.targets.len() as u64 <= KEEP + 1);
    }
}
