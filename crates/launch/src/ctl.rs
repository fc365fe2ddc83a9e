//! `swarm-ctl --swarm-id ID status | kill K | restart K | stop | cleanup`: control a running
//! swarm from another terminal, through its launcher (`cleanup` works on a swarm that no longer
//! runs); `list | echo TOPIC | hz TOPIC` watch its topics directly ([`crate::observe`]).
//!
//! Exit codes: 0 done, 2 bad input (bad swarm id, unknown robot), 1 no launcher answered.

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, SwarmArgs};
use hfc_runtime::launch::control::{self, Answer, drops_by_name};
use hfc_runtime::launch::token::{ControlToken, token_path};
use hfc_runtime::swarm::refusals;
use serde_json::json;
use shm_layout::control::{
    PROCESS_BRIDGE, PROCESS_LAUNCHER, PROCESS_RECORDER, PROCESS_ROBOT, PROCESS_TRAINER,
    PROCESS_WORLD, REQUEST_KILL, REQUEST_RESTART, REQUEST_STATUS, REQUEST_STOP, TARGET_ALL,
};
use std::process::ExitCode;
use std::time::Duration;

/// `swarm-ctl`'s flags (also `swarm ctl`).
#[derive(Parser)]
#[command(
    name = "swarm-ctl",
    version,
    about = "Control a running hfc-swarm through its launcher"
)]
pub struct CtlArgs {
    #[command(flatten)]
    swarm: SwarmArgs,
    /// How long to wait for the launcher's answer, ms.
    #[arg(long, default_value_t = 5000)]
    timeout_ms: u64,
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// List every process: kind, id, pid, generation, restarts, last tick, alive.
    Status {
        /// Print `{"processes": [...]}` as JSON.
        #[arg(long)]
        json: bool,
    },
    /// SIGKILL robot K (the launcher restarts it as after any crash).
    Kill { id: u32 },
    /// Restart robot K now (a new generation, not counted against the restart intensity).
    Restart { id: u32 },
    /// Stop the whole swarm gracefully; the launcher prints the hunt's summary.
    Stop,
    /// Remove what dead processes of a swarm that no longer runs left in shared memory
    /// (iceoryx2's dead-node cleanup, then the swarm's node counter).
    Cleanup,
    /// The swarm's topics: payload type, publishers, nodes attached.
    List {
        /// Print `{"topics": [...]}` as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print every message of TOPIC (e.g. `world/tick`) as a JSON line.
    Echo {
        topic: String,
        /// Stop after N messages.
        #[arg(long, value_name = "N")]
        count: Option<u64>,
        /// Stop after S seconds (0: run until Ctrl-C).
        #[arg(long, value_name = "S", default_value_t = 0)]
        seconds: u64,
    },
    /// Print TOPIC's message rate and latency once a second.
    Hz {
        topic: String,
        /// Stop after S seconds (0: run until Ctrl-C).
        #[arg(long, value_name = "S", default_value_t = 0)]
        seconds: u64,
        /// One JSON object per second.
        #[arg(long)]
        json: bool,
    },
}

fn kind_name(k: u8) -> &'static str {
    match k {
        PROCESS_WORLD => "world",
        PROCESS_ROBOT => "robot",
        PROCESS_TRAINER => "trainer",
        PROCESS_RECORDER => "recorder",
        PROCESS_LAUNCHER => "launcher",
        PROCESS_BRIDGE => "bridge",
        _ => "unknown",
    }
}

/// The process a header's sender id names.
fn sender_name(id: u32) -> String {
    use shm_layout::header::{
        SENDER_BRIDGE, SENDER_CONTROL, SENDER_LAUNCHER, SENDER_TRAINER, SENDER_WORLD,
    };
    match id {
        SENDER_BRIDGE => "bridge".into(),
        SENDER_WORLD => "world".into(),
        SENDER_TRAINER => "trainer".into(),
        SENDER_LAUNCHER => "launcher".into(),
        SENDER_CONTROL => "control".into(),
        robot => format!("robot {robot}"),
    }
}

/// `cleanup`: iceoryx2's dead-node cleanup of the swarm's dead processes; exit 2 when some
/// process of the swarm is still alive.
fn cleanup(scope: &hfc_runtime::ipc::SwarmScope, swarm_id: &str) -> Result<u8> {
    let report = scope.remove_dead_nodes()?;
    let alive = scope
        .list_nodes()?
        .into_iter()
        .filter(|n| n.liveness == hfc_runtime::ipc::NodeLiveness::Alive)
        .count();
    if alive > 0 {
        eprintln!(
            "swarm-ctl: swarm {:?} still has {alive} live processes; removed {} dead ones",
            swarm_id, report.cleaned
        );
        return Ok(EXIT_BAD_INPUT as u8);
    }
    println!("removed {} dead processes' resources", report.cleaned);
    Ok(0)
}

/// `swarm-ctl`'s entry point.
pub fn main() -> ExitCode {
    run(&CtlArgs::parse())
}

/// Runs one control command; the exit code is `swarm-ctl`'s.
pub fn run(args: &CtlArgs) -> ExitCode {
    let _log = args
        .swarm
        .init_logs(&format!("ctl-{}", std::process::id()), 0);
    match request(args) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("swarm-ctl: {e:#}");
            ExitCode::from(EXIT_FAILURE as u8)
        }
    }
}

fn request(args: &CtlArgs) -> Result<u8> {
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-ctl: {e}");
            return Ok(EXIT_BAD_INPUT as u8);
        }
    };
    let (kind, robot_id) = match &args.command {
        Cmd::Cleanup => return cleanup(&scope, &args.swarm.swarm_id),
        Cmd::List { json } => return crate::observe::list(&scope, *json),
        Cmd::Echo {
            topic,
            count,
            seconds,
        } => return crate::observe::echo(&scope, topic, *count, *seconds),
        Cmd::Hz {
            topic,
            seconds,
            json,
        } => return crate::observe::hz(&scope, topic, *seconds, *json),
        Cmd::Status { .. } => (REQUEST_STATUS, TARGET_ALL),
        Cmd::Kill { id } => (REQUEST_KILL, *id),
        Cmd::Restart { id } => (REQUEST_RESTART, *id),
        Cmd::Stop => (REQUEST_STOP, TARGET_ALL),
    };
    let status = matches!(args.command, Cmd::Status { .. });
    if !status && ControlToken::read(&scope).is_none() {
        eprintln!(
            "swarm-ctl: no control token of swarm {:?} at {} (a launcher of this user writes it \
             there; without it the launcher refuses to kill, restart or stop)",
            args.swarm.swarm_id,
            token_path(&scope).display()
        );
        return Ok(EXIT_BAD_INPUT as u8);
    }
    let timeout = Duration::from_millis(args.timeout_ms);
    let Some(Answer {
        reply,
        health,
        refusals,
    }) = control::request(&scope, kind, robot_id, timeout, status)?
    else {
        anyhow::bail!(
            "no swarm-launch of swarm {:?} answered within {} ms (is it running?)",
            args.swarm.swarm_id,
            args.timeout_ms
        );
    };
    let entries = &reply.entries[..(reply.entry_count as usize).min(reply.entries.len())];
    match args.command {
        Cmd::Status { json } => {
            if json {
                let procs: Vec<_> = entries
                    .iter()
                    .map(|e| {
                        json!({
                            "kind": kind_name(e.kind),
                            "id": e.id,
                            "pid": e.pid,
                            "generation": e.generation,
                            "restarts": e.restarts,
                            "last_tick": e.last_tick,
                            "alive": e.alive != 0,
                        })
                    })
                    .collect();
                let world = health.map(|h| {
                    json!({
                        "tick": h.tick,
                        "deadline_misses": h.deadline_misses,
                        "drops": drops_by_name(&h),
                    })
                });
                let refused: Vec<_> = refusals
                    .iter()
                    .map(|r| {
                        json!({
                            "sender": sender_name(r.header.robot_id),
                            "pid": r.pid,
                            "drops": refusals::by_name(&r.drops),
                        })
                    })
                    .collect();
                println!(
                    "{}",
                    json!({ "processes": procs, "world": world, "refused": refused })
                );
            } else {
                println!(
                    "{:<8} {:>3} {:>8} {:>4} {:>8} {:>10} {:>6}",
                    "kind", "id", "pid", "gen", "restarts", "last_tick", "alive"
                );
                for e in entries {
                    println!(
                        "{:<8} {:>3} {:>8} {:>4} {:>8} {:>10} {:>6}",
                        kind_name(e.kind),
                        e.id,
                        e.pid,
                        e.generation,
                        e.restarts,
                        e.last_tick,
                        if e.alive != 0 { "yes" } else { "no" }
                    );
                }
                match health {
                    Some(h) => {
                        let drops = drops_by_name(&h);
                        println!(
                            "world at tick {}: {} deadline misses; messages dropped: {}",
                            h.tick,
                            h.deadline_misses,
                            if drops.is_empty() {
                                "none".to_string()
                            } else {
                                drops
                                    .iter()
                                    .map(|(k, v)| format!("{k} {v}"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            }
                        );
                    }
                    None => println!("world: no health report (not ticking?)"),
                }
                for r in &refusals {
                    let drops = refusals::by_name(&r.drops);
                    println!(
                        "{} (pid {}) refused: {}",
                        sender_name(r.header.robot_id),
                        r.pid,
                        drops
                            .iter()
                            .map(|(k, v)| format!("{k} {v}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    );
                }
            }
        }
        Cmd::Kill { id } | Cmd::Restart { id } => {
            if reply.accepted == 0 {
                eprintln!(
                    "swarm-ctl: robot {id} is not running in swarm {:?}",
                    args.swarm.swarm_id
                );
                return Ok(EXIT_BAD_INPUT as u8);
            }
        }
        Cmd::Stop => {
            if reply.accepted == 0 {
                bail!("the launcher refused to stop");
            }
        }
        // Answered before any request was sent.
        Cmd::Cleanup | Cmd::List { .. } | Cmd::Echo { .. } | Cmd::Hz { .. } => {}
    }
    Ok(0)
}
