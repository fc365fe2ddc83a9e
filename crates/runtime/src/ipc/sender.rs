//! Which process published a sample, and what this host knows about processes.
//!
//! iceoryx2 stamps every sample with the id of the publisher port that sent it, and the
//! service's dynamic config lists each publisher with the node it belongs to; a node's id
//! holds the pid of the process that created it. Both are written by iceoryx2 in the
//! publishing process, never by the payload, so a process that publishes through iceoryx2
//! (its Rust crate, its C, C++ or Python bindings) cannot claim another's pid. A process
//! that writes into the shared memory directly can; that is outside what the swarm
//! protects (RELIABILITY.md, "What a stranger on the bus can do").
//!
//! [`Senders`] caches publisher id → pid, so the dynamic config is walked once per new
//! publisher, not per sample. [`OsProcesses`] answers the sender rules of
//! [`hfc_core::sender`] from `/proc`: which pids exist, and which may own a sender (under a
//! launcher, its children only).

use std::cell::RefCell;

use rustc_hash::FxHashMap;

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::prelude::{CallbackProgression, ipc};
use iceoryx2::service::dynamic_config::publish_subscribe::PublisherDetails;

use hfc_core::sender::Processes;

use super::PortOrigin;

/// Where a sample came from: its publisher port and that port's process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sender {
    /// The publisher port.
    pub origin: PortOrigin,
    /// The publishing process (None: its publisher left the service before it was looked up).
    pub pid: Option<u32>,
}

/// More publishers than a service ever holds (`TopicQos::max_publishers` is far below); the
/// cache starts over when it is reached, so a stream of short-lived publishers cannot grow it.
const MAX_KNOWN: usize = 1024;

/// Publisher id → pid of its process, filled on first sight. A hash map: the world looks up
/// every robot's state, and a list searched per sample cost O(N²) per tick. Fx, not SipHash:
/// the keys are port ids drawn by iceoryx2 in the publishing process and the map is bounded
/// (`MAX_KNOWN`), so a keyed hash buys nothing, and SipHash showed in the world's profile
/// (BENCHMARKS.md, "A tick's cost: the messages").
#[derive(Debug, Default)]
pub(crate) struct Senders {
    known: RefCell<FxHashMap<UniquePublisherId, Option<u32>>>,
}

impl Senders {
    /// The sender of a sample from publisher `id`; `list` walks the service's publishers.
    pub(crate) fn of(
        &self,
        id: UniquePublisherId,
        list: impl FnOnce(&mut dyn FnMut(&PublisherDetails) -> CallbackProgression),
    ) -> Sender {
        let origin = PortOrigin(id);
        if let Some(pid) = self.known.borrow().get(&id) {
            return Sender { origin, pid: *pid };
        }
        let mut pid = None;
        list(&mut |d| {
            if d.publisher_id == id {
                pid = d
                    .node_id
                    .pid::<ipc::Service>()
                    .ok()
                    .and_then(|p| u32::try_from(p.value()).ok());
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        // An unknown publisher is not remembered: it may be listed a moment later.
        if pid.is_some() {
            let mut known = self.known.borrow_mut();
            if known.len() >= MAX_KNOWN {
                known.clear();
            }
            known.insert(id, pid);
        }
        Sender { origin, pid }
    }
}

/// Name of the environment variable in which a launcher gives its children its pid.
pub const LAUNCHER_PID_ENV: &str = "HFC_SWARM_LAUNCHER_PID";

/// The sender rules' view of this host's processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OsProcesses {
    /// The launcher this process was started by, if any: then only its children (and itself)
    /// may own a sender.
    pub launcher: Option<u32>,
}

impl OsProcesses {
    /// This process's view: under a launcher when [`LAUNCHER_PID_ENV`] names this process's
    /// parent (an inherited variable that names another process is ignored).
    pub fn of_this_process() -> Self {
        let parent = std::os::unix::process::parent_id();
        let launcher = std::env::var(LAUNCHER_PID_ENV)
            .ok()
            .and_then(|v| v.parse::<u32>().ok())
            .filter(|&p| p == parent);
        Self { launcher }
    }

    /// The launcher's own view: its children may own senders.
    pub fn of_launcher() -> Self {
        Self {
            launcher: Some(std::process::id()),
        }
    }
}

impl Processes for OsProcesses {
    fn exists(&self, pid: u32) -> bool {
        stat_of(pid).is_some_and(|s| !matches!(s.state, 'Z' | 'X' | 'x'))
    }

    fn eligible(&self, pid: u32) -> bool {
        match self.launcher {
            None => true,
            Some(l) => pid == l || stat_of(pid).is_some_and(|s| s.parent == l),
        }
    }
}

/// The state letter `/proc/<pid>/stat` gives process `pid` (`R`, `S`, `Z`, …); None when
/// there is no such process.
pub fn process_state(pid: u32) -> Option<char> {
    stat_of(pid).map(|s| s.state)
}

/// What `/proc/<pid>/stat` says of a process.
struct Stat {
    state: char,
    parent: u32,
}

fn stat_of(pid: u32) -> Option<Stat> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The fields after the parenthesised command name (which may hold spaces and parentheses).
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace();
    let state = fields.next()?.chars().next()?;
    let parent = fields.next()?.parse().ok()?;
    Some(Stat { state, parent })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_exists_and_its_parent_is_read_from_proc() {
        let me = std::process::id();
        let s = stat_of(me).expect("own stat");
        assert_eq!(s.parent, std::os::unix::process::parent_id());
        assert!(OsProcesses { launcher: None }.exists(me));
    }

    #[test]
    fn under_a_launcher_only_its_children_are_eligible() {
        let me = std::process::id();
        let parent = std::os::unix::process::parent_id();
        let under_parent = OsProcesses {
            launcher: Some(parent),
        };
        assert!(under_parent.eligible(me), "a child of the launcher");
        assert!(under_parent.eligible(parent), "the launcher itself");
        let under_me = OsProcesses { launcher: Some(me) };
        assert!(!under_me.eligible(parent), "not a child of the launcher");
        assert!(OsProcesses { launcher: None }.eligible(parent));
    }

    #[test]
    fn an_ended_process_does_not_exist() {
        let mut child = std::process::Command::new("true").spawn().expect("spawn");
        let pid = child.id();
        child.wait().expect("reaped");
        assert!(!OsProcesses { launcher: None }.exists(pid));
    }
}
