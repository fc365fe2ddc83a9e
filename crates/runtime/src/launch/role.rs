//! The process kinds of a swarm by the executable names they run under. One executable runs
//! them all: the launcher starts each child from its own executable with the kind's name as
//! `argv[0]` (see the `swarm-launch` crate), and each kind names its process after itself.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The executable a launcher re-executes for its children: its own, as the kernel has it open
/// (so a rebuilt or deleted file on disk does not change what runs).
pub const SELF_EXE: &str = "/proc/self/exe";

/// One process kind of a swarm, by the executable name it runs under.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `swarm-launch`: starts and supervises the others.
    Launch,
    /// `swarm-world`: obstacles, target, the lock-step tick.
    World,
    /// `swarm-robot`: one robot.
    Robot,
    /// `swarm-trainer`: the online MADDPG learner.
    Trainer,
    /// `swarm-bridge`: this host's services over Zenoh (only in builds with the bridge).
    Bridge,
}

impl Role {
    /// Every role, in the order of their names.
    pub const ALL: [Role; 5] = [
        Role::Launch,
        Role::World,
        Role::Robot,
        Role::Trainer,
        Role::Bridge,
    ];

    /// The executable name the role runs under (its `argv[0]`).
    pub fn exe_name(self) -> &'static str {
        match self {
            Role::Launch => "swarm-launch",
            Role::World => "swarm-world",
            Role::Robot => "swarm-robot",
            Role::Trainer => "swarm-trainer",
            Role::Bridge => "swarm-bridge",
        }
    }

    /// The role whose executable name is `argv0`'s file name, if any.
    pub fn from_argv0(argv0: &OsStr) -> Option<Role> {
        let name = Path::new(argv0).file_name()?.to_str()?;
        Role::ALL.into_iter().find(|r| r.exe_name() == name)
    }
}

/// The executable a launcher starts its children from: [`SELF_EXE`] where it exists (Linux),
/// else the path the OS reports for this process.
pub fn self_exe() -> PathBuf {
    let proc_exe = PathBuf::from(SELF_EXE);
    if proc_exe.exists() {
        return proc_exe;
    }
    std::env::current_exe().unwrap_or(proc_exe)
}

/// Names this process `name` for `ps` and `top` (the kernel keeps the first 15 bytes).
pub fn set_process_name(name: &str) {
    let mut buf = [0u8; 16];
    let n = name.len().min(15);
    buf[..n].copy_from_slice(&name.as_bytes()[..n]);
    // SAFETY: PR_SET_NAME reads a NUL-terminated string of at most 16 bytes from `buf`.
    unsafe {
        libc::prctl(libc::PR_SET_NAME, buf.as_ptr() as libc::c_ulong, 0, 0, 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_are_found_by_the_file_name_of_argv0_only() {
        assert_eq!(
            Role::from_argv0(OsStr::new("swarm-robot")),
            Some(Role::Robot)
        );
        assert_eq!(
            Role::from_argv0(OsStr::new("/opt/x/bin/swarm-world")),
            Some(Role::World)
        );
        assert_eq!(Role::from_argv0(OsStr::new("swarm")), None);
        assert_eq!(Role::from_argv0(OsStr::new("swarm-robot 3")), None);
        assert_eq!(Role::from_argv0(OsStr::new("my-launcher")), None);
        for r in Role::ALL {
            assert_eq!(Role::from_argv0(OsStr::new(r.exe_name())), Some(r));
        }
    }

    #[test]
    fn the_process_name_is_what_comm_shows() {
        let before = std::fs::read_to_string("/proc/thread-self/comm").unwrap();
        std::thread::spawn(|| {
            set_process_name("swarm-robot 1023");
            let comm = std::fs::read_to_string("/proc/thread-self/comm").unwrap();
            assert_eq!(comm.trim_end(), "swarm-robot 102");
        })
        .join()
        .unwrap();
        assert_eq!(
            std::fs::read_to_string("/proc/thread-self/comm").unwrap(),
            before
        );
    }
}
