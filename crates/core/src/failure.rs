//! Exit codes, decided for every error by one trait, [`Failure`]: bad input (configuration,
//! arguments, files) exits [`EXIT_BAD_INPUT`], so a supervisor does not restart a process that
//! would only fail again; anything else exits [`EXIT_FAILURE`]. Every crate implements it for
//! its own errors; the core's are here.

use crate::config::ConfigError;

/// Exit code for bad input (configuration, arguments, files): the launcher does not restart
/// a process that exits with it.
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code for any other failure.
pub const EXIT_FAILURE: i32 = 1;

/// An error that decides the exit code of the process it ends: [`EXIT_BAD_INPUT`] when the
/// input (configuration, arguments, files) is at fault, so that restarting cannot help,
/// [`EXIT_FAILURE`] otherwise.
///
/// Every error a command-line entry point can return implements it, each in the crate that
/// declares the error. The `swarm` tool's commands return only errors built from a
/// `Failure`, so an error type that has not chosen its exit code does not compile there.
pub trait Failure: std::error::Error {
    /// [`EXIT_BAD_INPUT`] or [`EXIT_FAILURE`].
    fn exit_code(&self) -> i32;
}

/// [`EXIT_BAD_INPUT`] if `bad_input`, else [`EXIT_FAILURE`].
pub fn exit_code(bad_input: bool) -> i32 {
    if bad_input {
        EXIT_BAD_INPUT
    } else {
        EXIT_FAILURE
    }
}

/// Every config error is the input's: an unreadable or unparsable file, a value out of range.
impl Failure for ConfigError {
    fn exit_code(&self) -> i32 {
        match self {
            ConfigError::Read { .. } | ConfigError::Parse { .. } | ConfigError::Invalid { .. } => {
                EXIT_BAD_INPUT
            }
        }
    }
}

/// A hunt fails only on its config or on an impossible world: both are the input's.
impl Failure for crate::sim::SimError {
    fn exit_code(&self) -> i32 {
        match self {
            crate::sim::SimError::Config(_) | crate::sim::SimError::World(_) => EXIT_BAD_INPUT,
        }
    }
}

/// A file that cannot be written (or read back intact) is the system's failure; a path that
/// names no file is bad input.
impl Failure for crate::persist::PersistError {
    fn exit_code(&self) -> i32 {
        match self {
            crate::persist::PersistError::Io { .. }
            | crate::persist::PersistError::Corrupt { .. } => EXIT_FAILURE,
            crate::persist::PersistError::NoFileName { .. } => EXIT_BAD_INPUT,
        }
    }
}
