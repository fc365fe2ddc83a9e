//! `swarm-bridge`: joins this host's part of a swarm to the other hosts' over Zenoh — forwards
//! the world ticks, robot states, map and oracle target between the local iceoryx2 bus and the
//! keys `hfc/<swarm-id>/v<N>/…`, both ways. Normally started by `swarm-launch --role …`.
//!
//! Exit codes: 0 stopped (SIGINT/SIGTERM); 2 bad input (swarm id, endpoint); 1 any other
//! failure (the Zenoh session or a local port could not be made).
//!
//! Environment (inherited through `swarm-launch`, which starts the bridge with its stdout
//! closed): [`STATS_ENV`] names a file the final statistics, with the per-hop times
//! ([`crate::hops`]), are written to as JSON; [`ZENOH_ENV`] sets Zenoh configuration entries
//! after the bridge's own, as `key=json5;key=json5` (e.g.
//! `transport/unicast/lowlatency=true`), [`INJECT_ENV`] where messages from Zenoh are
//! injected ([`crate::InjectIn`]), [`WAKE_ENV`] what wakes the bus side
//! ([`crate::WakeBy`]), [`PRIORITY_ENV`] the bridge's CPU priority
//! ([`crate::sched::Priority`]) and [`TICK_SPIN_ENV`] who spins for the next tick on the
//! world's host ([`crate::TickSpin`]), for tuning without a rebuild.

use crate::inbound::LocalParts;
use crate::sched::Priority;
use crate::{BridgeError, BridgeOptions, InjectIn, TickSpin, WakeBy, run_bridge};
use clap::Parser;
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, SwarmArgs};
use std::process::ExitCode;

/// A file the bridge writes its final [`crate::BridgeStats`] to, as JSON.
pub const STATS_ENV: &str = "HFC_BRIDGE_STATS";
/// Zenoh configuration entries set after the bridge's own: `key=json5;key=json5`.
pub const ZENOH_ENV: &str = "HFC_BRIDGE_ZENOH";
/// Where messages from Zenoh are injected: `callback` or `thread` ([`crate::InjectIn`]).
pub const INJECT_ENV: &str = "HFC_BRIDGE_INJECT";
/// What wakes the bridge's bus side: `clock` or `listener` ([`crate::WakeBy`]).
pub const WAKE_ENV: &str = "HFC_BRIDGE_WAKE";
/// The bridge's CPU priority: `normal`, `nice:N` or `fifo:N` ([`crate::sched::Priority`]).
pub const PRIORITY_ENV: &str = "HFC_BRIDGE_PRIORITY";
/// Who spins for the next tick on the world's host: `off`, `follow` or `ahead`
/// ([`crate::TickSpin`]).
pub const TICK_SPIN_ENV: &str = "HFC_BRIDGE_TICK_SPIN";

/// Zenoh's thread pools for a bridge, as Zenoh reads them from `ZENOH_RUNTIME` (RON): one
/// runtime with one worker thread that every other runtime hands over to, instead of six
/// threads (two receive workers, transmit, application, network, acceptor). On a host whose
/// cores the swarm's processes already share, each extra thread on a message's way is one
/// more wake-up and context switch (BENCHMARKS.md, "Across hosts", the Zenoh hop); with the
/// low-latency transport the bridge's own threads write to the socket themselves, so the one
/// worker only reads.
pub const ZENOH_RUNTIME: &str = "(rx:(worker_threads:1),app:(handover:rx),acc:(handover:rx),\
                                  net:(handover:rx),tx:(handover:rx))";

/// Sets `ZENOH_RUNTIME` to [`ZENOH_RUNTIME`] unless the environment already names one (a
/// value given is kept, for trials).
///
/// # Safety
/// Changes the process environment: call it before any thread is started (no other thread
/// may read or write the environment at the same time).
pub unsafe fn default_zenoh_runtime() {
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        // SAFETY: the caller guarantees no other thread exists yet.
        unsafe { std::env::set_var("ZENOH_RUNTIME", ZENOH_RUNTIME) };
    }
}

/// The `key=value` entries of [`ZENOH_ENV`]'s text (empty parts are skipped).
pub fn zenoh_overrides(text: &str) -> Result<Vec<(String, String)>, String> {
    text.split(';')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| {
            p.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| format!("{ZENOH_ENV}: {p:?} is not key=value"))
        })
        .collect()
}
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "swarm-bridge",
    version,
    about = "Forward a swarm's services between this host's iceoryx2 bus and Zenoh"
)]
struct Args {
    #[command(flatten)]
    swarm: SwarmArgs,
    /// Zenoh endpoint to listen on, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint of another bridge or a router, e.g. tcp/10.0.0.1:7447 (repeatable);
    /// retried until it answers.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// What this host runs: `world` (the world, and the robots of --robot-ids) or `robots`
    /// (only the robots of --robot-ids). The bridge takes from the network only what this
    /// host lacks: robot states of the other hosts' robots, or the world's services.
    #[arg(long, value_enum)]
    host: Host,
    /// The robots that run on this host, e.g. `0,1` (their states are never taken from the
    /// network).
    #[arg(long, value_name = "IDS", value_delimiter = ',')]
    robot_ids: Vec<u32>,
    /// Print what was forwarded as JSON on stdout at the end.
    #[arg(long)]
    json: bool,
}

/// What a host runs (`--host`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Host {
    /// The world (and possibly some robots).
    World,
    /// Only robots.
    Robots,
}

/// The bridge role's entry point (`swarm-bridge` and the launcher's bridge child).
pub fn main() -> ExitCode {
    // SAFETY: first thing in the bridge's process, before any thread is started.
    unsafe { default_zenoh_runtime() };
    hfc_runtime::launch::role::set_process_name("swarm-bridge");
    let args = Args::parse();
    let _log = args.swarm.init_logs("bridge", 0);
    if args.listen.is_empty() && args.connect.is_empty() {
        eprintln!("swarm-bridge: give at least one --listen or --connect endpoint");
        return ExitCode::from(EXIT_BAD_INPUT as u8);
    }
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-bridge: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let flag = stop.clone();
        if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
            eprintln!("swarm-bridge: cannot install the signal handler: {e}");
            return ExitCode::from(EXIT_FAILURE as u8);
        }
    }
    let zenoh_overrides = match zenoh_overrides(&std::env::var(ZENOH_ENV).unwrap_or_default()) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("swarm-bridge: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let inject_in = match std::env::var(INJECT_ENV) {
        Ok(text) => match text.parse::<InjectIn>() {
            Ok(m) => m,
            Err(e) => {
                eprintln!("swarm-bridge: {INJECT_ENV}: {e}");
                return ExitCode::from(EXIT_BAD_INPUT as u8);
            }
        },
        Err(_) => InjectIn::default(),
    };
    let wake_by = match std::env::var(WAKE_ENV) {
        Ok(text) => match text.parse::<WakeBy>() {
            Ok(m) => m,
            Err(e) => {
                eprintln!("swarm-bridge: {WAKE_ENV}: {e}");
                return ExitCode::from(EXIT_BAD_INPUT as u8);
            }
        },
        Err(_) => WakeBy::default(),
    };
    let tick_spin = match std::env::var(TICK_SPIN_ENV) {
        Ok(text) => match text.parse::<TickSpin>() {
            Ok(f) => f,
            Err(e) => {
                eprintln!("swarm-bridge: {TICK_SPIN_ENV}: {e}");
                return ExitCode::from(EXIT_BAD_INPUT as u8);
            }
        },
        Err(_) => TickSpin::default(),
    };
    let (priority, asked) = match std::env::var(PRIORITY_ENV) {
        Ok(text) => match text.parse::<Priority>() {
            Ok(p) => (p, true),
            Err(e) => {
                eprintln!("swarm-bridge: {PRIORITY_ENV}: {e}");
                return ExitCode::from(EXIT_BAD_INPUT as u8);
            }
        },
        Err(_) => (Priority::DEFAULT, false),
    };
    // Before the Zenoh session: its threads inherit it. Without the privilege the bridge
    // still works, at the priority it was started with; only a priority asked for by name
    // says so.
    if let Err(e) = priority.apply()
        && asked
    {
        eprintln!("swarm-bridge: {e}; running at the inherited priority");
    }
    let opts = BridgeOptions {
        scope,
        listen: args.listen,
        connect: args.connect,
        wait: args.swarm.wait,
        local: LocalParts {
            world: args.host == Host::World,
            robots: args.robot_ids,
        },
        zenoh_overrides,
        inject_in,
        wake_by,
        tick_spin,
    };
    match run_bridge(&opts, stop) {
        Ok(stats) => {
            let text = serde_json::to_string(&stats).unwrap_or_default();
            if args.json {
                println!("{text}");
            }
            if let Some(path) = std::env::var_os(STATS_ENV)
                && let Err(e) = std::fs::write(&path, &text)
            {
                eprintln!(
                    "swarm-bridge: {}: {e}",
                    std::path::Path::new(&path).display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("swarm-bridge: {e}");
            let code = match e {
                BridgeError::Config { .. } | BridgeError::ServiceName(_) => EXIT_BAD_INPUT,
                _ => EXIT_FAILURE,
            };
            ExitCode::from(code as u8)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_overrides_are_key_value_pairs() {
        assert_eq!(
            zenoh_overrides(" transport/unicast/lowlatency=true; a/b = [1, 2] ;"),
            Ok(vec![
                (
                    "transport/unicast/lowlatency".to_string(),
                    "true".to_string()
                ),
                ("a/b".to_string(), "[1, 2]".to_string()),
            ])
        );
        assert_eq!(zenoh_overrides(""), Ok(vec![]));
        assert!(zenoh_overrides("novalue").is_err());
    }
}
