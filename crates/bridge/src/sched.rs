//! The bridge's CPU priority against the swarm's other processes on its host.
//!
//! In lock-step, a tick wakes the world host's local robots and the bridge's tick export at
//! the same moment, and on a robots' host each state wakes the bridge while the other robots
//! still compute; on a machine with fewer cores than runnable threads the bridge (and the
//! Zenoh threads it wakes) then waits for a core behind robots whose work is not on the
//! critical path, since the remote robots cannot start before the tick has crossed. A
//! [`Priority`] other than [`Priority::Normal`] is set on the calling thread before the Zenoh
//! session exists, so every thread the bridge and Zenoh start after it inherits it (Linux
//! keeps nice values and scheduling policies per thread, and new threads copy them).
//! Priorities change only who runs first, never what is sent: the lock-step and every
//! `trajectory_hash` are untouched.
//!
//! The default is [`Priority::DEFAULT`] (`SCHED_FIFO` at the lowest real-time priority, 1,
//! below the kernel's interrupt threads at 50), measured against `normal` in
//! `swarm bench bridge` (BENCHMARKS.md, "Across hosts"). Where the process may not take it
//! (no `CAP_SYS_NICE`), the bridge runs at the priority it inherited.

/// How the bridge's threads are scheduled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Priority {
    /// As the process was started.
    Normal,
    /// `SCHED_OTHER` with this nice value (−20 ..= 19; below 0 needs `CAP_SYS_NICE`).
    Nice(i32),
    /// `SCHED_FIFO` at this real-time priority (1 ..= 99; needs `CAP_SYS_NICE` or an
    /// `RLIMIT_RTPRIO`): a woken bridge thread runs at once. Its threads block on sockets and
    /// futexes between messages, and the kernel's real-time throttling keeps a share of each
    /// core for the others in any case.
    Fifo(i32),
}

/// Why a [`Priority`] could not be read or set.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SchedError {
    /// The text is not `normal`, `nice:N` or `fifo:N`, or N is out of range.
    #[error("{0:?} is not normal, nice:N (-20..=19) or fifo:N (1..=99)")]
    Parse(String),
    /// The kernel refused it (typically `EPERM` without `CAP_SYS_NICE`).
    #[error("cannot set {priority:?}: {reason}")]
    Refused { priority: Priority, reason: String },
}

impl std::str::FromStr for Priority {
    type Err = SchedError;
    /// `normal`, `nice:N` or `fifo:N`.
    fn from_str(s: &str) -> Result<Self, SchedError> {
        let bad = || SchedError::Parse(s.to_string());
        if s == "normal" {
            return Ok(Priority::Normal);
        }
        let (kind, n) = s.split_once(':').ok_or_else(bad)?;
        let n: i32 = n.parse().map_err(|_| bad())?;
        match kind {
            "nice" if (-20..=19).contains(&n) => Ok(Priority::Nice(n)),
            "fifo" if (1..=99).contains(&n) => Ok(Priority::Fifo(n)),
            _ => Err(bad()),
        }
    }
}

impl Priority {
    /// What a bridge takes unless told otherwise (`HFC_BRIDGE_PRIORITY`).
    pub const DEFAULT: Priority = Priority::Fifo(1);

    /// Sets this priority on the calling thread (and so on the threads it starts after).
    pub fn apply(self) -> Result<(), SchedError> {
        let refused = |priority| SchedError::Refused {
            priority,
            reason: std::io::Error::last_os_error().to_string(),
        };
        match self {
            Priority::Normal => Ok(()),
            Priority::Nice(n) => {
                // SAFETY: setpriority(2) on the calling thread (who 0); no memory is passed.
                let rc = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, n) };
                if rc == 0 { Ok(()) } else { Err(refused(self)) }
            }
            Priority::Fifo(p) => {
                let param = libc::sched_param { sched_priority: p };
                // SAFETY: sched_setscheduler(2) on the calling thread (pid 0) with a valid,
                // initialised `sched_param` that outlives the call.
                let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
                if rc == 0 { Ok(()) } else { Err(refused(self)) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_parse_with_their_ranges() {
        assert_eq!("normal".parse(), Ok(Priority::Normal));
        assert_eq!("nice:-5".parse(), Ok(Priority::Nice(-5)));
        assert_eq!("fifo:10".parse(), Ok(Priority::Fifo(10)));
        for bad in [
            "nice:20", "fifo:0", "fifo:100", "rr:5", "nice", "fifo:x", "",
        ] {
            assert!(bad.parse::<Priority>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_thread_takes_a_lower_priority_and_passes_it_on() {
        // Raising the nice value needs no privilege; the test's own thread only.
        std::thread::spawn(|| {
            Priority::Nice(19).apply().expect("nice 19");
            let inherited = std::thread::spawn(|| {
                // SAFETY: getpriority(2) of the calling thread.
                unsafe { libc::getpriority(libc::PRIO_PROCESS, 0) }
            })
            .join()
            .expect("child thread");
            assert_eq!(inherited, 19);
        })
        .join()
        .expect("test thread");
        assert_eq!(Priority::Normal.apply(), Ok(()));
    }
}
