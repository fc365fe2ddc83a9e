//! With [`TickSpin::Follow`](crate::TickSpin): when the world's host's bridge takes the next
//! tick on the thread that injected the last remote answer, instead of leaving it to the
//! tick export thread's wake-up; a pure state machine over the ticks exported and the remote
//! robot states injected.
//!
//! Why: on the world's host the tick export sleeps on the world's tick word, and each tick's
//! wake-up of that thread (on a vCPU that halted while it slept) sat on the split tick's
//! critical path. The thread that injects the last remote robot state of tick t is already
//! running, and the world publishes tick t + 1 a world step later; so that thread may spin
//! on the tick word for a bounded time and put the tick on Zenoh itself. It took the tick
//! export's wake-up off the critical path, but the world's own wake-up, now sent to the
//! other (halted) vCPU, grew by as much, so it is off by default (BENCHMARKS.md, "The split
//! path's wake-ups").
//!
//! Invariants: a tick is followed only when every remote robot of the swarm (the tick's
//! slots less this host's robots) answered it, each counted once; a lost robot never
//! completes a tick, and the tick export thread, which still sleeps on the tick word, takes
//! the tick as before. Following never changes what is exported: both threads take ticks
//! from one subscriber behind one lock, and each tick is put once.

/// Which tick's remote answers are being counted, and which arrived.
#[derive(Debug, Clone, Default)]
pub struct FollowOn {
    /// The newest tick exported and how many remote robots answer it.
    tick: Option<(u64, usize)>,
    /// The remote robots that answered it.
    answered: Vec<u32>,
    /// The tick already followed (so it completes once).
    done: bool,
}

impl FollowOn {
    /// Tick `tick` of a swarm of `robots` robots was exported; `local` are this host's
    /// robots (they answer the world directly). A tick exported again (a resend) changes
    /// nothing.
    pub fn tick_exported(&mut self, tick: u64, robots: usize, local: &[u32]) {
        if self.tick.is_some_and(|(t, _)| t == tick) {
            return;
        }
        let remote = (0..robots)
            .filter(|id| !local.iter().any(|l| *l as usize == *id))
            .count();
        self.tick = Some((tick, remote));
        self.answered.clear();
        self.done = false;
    }

    /// A remote robot's state for `tick` was injected: true once, when it is the last remote
    /// answer to the newest tick exported.
    pub fn state_injected(&mut self, tick: u64, robot: u32) -> bool {
        let Some((t, remote)) = self.tick else {
            return false;
        };
        if t != tick || self.done || remote == 0 {
            return false;
        }
        if !self.answered.contains(&robot) {
            self.answered.push(robot);
        }
        self.done = self.answered.len() >= remote;
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_remote_answer_completes_a_tick_once() {
        let mut f = FollowOn::default();
        assert!(!f.state_injected(0, 2), "no tick exported yet");
        f.tick_exported(1, 4, &[0, 1]);
        assert!(!f.state_injected(0, 2), "an answer to an older tick");
        assert!(!f.state_injected(1, 2));
        assert!(!f.state_injected(1, 2), "the same robot again counts once");
        assert!(f.state_injected(1, 3));
        assert!(!f.state_injected(1, 3), "completes once");
        // A resend of the same tick starts nothing over.
        f.tick_exported(1, 4, &[0, 1]);
        assert!(!f.state_injected(1, 2));
        f.tick_exported(2, 4, &[0, 1]);
        assert!(!f.state_injected(2, 3));
        assert!(f.state_injected(2, 2));
    }

    #[test]
    fn a_missing_robot_never_completes_a_tick() {
        let mut f = FollowOn::default();
        f.tick_exported(5, 4, &[0]);
        assert!(!f.state_injected(5, 1));
        assert!(!f.state_injected(5, 2));
        // Robot 3 is lost: the tick is left to the export thread.
        f.tick_exported(6, 4, &[0]);
        assert!(!f.state_injected(5, 3), "too late for tick 5");
        // A host that runs every robot has no remote answer to wait for.
        f.tick_exported(7, 2, &[0, 1]);
        assert!(!f.state_injected(7, 1));
    }
}
