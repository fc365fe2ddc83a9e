//! What a swarm of N robots needs from its host, checked before the first process starts.
//!
//! The layout bounds a swarm at [`MAX_ROBOTS`](shm_layout::MAX_ROBOTS); a host usually stops it earlier. Three limits
//! are checked here, each failing with an error that names the limit, what the swarm needs
//! and how to raise it:
//! - open files (`RLIMIT_NOFILE`, per process): iceoryx2 keeps a file descriptor per shared
//!   memory segment it maps and per event socket, so the world (which maps every robot's
//!   state segment and connection, and wakes every robot) and the launcher need a number that
//!   grows with N. A soft limit below the need is raised up to the hard limit (the children
//!   inherit it); only a hard limit below the need is an error.
//! - free space in `/dev/shm`, where iceoryx2 creates every segment: the sum of the
//!   segments' sizes (an upper bound; tmpfs allocates a page only when it is touched).
//! - iceoryx2's per-service maxima ([`TopicQos::for_service`]): every service must admit N
//!   robots plus the other processes ([`capacity_shortfall`]).
//!
//! The estimates are models calibrated on measurements (`docs/ARCHITECTURE.md`, "Limits of a
//! host"); they err on the large side. Pure apart from [`check_host`], which reads (and may
//! raise) the process's limits and the file system's free space.

use crate::ipc::TopicQos;
use shm_layout::Service;
use std::path::Path;

/// Where iceoryx2 creates its shared memory segments on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// File descriptors of a process of the swarm before any per-robot one: the standard
/// streams, the node's files, the swarm-wide services' config segments and event sockets,
/// the log and the recorder's files.
pub const BASE_FDS: u64 = 256;

/// File descriptors the busiest process (the world) holds per robot, with a margin: measured
/// 8.2 at N = 64 (per robot: its state segment, three connections (tick, state, refusals),
/// two event sockets and two event segments); a launcher serving the live view and Foxglove
/// holds about 6.
pub const FDS_PER_ROBOT: u64 = 10;

/// Bytes iceoryx2 adds to every sample (its header, the alignment of the user header and
/// payload), rounded up.
const SAMPLE_OVERHEAD: u64 = 128;

/// What a host lacks for a swarm.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HostLimitError {
    /// The hard open-file limit is below what the busiest process of the swarm needs.
    #[error(
        "{hunters} robots need about {needed} open files per process (iceoryx2 keeps one per \
         shared-memory segment and event socket), but the hard limit RLIMIT_NOFILE is \
         {hard}: raise it (as root: `ulimit -Hn {needed}`, or `LimitNOFILE={needed}` in a \
         systemd unit, or `nofile` in /etc/security/limits.conf) or run fewer --hunters"
    )]
    OpenFiles {
        hunters: usize,
        needed: u64,
        hard: u64,
    },
    /// The soft open-file limit could not be raised to what the swarm needs.
    #[error(
        "{hunters} robots need about {needed} open files per process, the soft limit \
         RLIMIT_NOFILE is {soft} and raising it failed ({reason}): run `ulimit -n {needed}` \
         before swarm-launch"
    )]
    RaiseOpenFiles {
        hunters: usize,
        needed: u64,
        soft: u64,
        reason: String,
    },
    /// The shared memory file system has too little room for the swarm's segments.
    #[error(
        "{hunters} robots need up to {needed_mib} MiB of shared memory in {dir}, which has \
         {free_mib} MiB free: free space there (stopped swarms' segments are removed by \
         `swarm-ctl cleanup`), enlarge it (as root: `mount -o remount,size=<bytes> {dir}`) \
         or run fewer --hunters"
    )]
    SharedMemory {
        hunters: usize,
        dir: String,
        needed_mib: u64,
        free_mib: u64,
    },
    /// A service of the capacity table admits fewer ports than a swarm of this size opens.
    #[error(
        "the {service} service admits {max} {what} but {hunters} robots need {needed}: \
         raise it in `TopicQos::for_service` (crates/runtime/src/ipc/topic.rs)"
    )]
    ServiceCapacity {
        service: String,
        what: &'static str,
        max: usize,
        needed: usize,
        hunters: usize,
    },
}

impl hfc_core::failure::Failure for HostLimitError {
    /// The swarm asked for does not fit this host: starting it again cannot help.
    fn exit_code(&self) -> i32 {
        hfc_core::failure::EXIT_BAD_INPUT
    }
}

/// Open files the busiest process of a swarm of `hunters` robots needs.
pub fn fds_needed(hunters: usize) -> u64 {
    BASE_FDS + FDS_PER_ROBOT * hunters as u64
}

/// Samples a publisher of `q`'s service preallocates (iceoryx2's rule: every subscriber's
/// buffer and borrowed samples, the history and the publisher's loans).
fn samples(q: &TopicQos) -> u64 {
    (q.max_subscribers * (q.subscriber_max_buffer + q.subscriber_max_borrowed)
        + q.history
        + q.publisher_max_loans) as u64
}

/// Bytes of one publisher's data segment: its samples of `payload` bytes each.
fn data_segment(q: &TopicQos, payload: u64) -> u64 {
    samples(q) * (payload + SAMPLE_OVERHEAD)
}

/// Bytes of one publisher-subscriber connection: one "in use" flag per sample and segment,
/// the queues, and a page of bookkeeping.
fn connection(q: &TopicQos) -> u64 {
    let segments = if q.grow_slices { 256 } else { 1 };
    samples(q) * segments + 8 * (q.subscriber_max_buffer as u64 + samples(q)) + 4096
}

/// Bytes of shared memory a swarm of `hunters` robots on a map of `obstacles` creates at
/// most (world, robots, launcher and two observers; the trainer's services are not counted).
pub fn shm_needed(hunters: usize, obstacles: usize) -> u64 {
    let n = hunters as u64;
    let observers = 3u64; // launcher, live view, Foxglove
    let tick = TopicQos::for_service(Service::WorldTick);
    let state = TopicQos::for_service(Service::RobotState);
    let map = TopicQos::for_service(Service::Map);
    let refusals = TopicQos::for_service(Service::Refusals);
    let tick_bytes =
        size_of::<shm_layout::WorldTick>() as u64 + n * size_of::<shm_layout::RobotSlot>() as u64;
    let map_bytes = size_of::<shm_layout::MapInfo>() as u64
        + obstacles.max(1) as u64 * size_of::<shm_layout::Obstacle>() as u64;
    let state_bytes = size_of::<shm_layout::RobotState>() as u64;
    let refusal_bytes = size_of::<shm_layout::Refusals>() as u64;
    // The world's tick and map, to every robot and observer.
    let tick_total = data_segment(&tick, tick_bytes) + (n + observers) * connection(&tick);
    let map_total = data_segment(&map, map_bytes) + (n + observers) * connection(&map);
    // Every robot's state, to the world and the observers.
    let state_total =
        n * (data_segment(&state, state_bytes) + (1 + observers) * connection(&state));
    // Every process's refusal counts, to at most the observers.
    let refusal_total =
        (n + 2) * (data_segment(&refusals, refusal_bytes) + observers * connection(&refusals));
    // The swarm-wide services' small segments (target, health, control, configs): a bound.
    let rest = 64 << 20;
    tick_total + map_total + state_total + refusal_total + rest
}

/// The first service of the capacity table that cannot hold a swarm of `hunters` robots: each
/// must admit every robot (twice where a restarted robot overlaps its predecessor), the
/// world, the launcher and observers.
pub fn capacity_shortfall(hunters: usize) -> Option<HostLimitError> {
    let robots = hunters;
    let others = 4; // world, launcher, a live view, a recorder or bridge
    for service in Service::SWARM_WIDE {
        let q = TopicQos::for_service(service);
        let (subscribers, publishers) = match service {
            Service::WorldTick | Service::Map | Service::OracleTarget => (robots + others, 1),
            Service::RobotState | Service::Transition => (others, robots),
            Service::Refusals => (1, robots + others),
            _ => (1, 1),
        };
        let nodes = subscribers + publishers;
        for (what, max, needed) in [
            ("subscribers", q.max_subscribers, subscribers),
            ("publishers", q.max_publishers, publishers),
            ("nodes", q.max_nodes, nodes),
        ] {
            if max < needed {
                return Some(HostLimitError::ServiceCapacity {
                    service: crate::topics::topic_name(service),
                    what,
                    max,
                    needed,
                    hunters,
                });
            }
        }
    }
    None
}

/// Checks that this host can run a swarm of `hunters` robots (at most [`MAX_ROBOTS`](shm_layout::MAX_ROBOTS), which
/// the config's validation already ensures) on a map of `obstacles`: the service maxima, the
/// open-file limit (raising the soft limit up to the hard one if needed) and the free space
/// in [`SHM_DIR`].
pub fn check_host(hunters: usize, obstacles: usize) -> Result<(), HostLimitError> {
    if let Some(e) = capacity_shortfall(hunters) {
        return Err(e);
    }
    check_open_files(hunters)?;
    check_shared_memory(hunters, obstacles, Path::new(SHM_DIR))
}

fn check_open_files(hunters: usize) -> Result<(), HostLimitError> {
    let needed = fds_needed(hunters);
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes into the struct it is given.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) } != 0 {
        // Unknown limits: let the processes find out (iceoryx2 then names the failing port).
        return Ok(());
    }
    let (soft, hard): (u64, u64) = (lim.rlim_cur, lim.rlim_max);
    if soft >= needed || lim.rlim_cur == libc::RLIM_INFINITY {
        return Ok(());
    }
    if hard < needed && lim.rlim_max != libc::RLIM_INFINITY {
        return Err(HostLimitError::OpenFiles {
            hunters,
            needed,
            hard,
        });
    }
    let raised = libc::rlimit {
        rlim_cur: needed,
        rlim_max: lim.rlim_max,
    };
    // SAFETY: setrlimit reads the struct it is given; raising the soft limit up to the hard
    // one needs no privilege.
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &raised) } != 0 {
        return Err(HostLimitError::RaiseOpenFiles {
            hunters,
            needed,
            soft,
            reason: std::io::Error::last_os_error().to_string(),
        });
    }
    tracing::info!(
        soft,
        raised = needed,
        "raised the open-file limit for the swarm"
    );
    Ok(())
}

fn check_shared_memory(hunters: usize, obstacles: usize, dir: &Path) -> Result<(), HostLimitError> {
    let Some(free) = free_bytes(dir) else {
        // No such file system (not Linux, or not mounted): iceoryx2 decides.
        return Ok(());
    };
    let needed = shm_needed(hunters, obstacles);
    if needed > free {
        return Err(HostLimitError::SharedMemory {
            hunters,
            dir: dir.display().to_string(),
            needed_mib: needed.div_ceil(1 << 20),
            free_mib: free >> 20,
        });
    }
    Ok(())
}

/// Bytes an unprivileged process may still write in the file system of `dir`.
fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let path = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    // SAFETY: statvfs fills the zeroed struct it is given from a NUL-terminated path.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut st) } != 0 {
        return None;
    }
    Some(st.f_bavail.saturating_mul(st.f_frsize))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_admits_the_largest_swarm() {
        assert_eq!(capacity_shortfall(shm_layout::MAX_ROBOTS), None);
    }

    #[test]
    fn needs_grow_with_the_swarm_and_stay_small_for_a_small_one() {
        assert!(fds_needed(1024) > fds_needed(64));
        assert!(shm_needed(1024, 10) > shm_needed(64, 10));
        // A swarm of four fits a small /dev/shm (a container's default is 64 MiB).
        assert!(shm_needed(4, 10) < 160 << 20, "{}", shm_needed(4, 10) >> 20);
    }

    #[test]
    fn errors_name_the_limit_and_how_to_raise_it() {
        let e = HostLimitError::OpenFiles {
            hunters: 1024,
            needed: fds_needed(1024),
            hard: 4096,
        };
        let text = e.to_string();
        assert!(
            text.contains("RLIMIT_NOFILE") && text.contains("ulimit -Hn"),
            "{text}"
        );
        let e = HostLimitError::SharedMemory {
            hunters: 1024,
            dir: SHM_DIR.into(),
            needed_mib: 900,
            free_mib: 64,
        };
        assert!(e.to_string().contains("/dev/shm") && e.to_string().contains("remount"));
    }

    #[test]
    fn a_missing_file_system_has_no_free_space_to_report() {
        assert_eq!(free_bytes(Path::new("/no/such/dir")), None);
        assert!(check_shared_memory(4, 10, Path::new("/no/such/dir")).is_ok());
    }
}
