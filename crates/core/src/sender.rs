//! Which process may speak for a sender: the binding of a logical sender (a robot's slot,
//! the world, the trainer) to the one process that owns it.
//!
//! A message's header says who sent it, but anyone on the bus can write any header. What the
//! transport does know is the process that published the message (iceoryx2 stamps every
//! sample with its publisher, and the publisher's node records its creator's pid); that pid is
//! the message's *sender*. A [`SenderGate`] admits a message only from its sender's owner:
//!
//! - The first eligible sender becomes the owner ([`Processes::eligible`]: under a launcher,
//!   only its own children are; started by hand, every process is).
//! - Ownership passes to another process only when the owner has ended
//!   ([`Processes::exists`] is false): a restarted robot, a restarted world. While the owner
//!   lives, every message of another process is dropped as [`Rejection::Impostor`].
//! - A message whose sender the transport cannot name is dropped as
//!   [`Rejection::UnknownSender`].
//!
//! Invariant: a gate changes its owner only in [`SenderGate::admit`], and only from an owner
//! that has ended (or none) to an eligible process.

use serde::Serialize;

/// Why a message was refused before any of its fields was looked at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rejection {
    /// Published by a process other than the sender's live owner, or by one not eligible to
    /// own it.
    Impostor,
    /// The transport could not say which process published the message.
    UnknownSender,
}

/// What a gate needs to know about processes (the runtime asks the operating system; tests
/// use a table).
pub trait Processes {
    /// The process `pid` has not ended (it may be stopped).
    fn exists(&self, pid: u32) -> bool;
    /// The process `pid` may own a sender: under a launcher, a child of that launcher.
    fn eligible(&self, pid: u32) -> bool;
}

/// The owner of one logical sender.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SenderGate {
    owner: Option<u32>,
}

impl SenderGate {
    /// A gate with no owner yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A gate owned by `pid` from the start.
    pub fn owned_by(pid: u32) -> Self {
        Self { owner: Some(pid) }
    }

    /// The owning process, once one spoke.
    pub fn owner(&self) -> Option<u32> {
        self.owner
    }

    /// Admit a message published by process `sender` (None: unknown). On success the sender
    /// is the owner (it may just have become it).
    pub fn admit(&mut self, sender: Option<u32>, procs: &dyn Processes) -> Result<(), Rejection> {
        let Some(pid) = sender else {
            return Err(Rejection::UnknownSender);
        };
        match self.owner {
            Some(owner) if owner == pid => Ok(()),
            Some(owner) if procs.exists(owner) => Err(Rejection::Impostor),
            _ if procs.eligible(pid) => {
                self.owner = Some(pid);
                Ok(())
            }
            _ => Err(Rejection::Impostor),
        }
    }

    /// Whether `sender` would be admitted, without taking ownership.
    pub fn would_admit(&self, sender: Option<u32>, procs: &dyn Processes) -> Result<(), Rejection> {
        let mut copy = *self;
        copy.admit(sender, procs)
    }
}

/// Every process exists and is eligible: for tests and single-process tools.
#[derive(Debug, Clone, Copy, Default)]
pub struct TrustAll;

impl Processes for TrustAll {
    fn exists(&self, _pid: u32) -> bool {
        true
    }
    fn eligible(&self, _pid: u32) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// A process table: which pids exist, which are eligible.
    struct Table {
        alive: BTreeSet<u32>,
        eligible: BTreeSet<u32>,
    }

    impl Processes for Table {
        fn exists(&self, pid: u32) -> bool {
            self.alive.contains(&pid)
        }
        fn eligible(&self, pid: u32) -> bool {
            self.eligible.contains(&pid)
        }
    }

    fn table(alive: &[u32], eligible: &[u32]) -> Table {
        Table {
            alive: alive.iter().copied().collect(),
            eligible: eligible.iter().copied().collect(),
        }
    }

    #[test]
    fn first_eligible_sender_becomes_the_owner() {
        let procs = table(&[10, 11], &[10, 11]);
        let mut g = SenderGate::new();
        assert_eq!(g.admit(Some(10), &procs), Ok(()));
        assert_eq!(g.owner(), Some(10));
        assert_eq!(g.admit(Some(10), &procs), Ok(()));
    }

    #[test]
    fn another_process_is_an_impostor_while_the_owner_lives() {
        let procs = table(&[10, 11], &[10, 11]);
        let mut g = SenderGate::new();
        g.admit(Some(10), &procs).unwrap();
        assert_eq!(g.admit(Some(11), &procs), Err(Rejection::Impostor));
        assert_eq!(g.owner(), Some(10));
    }

    #[test]
    fn ownership_passes_only_when_the_owner_ended() {
        let mut procs = table(&[10, 11], &[10, 11]);
        let mut g = SenderGate::new();
        g.admit(Some(10), &procs).unwrap();
        procs.alive.remove(&10);
        assert_eq!(g.admit(Some(11), &procs), Ok(()));
        assert_eq!(g.owner(), Some(11));
    }

    #[test]
    fn an_ineligible_process_never_owns() {
        let mut procs = table(&[10, 66], &[10]);
        let mut g = SenderGate::new();
        assert_eq!(g.admit(Some(66), &procs), Err(Rejection::Impostor));
        assert_eq!(g.owner(), None);
        g.admit(Some(10), &procs).unwrap();
        procs.alive.remove(&10);
        assert_eq!(g.admit(Some(66), &procs), Err(Rejection::Impostor));
    }

    #[test]
    fn an_unknown_sender_is_refused() {
        let mut g = SenderGate::new();
        assert_eq!(g.admit(None, &TrustAll), Err(Rejection::UnknownSender));
        assert_eq!(g.owner(), None);
    }

    #[test]
    fn would_admit_does_not_take_ownership() {
        let g = SenderGate::new();
        assert_eq!(g.would_admit(Some(3), &TrustAll), Ok(()));
        assert_eq!(g.owner(), None);
    }
}
