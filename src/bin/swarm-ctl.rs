//! `swarm-ctl --swarm-id ID status | kill K | restart K | stop | cleanup`: control a running
//! swarm from another terminal, through its launcher (`cleanup` works on a swarm that no longer
//! runs).
//!
//! Exit codes: 0 done, 2 bad input (bad swarm id, unknown robot), 1 no launcher answered.

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use hfc_swarm::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, SwarmArgs};
use hfc_swarm::ipc::{Flow, SwarmNode, WaitStrategy, monotonic_ns};
use serde_json::json;
use shm_layout::control::{
    PROCESS_LAUNCHER, PROCESS_RECORDER, PROCESS_ROBOT, PROCESS_TRAINER, PROCESS_WORLD,
    REQUEST_KILL, REQUEST_RESTART, REQUEST_STATUS, REQUEST_STOP, TARGET_ALL,
};
use shm_layout::header::SENDER_CONTROL;
use shm_layout::{ControlReply, ControlRequest, Header, Service, WorldHealth};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "swarm-ctl",
    version,
    about = "Control a running hfc-swarm through its launcher"
)]
struct Args {
    #[command(flatten)]
    swarm: SwarmArgs,
    /// How long to wait for the launcher's answer, ms.
    #[arg(long, default_value_t = 5000)]
    timeout_ms: u64,
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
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
}

fn kind_name(k: u8) -> &'static str {
    match k {
        PROCESS_WORLD => "world",
        PROCESS_ROBOT => "robot",
        PROCESS_TRAINER => "trainer",
        PROCESS_RECORDER => "recorder",
        PROCESS_LAUNCHER => "launcher",
        _ => "unknown",
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("swarm-ctl: {e:#}");
            ExitCode::from(EXIT_FAILURE as u8)
        }
    }
}

fn run(args: &Args) -> Result<u8> {
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-ctl: {e}");
            return Ok(EXIT_BAD_INPUT as u8);
        }
    };
    if let Cmd::Cleanup = args.command {
        let report = scope.remove_dead_nodes()?;
        let alive = scope
            .list_nodes()?
            .into_iter()
            .filter(|n| n.liveness == hfc_swarm::ipc::NodeLiveness::Alive)
            .count();
        if alive > 0 {
            eprintln!(
                "swarm-ctl: swarm {:?} still has {alive} live processes; removed {} dead ones",
                args.swarm.swarm_id, report.cleaned
            );
            return Ok(EXIT_BAD_INPUT as u8);
        }
        let released = scope.release_namespace()?;
        println!(
            "removed {} dead processes' resources{}",
            report.cleaned,
            if released {
                " and the swarm's node counter"
            } else {
                ""
            }
        );
        return Ok(0);
    }
    let node = SwarmNode::create(&scope, &format!("ctl-{}", std::process::id()))?;
    let replies = node.subscriber::<ControlReply>(Service::ControlReply)?;
    // The world's counters arrive through the health service's history meanwhile.
    let health = match args.command {
        Cmd::Status { .. } => Some(node.subscriber::<WorldHealth>(Service::WorldHealth)?),
        _ => None,
    };
    let requests = node.publisher::<ControlRequest>(Service::ControlRequest)?;
    let (kind, robot_id) = match args.command {
        Cmd::Status { .. } => (REQUEST_STATUS, TARGET_ALL),
        Cmd::Kill { id } => (REQUEST_KILL, id),
        Cmd::Restart { id } => (REQUEST_RESTART, id),
        Cmd::Stop | Cmd::Cleanup => (REQUEST_STOP, TARGET_ALL),
    };
    let seq = monotonic_ns() ^ ((std::process::id() as u64) << 40);
    let req = ControlRequest {
        header: Header::new(SENDER_CONTROL, 0, seq, monotonic_ns()),
        kind,
        _pad: [0; 3],
        robot_id,
    };
    let give_up = Instant::now() + Duration::from_millis(args.timeout_ms);
    let mut reply: Option<ControlReply> = None;
    while reply.is_none() && Instant::now() < give_up {
        // Resent until answered: the launcher acts on a sequence number once.
        requests.send(&req)?;
        let until = (Instant::now() + Duration::from_millis(200)).min(give_up);
        replies.receive_until(until, WaitStrategy::Block, |r| {
            if r.request_sequence == seq {
                reply = Some(*r);
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
    }
    let Some(reply) = reply else {
        // Nobody answered: when no process of the swarm is left, also remove the node counter
        // this call's own node made, so asking a stopped swarm leaves nothing behind.
        drop((replies, health, requests, node));
        let _ = scope.release_namespace();
        anyhow::bail!(
            "no swarm-launch of swarm {:?} answered within {} ms (is it running?)",
            args.swarm.swarm_id,
            args.timeout_ms
        );
    };
    let entries = &reply.entries[..(reply.entry_count as usize).min(reply.entries.len())];
    match args.command {
        Cmd::Status { json } => {
            let health = match &health {
                Some(sub) => newest_health(sub, Instant::now() + HEALTH_WAIT)?,
                None => None,
            };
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
                println!("{}", json!({ "processes": procs, "world": world }));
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
        Cmd::Stop | Cmd::Cleanup => {
            if reply.accepted == 0 {
                bail!("the launcher refused to stop");
            }
        }
    }
    Ok(0)
}

/// How long `status` waits for the world's health report after the launcher answered.
const HEALTH_WAIT: Duration = Duration::from_millis(1000);

/// The newest health report: one already there, else the first to arrive before `until`.
fn newest_health(
    sub: &hfc_swarm::ipc::TopicSubscriber<WorldHealth>,
    until: Instant,
) -> Result<Option<WorldHealth>> {
    let mut newest: Option<WorldHealth> = None;
    sub.drain(|h| {
        newest = Some(*h);
        Flow::Continue
    })?;
    if newest.is_none() {
        sub.receive_until(until, WaitStrategy::Block, |h| {
            newest = Some(*h);
            Flow::Stop
        })?;
    }
    Ok(newest)
}

/// Non-zero drop counters by reason name (`NonFinite`, `WrongId`, …).
fn drops_by_name(h: &WorldHealth) -> std::collections::BTreeMap<String, u64> {
    hfc_swarm::lockstep::DropReason::ALL
        .iter()
        .filter(|r| h.drops[r.index()] > 0)
        .map(|r| (format!("{r:?}"), h.drops[r.index()]))
        .collect()
}
