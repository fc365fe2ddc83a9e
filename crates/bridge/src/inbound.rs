//! Who may speak through this bridge: which Zenoh messages a host takes from the network,
//! and from which other bridge, as a pure state machine (the clock is the caller's).
//!
//! Rules, checked after the message itself passed [`crate::wire`]'s checks:
//! - **Only what this host lacks.** A host takes the world's services (tick, map, oracle)
//!   only if the world runs elsewhere, and robot states only if the world runs here and the
//!   robot does not. Anything else is [`DropReason::NotForwarded`]: a network peer can never
//!   speak for this host's own world or robots, whatever it claims.
//! - **One bridge per sender.** The world (all three of its services together) and each
//!   remote robot are bound to the first bridge, by its origin marker, whose message was
//!   taken; a message for that sender from another origin is [`DropReason::Impostor`]. A
//!   binding moves to another bridge only after the bound one was silent for
//!   [`REBIND_AFTER`] (a restarted bridge has a new origin; the world's bridge repeats the
//!   newest tick every [`RESEND_AFTER`](crate::RESEND_AFTER) even when the hunt waits).
//!
//! What this does not do: authenticate. Zenoh here runs without TLS or credentials, so a peer
//! that can read the traffic can copy a live bridge's marker; what it then sends still meets
//! every check of the receiving processes (the tick and iteration they expect, fields in
//! range), as on one host. RELIABILITY.md § "A stranger on the bus" says what is protected.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use hfc_core::lockstep::DropReason;
use shm_layout::Service;

/// How long a bound bridge must be silent before another one may speak for its sender.
pub const REBIND_AFTER: Duration = Duration::from_secs(2);

/// What runs on this host, which decides what the bridge takes from the network.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LocalParts {
    /// The world runs on this host.
    pub world: bool,
    /// The robots that run on this host.
    pub robots: Vec<u32>,
}

/// A sender whose messages come over Zenoh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Speaker {
    World,
    Robot(u32),
}

#[derive(Debug, Clone, Copy)]
struct Binding {
    origin: u64,
    last: Instant,
}

/// The bridge's admission of Zenoh messages (see the module doc).
#[derive(Debug, Clone)]
pub struct Inbound {
    local: LocalParts,
    bound: BTreeMap<Speaker, Binding>,
}

impl Inbound {
    /// Admission for a host that runs `local`.
    pub fn new(local: LocalParts) -> Self {
        Self {
            local,
            bound: BTreeMap::new(),
        }
    }

    /// Whether a message of `service` from the bridge `origin` is taken at `now`; `robot` is
    /// the robot id a robot state's header names. Binds the sender on the first message taken.
    pub fn admit(
        &mut self,
        service: Service,
        robot: u32,
        origin: u64,
        now: Instant,
    ) -> Result<(), DropReason> {
        let speaker = match service {
            Service::WorldTick | Service::Map | Service::OracleTarget if !self.local.world => {
                Speaker::World
            }
            Service::RobotState if self.local.world && !self.local.robots.contains(&robot) => {
                Speaker::Robot(robot)
            }
            _ => return Err(DropReason::NotForwarded),
        };
        match self.bound.get_mut(&speaker) {
            Some(b) if b.origin == origin => b.last = now,
            Some(b) if now.saturating_duration_since(b.last) < REBIND_AFTER => {
                return Err(DropReason::Impostor);
            }
            _ => {
                self.bound.insert(speaker, Binding { origin, last: now });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world_host() -> Inbound {
        Inbound::new(LocalParts {
            world: true,
            robots: vec![0, 1],
        })
    }

    fn robots_host() -> Inbound {
        Inbound::new(LocalParts {
            world: false,
            robots: vec![2, 3],
        })
    }

    #[test]
    fn a_host_takes_only_what_it_lacks() {
        let t = Instant::now();
        let mut w = world_host();
        for s in [Service::WorldTick, Service::Map, Service::OracleTarget] {
            assert_eq!(w.admit(s, 0, 9, t), Err(DropReason::NotForwarded), "{s:?}");
        }
        assert_eq!(
            w.admit(Service::RobotState, 1, 9, t),
            Err(DropReason::NotForwarded)
        );
        assert_eq!(w.admit(Service::RobotState, 2, 9, t), Ok(()));
        let mut r = robots_host();
        assert_eq!(
            r.admit(Service::RobotState, 0, 9, t),
            Err(DropReason::NotForwarded)
        );
        assert_eq!(r.admit(Service::WorldTick, 0, 9, t), Ok(()));
        assert_eq!(
            r.admit(Service::Transition, 0, 9, t),
            Err(DropReason::NotForwarded)
        );
    }

    #[test]
    fn the_first_bridge_speaks_for_a_sender_and_another_is_an_impostor() {
        let t = Instant::now();
        let mut w = world_host();
        assert_eq!(w.admit(Service::RobotState, 2, 9, t), Ok(()));
        assert_eq!(
            w.admit(Service::RobotState, 2, 5, t),
            Err(DropReason::Impostor)
        );
        // Each robot has its own binding.
        assert_eq!(w.admit(Service::RobotState, 3, 5, t), Ok(()));
        assert_eq!(
            w.admit(Service::RobotState, 3, 9, t),
            Err(DropReason::Impostor)
        );
        // The world's three services are one sender.
        let mut r = robots_host();
        assert_eq!(r.admit(Service::Map, 0, 9, t), Ok(()));
        assert_eq!(
            r.admit(Service::WorldTick, 0, 5, t),
            Err(DropReason::Impostor)
        );
        assert_eq!(r.admit(Service::OracleTarget, 0, 9, t), Ok(()));
    }

    #[test]
    fn a_binding_moves_only_after_the_bound_bridge_was_silent() {
        let t = Instant::now();
        let mut r = robots_host();
        assert_eq!(r.admit(Service::WorldTick, 0, 9, t), Ok(()));
        let later = t + REBIND_AFTER - Duration::from_millis(1);
        assert_eq!(r.admit(Service::WorldTick, 0, 9, later), Ok(()));
        // Silent since `later`: not yet long enough...
        let soon = later + REBIND_AFTER - Duration::from_millis(1);
        assert_eq!(
            r.admit(Service::WorldTick, 0, 5, soon),
            Err(DropReason::Impostor)
        );
        // ...now it is; the new bridge is bound and the old one is the impostor.
        let gone = later + REBIND_AFTER;
        assert_eq!(r.admit(Service::WorldTick, 0, 5, gone), Ok(()));
        assert_eq!(
            r.admit(Service::WorldTick, 0, 9, gone),
            Err(DropReason::Impostor)
        );
    }
}
