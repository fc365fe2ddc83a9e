//! The process kinds of a swarm, all in one executable: the launcher starts the world, the
//! robots, the trainer and the bridge by re-executing its own executable (`/proc/self/exe`)
//! with the role's name as `argv[0]`, the way a multi-call binary works. So a launcher needs no
//! sibling files, whatever built, installed or copied it.
//!
//! [`run_named_role`] is the first thing every entry point calls: when `argv[0]`'s file name
//! is a role's executable name (`swarm-world`, `swarm-robot`, `swarm-trainer`, `swarm-bridge`,
//! `swarm-launch`), it runs that role and returns its exit code. Each role names its process
//! after itself ([`set_process_name`]), so `ps` and `top` show `swarm-robot 3` or
//! `swarm-world`. The separate `swarm-world`, `swarm-robot`, ... binaries call the same role
//! functions, for people who start processes by hand; nothing depends on them.

pub mod launch;
pub mod robot;
pub mod trainer;
pub mod world;

#[cfg(feature = "bridge")]
pub mod bridge;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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

    /// Whether this build can run the role (the bridge needs the `bridge` feature).
    pub fn available(self) -> bool {
        self != Role::Bridge || cfg!(feature = "bridge")
    }

    /// Runs the role's entry point on this process's arguments.
    pub fn main(self) -> ExitCode {
        match self {
            Role::Launch => launch::main(),
            Role::World => world::main(),
            Role::Robot => robot::main(),
            Role::Trainer => trainer::main(),
            #[cfg(feature = "bridge")]
            Role::Bridge => bridge::main(),
            #[cfg(not(feature = "bridge"))]
            Role::Bridge => {
                eprintln!("swarm-bridge: {}", NO_BRIDGE);
                ExitCode::from(crate::cli::EXIT_BAD_INPUT as u8)
            }
        }
    }
}

/// What a build without the Zenoh bridge says when asked for it.
pub const NO_BRIDGE: &str = "this executable was built without the Zenoh bridge (cargo \
    feature `bridge`); the `swarm` tool has it (`swarm launch ...`), or build the launcher with \
    `cargo build --release -p swarm-launch --features bridge`";

/// Runs the role `argv[0]` names, if it names one; `None` lets the caller run its own main.
pub fn run_named_role() -> Option<ExitCode> {
    let argv0 = std::env::args_os().next()?;
    Role::from_argv0(&argv0).map(Role::main)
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
