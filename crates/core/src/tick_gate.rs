//! The receiving side of the world's messages, as a pure state machine: which world ticks
//! (and maps, oracle messages) a robot — or any other process that follows the world —
//! accepts.
//!
//! Rules, in the order they are applied:
//! - Only the world's process speaks for the world ([`crate::sender`]): a tick published by
//!   another process while the world lives is dropped as `Impostor`; a restarted world (its
//!   predecessor ended) takes over.
//! - The header must be of this layout and name the world as its sender.
//! - Every field must hold what a world sends: the swarm's robot count, `captured` and
//!   `done` 0 or 1, an iteration within the hunt's limit, a tick number that follows from the
//!   iteration and the tick within it (`tick = (iteration − 1)·T + tick_in_iteration`), and
//!   slots the runtime found well-formed (finite poses inside the world, 0/1 flags).
//!   Anything else is `BadField`.
//! - A tick of an older world generation is `StaleGeneration`; within one generation a tick
//!   before the newest accepted one is `WrongTick` (a newer one may skip ticks: a robot that
//!   fell behind answers the current tick). A new generation may go back in time: a
//!   restarted world resumes from its snapshot.
//!
//! Only a tick that passed every rule may end a robot (`done`).

use crate::lockstep::DropReason;
use crate::sender::{Processes, SenderGate};
use std::collections::BTreeMap;

/// A world tick's header and counters as the gate sees them (transport-independent).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickView {
    pub layout_version: u32,
    pub sender_id: u32,
    pub generation: u32,
    pub tick: u64,
    pub iteration: u32,
    pub tick_in_iteration: u32,
    pub robot_count: u32,
    pub captured: u8,
    pub done: u8,
    /// The slots hold only values a world sends (checked by the layer that knows the layout).
    pub slots_well_formed: bool,
    /// The publishing process, as the transport knows it.
    pub sender: Option<u32>,
}

/// What a swarm's world ticks look like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickShape {
    pub layout_version: u32,
    /// The sender id a world puts in its headers.
    pub world_id: u32,
    pub robots: u32,
    pub ticks_per_iteration: u32,
    pub max_iterations: u32,
}

/// Which world ticks to act on.
#[derive(Debug, Clone)]
pub struct TickGate {
    shape: TickShape,
    world: SenderGate,
    /// Generation and tick of the newest accepted tick.
    newest: Option<(u32, u64)>,
    drops: BTreeMap<DropReason, u64>,
}

impl TickGate {
    /// A gate for ticks of `shape`, before any world spoke.
    pub fn new(shape: TickShape) -> Self {
        Self {
            shape,
            world: SenderGate::new(),
            newest: None,
            drops: BTreeMap::new(),
        }
    }

    /// Accept `t` (it becomes the newest) or drop it, counting the reason.
    pub fn admit(&mut self, t: &TickView, procs: &dyn Processes) -> Result<(), DropReason> {
        let verdict = self.judge(t, procs);
        if let Err(reason) = verdict {
            *self.drops.entry(reason).or_insert(0) += 1;
        }
        verdict
    }

    /// Accept a message of the world other than a tick (the map, an oracle message): only
    /// its sender is checked here.
    pub fn admit_sender(
        &mut self,
        sender: Option<u32>,
        procs: &dyn Processes,
    ) -> Result<(), DropReason> {
        let verdict = self.world.admit(sender, procs).map_err(DropReason::from);
        if let Err(reason) = verdict {
            *self.drops.entry(reason).or_insert(0) += 1;
        }
        verdict
    }

    fn judge(&mut self, t: &TickView, procs: &dyn Processes) -> Result<(), DropReason> {
        use DropReason::*;
        let sh = self.shape;
        // The sender first, without taking ownership: a new world owns only once its tick
        // passed every check.
        self.world.would_admit(t.sender, procs)?;
        if t.layout_version != sh.layout_version {
            return Err(WrongLayout);
        }
        if t.sender_id != sh.world_id {
            return Err(WrongId);
        }
        if !self.well_formed(t) {
            return Err(BadField);
        }
        if let Some((generation, tick)) = self.newest {
            if t.generation < generation {
                return Err(StaleGeneration);
            }
            if t.generation == generation && t.tick < tick {
                return Err(WrongTick);
            }
        }
        self.world.admit(t.sender, procs)?;
        self.newest = Some((t.generation, t.tick));
        Ok(())
    }

    fn well_formed(&self, t: &TickView) -> bool {
        let sh = self.shape;
        let numbered = t.iteration >= 1
            && t.iteration <= sh.max_iterations
            && t.tick_in_iteration <= sh.ticks_per_iteration
            && u64::from(t.iteration - 1)
                .checked_mul(u64::from(sh.ticks_per_iteration))
                .and_then(|base| base.checked_add(u64::from(t.tick_in_iteration)))
                == Some(t.tick);
        numbered
            && t.robot_count == sh.robots
            && t.captured <= 1
            && t.done <= 1
            && t.slots_well_formed
    }

    /// The world's process, once it spoke.
    pub fn world_pid(&self) -> Option<u32> {
        self.world.owner()
    }

    /// Every drop, by reason.
    pub fn drops(&self) -> &BTreeMap<DropReason, u64> {
        &self.drops
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sender::TrustAll;

    const SHAPE: TickShape = TickShape {
        layout_version: 1,
        world_id: u32::MAX,
        robots: 4,
        ticks_per_iteration: 10,
        max_iterations: 50,
    };

    fn tick(generation: u32, tick: u64) -> TickView {
        TickView {
            layout_version: 1,
            sender_id: u32::MAX,
            generation,
            tick,
            iteration: (tick / 10) as u32 + 1,
            tick_in_iteration: (tick % 10) as u32,
            robot_count: 4,
            captured: 0,
            done: 0,
            slots_well_formed: true,
            sender: Some(7),
        }
    }

    struct Alive(Vec<u32>);
    impl Processes for Alive {
        fn exists(&self, pid: u32) -> bool {
            self.0.contains(&pid)
        }
        fn eligible(&self, _pid: u32) -> bool {
            true
        }
    }

    #[test]
    fn ticks_of_one_world_in_order_are_accepted() {
        let mut g = TickGate::new(SHAPE);
        for t in [0, 1, 2, 5, 5, 6] {
            assert_eq!(g.admit(&tick(0, t), &TrustAll), Ok(()), "tick {t}");
        }
        assert_eq!(g.world_pid(), Some(7));
    }

    #[test]
    fn a_tick_of_another_process_is_an_impostor_while_the_world_lives() {
        let procs = Alive(vec![7, 66]);
        let mut g = TickGate::new(SHAPE);
        g.admit(&tick(0, 3), &procs).unwrap();
        let mut rogue = tick(9, 4);
        rogue.sender = Some(66);
        rogue.done = 1;
        assert_eq!(g.admit(&rogue, &procs), Err(DropReason::Impostor));
        assert_eq!(g.admit(&tick(0, 4), &procs), Ok(()));
    }

    #[test]
    fn a_restarted_world_takes_over_and_may_go_back_to_its_snapshot() {
        let mut procs = Alive(vec![7]);
        let mut g = TickGate::new(SHAPE);
        g.admit(&tick(0, 23), &procs).unwrap();
        procs.0 = vec![8];
        let mut restarted = tick(1, 20);
        restarted.sender = Some(8);
        assert_eq!(g.admit(&restarted, &procs), Ok(()));
        assert_eq!(g.world_pid(), Some(8));
        let mut old = tick(0, 24);
        old.sender = Some(8);
        assert_eq!(g.admit(&old, &procs), Err(DropReason::StaleGeneration));
    }

    #[test]
    fn an_older_tick_of_the_same_world_is_a_wrong_tick() {
        let mut g = TickGate::new(SHAPE);
        g.admit(&tick(0, 12), &TrustAll).unwrap();
        assert_eq!(g.admit(&tick(0, 11), &TrustAll), Err(DropReason::WrongTick));
    }

    #[test]
    fn fields_a_world_never_sends_are_bad() {
        let mut g = TickGate::new(SHAPE);
        let bad: [fn(&mut TickView); 7] = [
            |t| t.tick = 18_437_216_238_923_225_934,
            |t| t.iteration = 51,
            |t| t.tick_in_iteration = 11,
            |t| t.robot_count = 5,
            |t| t.captured = 2,
            |t| t.done = 7,
            |t| t.slots_well_formed = false,
        ];
        for (i, f) in bad.iter().enumerate() {
            let mut t = tick(0, 4);
            f(&mut t);
            assert_eq!(
                g.admit(&t, &TrustAll),
                Err(DropReason::BadField),
                "case {i}"
            );
        }
        assert_eq!(g.drops()[&DropReason::BadField], 7);
        assert_eq!(g.world_pid(), None, "nothing bad made a world owner");
        let mut t = tick(0, 4);
        t.layout_version = 2;
        assert_eq!(g.admit(&t, &TrustAll), Err(DropReason::WrongLayout));
        let mut t = tick(0, 4);
        t.sender_id = 3;
        assert_eq!(g.admit(&t, &TrustAll), Err(DropReason::WrongId));
    }

    #[test]
    fn the_last_tick_of_a_hunt_may_end_its_iteration() {
        let mut g = TickGate::new(SHAPE);
        let mut t = tick(0, 500);
        t.iteration = 50;
        t.tick_in_iteration = 10;
        t.done = 1;
        assert_eq!(g.admit(&t, &TrustAll), Ok(()));
    }

    proptest::proptest! {
        /// Random counters are accepted only when they are a tick a world could send.
        #[test]
        fn random_counters_pass_only_when_consistent(
            t in proptest::prelude::any::<u64>(),
            it in proptest::prelude::any::<u32>(),
            tin in proptest::prelude::any::<u32>(),
        ) {
            let mut g = TickGate::new(SHAPE);
            let mut v = tick(0, 0);
            v.tick = t;
            v.iteration = it;
            v.tick_in_iteration = tin;
            if g.admit(&v, &TrustAll).is_ok() {
                proptest::prop_assert!((1..=50).contains(&it) && tin <= 10);
                proptest::prop_assert_eq!(t, u64::from(it - 1) * 10 + u64::from(tin));
            }
        }
    }
}
