//! `swarm top`: the live view of a running swarm, attached by its id (map, robots by role,
//! processes); the flags and the view are the library's ([`hfc_runtime::view`]).
//!
//! Exit codes: 0 when the view is closed; 2 for a bad swarm id or flag; 1 when the terminal or
//! the swarm's shared memory fails.

use crate::failure::CliError;

pub use hfc_runtime::view::TopArgs as Args;

pub fn run(args: &Args) -> Result<(), CliError> {
    Ok(hfc_runtime::view::run_top(args)?)
}
