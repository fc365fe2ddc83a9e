//! `swarm-launch --hunters N`: starts a whole hunt on this machine — the world process and
//! one process per robot, over iceoryx2 shared memory — supervises it (reaps, restarts with
//! backoff, answers `swarm-ctl`), and prints the hunt's summary at the end.
//!
//! With `--train` a `swarm-trainer` runs too (supervised like the others) and the summary
//! (`--json`: `trainer`, `trainer_restarts`) reports its joint transitions, updates, drops and
//! the weights version each robot runs.
//!
//! Split over hosts: `--role world --zenoh-listen tcp/ADDR:PORT` runs the world and a
//! `swarm-bridge` (and prints the hunt's summary at the end; `--robot-ids` adds local robots); `--role robots --robot-ids 0-1
//! --zenoh-connect tcp/ADDR:PORT` runs those robots and a bridge on another host. Both sides
//! take the same hunt flags (`--seed`, `--hunters`, `--config`, ...): the robots derive their
//! randomness from them. Without `--role` everything runs here, as before.
//!
//! Exit codes: 0 the hunt ended (captured or not) or `swarm-ctl stop`; 130 Ctrl-C (the summary
//! of the hunt so far is still printed); 2 bad input (configuration, flags, swarm id in use);
//! 1 any other failure (e.g. the world kept crashing).
//!
//! The world, robot, trainer and bridge processes are this executable again, started with the
//! role's name as `argv[0]` (`swarm_launch`): it needs no other file.

fn main() -> std::process::ExitCode {
    swarm_launch::run_named_role(None).unwrap_or_else(swarm_launch::launch::main)
}
