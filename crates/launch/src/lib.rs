//! `swarm-launch`: the launcher and every process kind of a swarm, in one executable (the
//! crate's binaries are thin entry points over these modules; `swarm-ctl` is [`ctl`]).
//!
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

pub mod ctl;
pub mod foxglove;
pub mod launch;
pub mod observe;
pub mod robot;
pub mod trainer;
pub mod world;

use clap::Parser;
use std::process::ExitCode;

pub use hfc_runtime::launch::role::{Role, SELF_EXE, self_exe, set_process_name};

/// The entry point of a role that lives in another crate (the bridge, in `hfc-bridge`).
pub type RoleMain = fn() -> ExitCode;

/// Runs `role`'s entry point on this process's arguments; `bridge` is the bridge's, in an
/// executable that has it (the `swarm` tool), `None` in one without (this crate's launcher).
pub fn main_of(role: Role, bridge: Option<RoleMain>) -> ExitCode {
    match role {
        Role::Launch => launch::run(launch::LaunchArgs::parse(), bridge),
        Role::World => world::main(),
        Role::Robot => robot::main(),
        Role::Trainer => trainer::main(),
        Role::Bridge => match bridge {
            Some(main) => main(),
            None => {
                eprintln!("swarm-bridge: {NO_BRIDGE}");
                ExitCode::from(hfc_runtime::cli::EXIT_BAD_INPUT as u8)
            }
        },
    }
}

/// What an executable without the Zenoh bridge says when asked for it.
pub const NO_BRIDGE: &str = "this executable has no Zenoh bridge (it keeps the launcher small);     the `swarm` tool has it: `swarm launch --role ...`";

/// Runs the role `argv[0]` names, if it names one (`bridge` as for [`main_of`]); `None` lets
/// the caller run its own main.
pub fn run_named_role(bridge: Option<RoleMain>) -> Option<ExitCode> {
    let argv0 = std::env::args_os().next()?;
    Role::from_argv0(&argv0).map(|role| main_of(role, bridge))
}
