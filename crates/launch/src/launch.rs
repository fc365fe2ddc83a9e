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

use clap::Parser;
use hfc_runtime::cli::{EXIT_BAD_INPUT, EXIT_FAILURE, HuntArgs, SwarmArgs};
use hfc_runtime::launch::supervisor::{
    BridgeEndpoints, LaunchError, LaunchOptions, LaunchOutcome, LaunchRole, Supervisor,
    TrainOptions, default_run_dir, remove_stale_run_dirs, stderr_is_terminal,
};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The launcher's flags (`swarm-launch`, `swarm launch`).
#[derive(Parser)]
#[command(
    name = "swarm-launch",
    version,
    about = "Start and supervise a whole hunt: a world process and one process per robot"
)]
pub struct LaunchArgs {
    #[command(flatten)]
    swarm: SwarmArgs,
    #[command(flatten)]
    hunt: HuntArgs,
    /// Print exactly one JSON object (the `swarm sim` keys plus restarts, dropped_stale,
    /// deadline_misses) instead of the readable summary.
    #[arg(long)]
    json: bool,
    /// Pace the lock-step to this many ticks per second (default: as fast as possible).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Directory for the run's config, snapshot and result files (default: a fresh temp dir,
    /// removed at the end).
    #[arg(long, value_name = "DIR")]
    run_dir: Option<PathBuf>,
    /// Never show the live status line (it is shown only when stderr is a terminal).
    #[arg(long)]
    quiet: bool,
    /// Record the hunt to this MCAP file (the world process writes it; a restarted world
    /// continues it). Open it with `swarm replay`, `swarm plot` or Foxglove.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Show the live view (map, robots by role, process table; keys k/r kill or restart the
    /// selected robot, p pauses, q or Ctrl-C stops the hunt) on this terminal while the hunt
    /// runs; the processes' messages go to `children.log` in the run directory meanwhile.
    #[arg(long)]
    view: bool,
    /// Serve the hunt live to Foxglove over its WebSocket protocol (subprotocol
    /// `foxglove.sdk.v1`) on HOST:PORT, default 127.0.0.1:8765: a recording's channels and
    /// schemas (`/scene`, the per-tick channels), so `docs/foxglove-layout.json` shows both.
    /// Costs the hunt nothing while no client is subscribed.
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1,
          default_missing_value = super::foxglove::DEFAULT_ADDRESS)]
    foxglove: Option<String>,
    /// Also run `swarm-trainer`: robots publish their transitions, the trainer learns online
    /// from the joint transitions and sends versioned actor weights that robots swap in
    /// between iterations. Needs planner = "maddpg".
    #[arg(long)]
    train: bool,
    /// The trainer's checkpoint directory (default: `trainer/` in the run directory). It is
    /// kept: a later launch with the same directory resumes from its newest checkpoint.
    #[arg(long, value_name = "DIR", requires = "train")]
    train_dir: Option<PathBuf>,
    /// Updates between two weights publications of the trainer.
    #[arg(long, value_name = "N", default_value_t = 20, requires = "train",
          value_parser = clap::value_parser!(u64).range(1..))]
    publish_every: u64,
    /// Updates between two trainer checkpoints (one is also written when it stops).
    #[arg(long, value_name = "N", default_value_t = 200, requires = "train",
          value_parser = clap::value_parser!(u64).range(1..))]
    checkpoint_every: u64,
    /// Updates between two snapshots of every agent's actor as a policy file in the trainer
    /// directory's `actors/` (`swarm eval planner --policy FILE` scores them); 0 = none.
    #[arg(long, value_name = "N", default_value_t = 1000, requires = "train")]
    actors_every: u64,
    /// Run only part of the swarm here and join the rest over Zenoh: `world` (the world and a
    /// bridge) or `robots` (the robots of --robot-ids and a bridge).
    #[arg(long, value_enum)]
    role: Option<Role>,
    /// With --role: the robot ids to run here, e.g. `0-1`, `2,3` or `0-1,5` (required with
    /// --role robots; with --role world, default none).
    #[arg(long, value_name = "IDS")]
    robot_ids: Option<String>,
    /// With --role: a Zenoh endpoint this host's bridge listens on, e.g. tcp/10.0.0.1:7447
    /// (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_listen: Vec<String>,
    /// With --role: a Zenoh endpoint (another host's bridge, or a router) to connect to
    /// (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_connect: Vec<String>,
    /// Robot ids not to start, e.g. `3` or `2-3`: the world waits for robots started by
    /// someone else on this host to take them (a robot in Python, `examples/python/robot.py`).
    /// Any process of this host may take such a slot; the first to speak owns it.
    #[arg(long, value_name = "IDS")]
    external: Option<String>,
    /// How long the world waits for a robot that never spoke, ms (default 30000), counted
    /// from the last robot that joined: the time an --external robot has to join.
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    join_timeout_ms: Option<u64>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Role {
    World,
    Robots,
}

/// `0-1,5` as the sorted, distinct ids 0, 1, 5 (each below `hunters`).
fn parse_robot_ids(text: &str, hunters: usize) -> Result<Vec<usize>, String> {
    parse_ids("--robot-ids", text, hunters)
}

/// `0-1,5` given to `flag` as the sorted, distinct ids 0, 1, 5 (each below `hunters`).
fn parse_ids(flag: &str, text: &str, hunters: usize) -> Result<Vec<usize>, String> {
    let mut ids = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let bad = || format!("{flag}: {part:?} is not an id or a range a-b");
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?),
            None => {
                let a: usize = part.parse().map_err(|_| bad())?;
                (a, a)
            }
        };
        if a > b {
            return Err(bad());
        }
        if b >= hunters {
            return Err(format!(
                "{flag}: robot {b} is outside the swarm of {hunters} hunters"
            ));
        }
        ids.extend(a..=b);
    }
    ids.sort_unstable();
    ids.dedup();
    Ok(ids)
}

/// The robot slots of `--external`, or why they do not fit (with `--role` every slot this
/// host does not run is already someone else's; `--train` needs every robot's transitions).
fn external_of(args: &LaunchArgs, hunters: usize) -> Result<Vec<usize>, String> {
    let Some(text) = args.external.as_deref() else {
        return Ok(Vec::new());
    };
    if args.role.is_some() {
        return Err("--external: with --role, the robots not in --robot-ids are external".into());
    }
    if args.train {
        return Err(
            "--external: --train needs the transitions of robots this launcher runs".into(),
        );
    }
    parse_ids("--external", text, hunters)
}

/// The launch role from the flags, or why they do not fit together.
fn role_of(args: &LaunchArgs, hunters: usize, has_bridge: bool) -> Result<LaunchRole, String> {
    let bridge = BridgeEndpoints {
        listen: args.zenoh_listen.clone(),
        connect: args.zenoh_connect.clone(),
    };
    let has_endpoints = !(bridge.listen.is_empty() && bridge.connect.is_empty());
    match args.role {
        None => {
            if has_endpoints || args.robot_ids.is_some() {
                return Err("--robot-ids, --zenoh-listen and --zenoh-connect need --role".into());
            }
            Ok(LaunchRole::All)
        }
        Some(_) if !has_bridge => Err(format!("--role: {}", super::NO_BRIDGE)),
        Some(_) if !has_endpoints => {
            Err("--role needs at least one --zenoh-listen or --zenoh-connect endpoint".into())
        }
        Some(Role::World) => Ok(LaunchRole::World {
            ids: match args.robot_ids.as_deref() {
                Some(text) => parse_robot_ids(text, hunters)?,
                None => Vec::new(),
            },
            bridge,
        }),
        Some(Role::Robots) => {
            let text = args
                .robot_ids
                .as_deref()
                .ok_or("--role robots needs --robot-ids")?;
            if args.record.is_some() {
                return Err("--record goes with the world's host".into());
            }
            if args.foxglove.is_some() {
                return Err("--foxglove goes with the world's host".into());
            }
            Ok(LaunchRole::Robots {
                ids: parse_robot_ids(text, hunters)?,
                bridge,
            })
        }
    }
}

/// The launcher's entry point (`swarm-launch`, and `swarm launch`).
pub fn main() -> ExitCode {
    run(LaunchArgs::parse(), None)
}

/// Runs a launch with these flags to its end; the exit code is the launcher's. `bridge` is the
/// bridge role's entry point where this executable has one (`--role` needs it: the bridge
/// child is this executable again).
pub fn run(args: LaunchArgs, bridge: Option<super::RoleMain>) -> ExitCode {
    super::set_process_name("swarm-launch");
    let _log = args.swarm.init_logs("launcher", 0);
    let cfg = match args.hunt.load_config() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("swarm-launch: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    if args.train && cfg.planner != hfc_core::config::PlannerKind::Maddpg {
        eprintln!("swarm-launch: --train needs planner = \"maddpg\"");
        return ExitCode::from(EXIT_BAD_INPUT as u8);
    }
    if let Some(r) = args.rate
        && !(r.is_finite() && r > 0.0)
    {
        eprintln!("swarm-launch: --rate must be a positive number of ticks per second");
        return ExitCode::from(EXIT_BAD_INPUT as u8);
    }
    let role = match role_of(&args, cfg.hunters, bridge.is_some()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("swarm-launch: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let external = match external_of(&args, cfg.hunters) {
        Ok(ids) => ids,
        Err(e) => {
            eprintln!("swarm-launch: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    let scope = match args.swarm.scope() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("swarm-launch: {e}");
            return ExitCode::from(EXIT_BAD_INPUT as u8);
        }
    };
    // The host's limits (open files, /dev/shm, the services' maxima) before any process
    // starts: a swarm too large for this host ends here, naming the limit.
    if let Err(e) =
        hfc_runtime::launch::host_limits::check_host(cfg.hunters, cfg.world.obstacle_count)
    {
        eprintln!("swarm-launch: {e}");
        return ExitCode::from(hfc_core::failure::Failure::exit_code(&e) as u8);
    }
    // The world of this config and seed, built once here: one that cannot be built (no
    // random map keeps the free space connected) ends the launch before any process starts,
    // instead of a world process that exits and robots that wait for its map.
    if let Err(e) = hfc_core::world::World::new(&cfg, args.hunt.seed) {
        let e = hfc_core::sim::SimError::World(e);
        eprintln!("swarm-launch: {e}");
        return ExitCode::from(hfc_core::failure::Failure::exit_code(&e) as u8);
    }
    // Bound before any process starts: a port in use ends the launch here.
    let live = match &args.foxglove {
        Some(addr) => match super::foxglove::LiveServer::start(addr, &cfg, args.hunt.seed) {
            Ok(l) => {
                eprintln!("swarm-launch: Foxglove live on ws://{}", l.address());
                Some(l)
            }
            Err(e) => {
                eprintln!("swarm-launch: {e}");
                let code = if e.is_bad_input() {
                    EXIT_BAD_INPUT
                } else {
                    EXIT_FAILURE
                };
                return ExitCode::from(code as u8);
            }
        },
        None => None,
    };
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
            eprintln!("swarm-launch: cannot install the Ctrl-C handler: {e}");
            return ExitCode::from(EXIT_FAILURE as u8);
        }
    }
    if args.view && !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        eprintln!("swarm-launch: --view needs a terminal on stdout");
        return ExitCode::from(EXIT_BAD_INPUT as u8);
    }
    let temp_run_dir = args.run_dir.is_none();
    if temp_run_dir {
        // Those a SIGKILLed launcher of this swarm id left behind (it could not remove them).
        remove_stale_run_dirs(&std::env::temp_dir(), &args.swarm.swarm_id);
    }
    let run_dir = args
        .run_dir
        .clone()
        .unwrap_or_else(|| default_run_dir(&args.swarm.swarm_id));
    let train = args.train.then(|| TrainOptions {
        dir: args.train_dir.as_ref().map_or_else(
            || run_dir.join("trainer"),
            |d| std::path::absolute(d).unwrap_or(d.clone()),
        ),
        publish_every: args.publish_every,
        checkpoint_every: args.checkpoint_every,
        actors_every: args.actors_every,
    });
    let opts = LaunchOptions {
        scope,
        cfg,
        seed: args.hunt.seed,
        wait: args.swarm.wait,
        run_dir: run_dir.clone(),
        exe: super::self_exe(),
        rate_hz: args.rate,
        status_line: !args.quiet && !args.json && !args.view && stderr_is_terminal(),
        // The world runs in the launcher's working directory, but say where exactly.
        record: args
            .record
            .as_ref()
            .map(|p| std::path::absolute(p).unwrap_or(p.clone())),
        child_stderr: args.view.then(|| run_dir.join("children.log")),
        train,
        role: role.clone(),
        external,
        join_timeout_ms: args.join_timeout_ms,
    };
    let view_scope = opts.scope.clone();
    let live_scope = opts.scope.clone();
    let outcome = Supervisor::new(opts).and_then(|s| {
        let live = live.as_ref();
        if !args.view {
            return super::foxglove::while_serving(live, &live_scope, || s.run(interrupt));
        }
        // The view draws from a thread; quitting it stops the hunt like Ctrl-C, and the end
        // of the hunt closes it (restoring the terminal) before the summary is printed.
        let done = Arc::new(AtomicBool::new(false));
        let view = {
            let (done, interrupt) = (done.clone(), interrupt.clone());
            std::thread::spawn(move || {
                let r = hfc_runtime::view::run_embedded(&view_scope, 10, &done);
                if !matches!(r, Ok(hfc_runtime::view::ViewExit::Done)) {
                    interrupt.store(true, Ordering::SeqCst);
                }
                r
            })
        };
        let outcome = super::foxglove::while_serving(live, &live_scope, || s.run(interrupt));
        done.store(true, Ordering::SeqCst);
        match view.join() {
            Ok(Err(e)) => eprintln!("swarm-launch: live view: {e}"),
            Err(_) => eprintln!("swarm-launch: the live view panicked"),
            Ok(Ok(_)) => {}
        }
        outcome
    });
    if let Some(l) = live {
        l.stop();
    }
    if temp_run_dir {
        let _ = std::fs::remove_dir_all(&run_dir);
    }
    match outcome {
        Ok(o) => {
            if let LaunchRole::Robots { ids, .. } = &role {
                report_robots(&o, ids, args.json);
            } else {
                report(&o, args.json);
            }
            if o.interrupted {
                ExitCode::from(130)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("swarm-launch: {e}");
            let code = match e {
                LaunchError::AlreadyRunning { .. }
                | LaunchError::Ipc(_)
                | LaunchError::RobotRefused { .. }
                | LaunchError::WorldRefused => EXIT_BAD_INPUT,
                _ => EXIT_FAILURE,
            };
            ExitCode::from(code as u8)
        }
    }
}

fn report(o: &LaunchOutcome, as_json: bool) {
    let Some(r) = &o.result else {
        eprintln!("swarm-launch: the world wrote no result");
        return;
    };
    if as_json {
        // The summary is printed exactly as `swarm sim --json` prints it (same float text),
        // followed by the swarm's own keys.
        let mut extras = json!({
            "restarts": o.restarts,
            "world_restarts": o.world_restarts,
            "dropped_stale": r.dropped_stale,
            "deadline_misses": r.deadline_misses,
            "drops": r.drops,
            "given_up": o.given_up,
            "finished": r.finished,
            "ticks_per_s": r.ticks_per_s,
            "tick_latency_us": r.tick_latency_us,
            "recovery_ms": o.recovery_ms,
            "sequence_gaps": r.sequence_gaps,
            "early_exits": o.early_exits,
        });
        if let Some(restarts) = o.trainer_restarts {
            extras["trainer_restarts"] = json!(restarts);
            extras["trainer"] = json!(o.trainer);
        }
        match (
            serde_json::to_string(&r.summary),
            serde_json::to_string(&extras),
        ) {
            (Ok(a), Ok(b)) if a.ends_with('}') && b.starts_with('{') => {
                println!("{},{}", &a[..a.len() - 1], &b[1..]);
            }
            _ => eprintln!("swarm-launch: cannot encode the summary"),
        }
        return;
    }
    let s = &r.summary;
    println!(
        "swarm hunt seed {} · {} hunters · scenario {} · strategy {} · planner {}",
        s.seed, s.hunters, s.scenario, s.strategy, s.planner
    );
    match (s.capture_iteration, s.capture_position) {
        (Some(i), Some(p)) => println!("captured at iteration {i} at ({:.4}, {:.4})", p[0], p[1]),
        _ if r.finished => println!("not captured within {} iterations", s.iterations),
        _ => println!("stopped at iteration {} (hunt not finished)", s.iterations),
    }
    println!(
        "collisions: {} obstacle, {} robot · ticks {} · {:.0} ticks/s · tick round trip p50 {:.1} µs p99 {:.1} µs",
        s.collisions.obstacle,
        s.collisions.robot,
        s.ticks,
        r.ticks_per_s,
        r.tick_latency_us.p50,
        r.tick_latency_us.p99
    );
    println!(
        "restarts per robot {:?} · world restarts {} · stale messages dropped {} · deadline misses {}",
        o.restarts, o.world_restarts, r.dropped_stale, r.deadline_misses
    );
    if o.early_exits.iter().any(|&n| n > 0) {
        println!(
            "exited while the hunt went on (restarted like a crash), per robot {:?}",
            o.early_exits
        );
    }
    if !o.given_up.is_empty() {
        println!(
            "given up (restart intensity exceeded): robots {:?}",
            o.given_up
        );
    }
    if let Some(restarts) = o.trainer_restarts {
        match &o.trainer {
            Some(t) => println!(
                "trainer: {} joint transitions ({} dropped incomplete) · {} updates · {:.0} joints/s · {:.1} updates/s · weights version {} · robots run {:?} · restarts {restarts}",
                t.joints_this_run,
                t.join.dropped_incomplete,
                t.updates_this_run,
                t.joints_per_s,
                t.updates_per_s,
                t.weights_version,
                t.robot_versions
            ),
            None => println!("trainer: wrote no status · restarts {restarts}"),
        }
    }
    println!("trajectory hash: {}", s.trajectory_hash);
}

/// The robots' host has no hunt result (the world's host prints it): say how its robots ended.
fn report_robots(o: &LaunchOutcome, ids: &[usize], as_json: bool) {
    let restarts: Vec<u32> = ids
        .iter()
        .map(|i| o.restarts.get(*i).copied().unwrap_or(0))
        .collect();
    let given_up: Vec<usize> = o
        .given_up
        .iter()
        .copied()
        .filter(|i| ids.contains(i))
        .collect();
    if as_json {
        println!(
            "{}",
            json!({"robot_ids": ids, "restarts": restarts, "given_up": given_up, "recovery_ms": o.recovery_ms})
        );
        return;
    }
    println!("robots {ids:?}: hunt over · restarts {restarts:?} · given up {given_up:?}");
}
