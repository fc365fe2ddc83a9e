//! A robot process: receives the map once and every world tick, runs its own [`Robot`]
//! (strategy and planner) on each tick it is registered for, and publishes its state.
//!
//! A robot knows what a real robot would: its own pose and sensed fitness and its peers'
//! published states (all carried by the world tick), never the target — except the
//! `greedy-oracle` reference, which subscribes to the explicitly named oracle service.
//! A (re)started robot takes its pose from the world tick and announces its generation; until
//! the world has registered that generation it acts on nothing.

use super::convert::{map_from_shm, tick_from_shm};
use super::fault::Faults;
use super::{SwarmError, Termination};
use crate::config::{Config, StrategyKind};
use crate::ipc::{Flow, SwarmNode, SwarmScope, WaitStrategy, monotonic_ns};
use crate::robot::Robot;
use crate::world::OracleTarget;
use crate::world::map::Map;
use shm_layout::robot_to_world::flags;
use shm_layout::{Header, Service};
use std::time::{Duration, Instant};

/// How to run a robot process.
#[derive(Debug, Clone)]
pub struct RobotOptions {
    pub scope: SwarmScope,
    pub cfg: Config,
    pub seed: u64,
    pub id: usize,
    pub generation: u32,
    pub wait: WaitStrategy,
    /// How long to wait for the world's map before giving up, ms.
    pub map_timeout_ms: u64,
}

/// How a robot process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotExit {
    /// The world said the hunt is over.
    HuntOver,
    /// SIGINT / SIGTERM.
    Terminated,
}

/// Refuse to start when a live process already drives this slot.
fn check_not_running(scope: &SwarmScope, id: usize) -> Result<(), SwarmError> {
    let name = format!("robot-{id}");
    let me = std::process::id() as i32;
    for n in scope.list_nodes()? {
        if n.name == name
            && n.liveness == crate::ipc::NodeLiveness::Alive
            && let Some(pid) = n.pid
            && pid != me
        {
            return Err(SwarmError::AlreadyRunning {
                id,
                swarm_id: scope.swarm_id().to_string(),
                pid,
            });
        }
    }
    Ok(())
}

/// Run robot `opts.id` until the hunt ends or a termination request.
pub fn run_robot(opts: &RobotOptions) -> Result<RobotExit, SwarmError> {
    match robot_loop(opts) {
        Err(SwarmError::Ipc(crate::ipc::IpcError::Interrupted { .. })) => Ok(RobotExit::Terminated),
        other => other,
    }
}

fn robot_loop(opts: &RobotOptions) -> Result<RobotExit, SwarmError> {
    let cfg = &opts.cfg;
    if opts.id >= cfg.hunters {
        return Err(SwarmError::BadRobotId {
            id: opts.id,
            hunters: cfg.hunters,
        });
    }
    check_not_running(&opts.scope, opts.id)?;
    let faults = Faults::for_robot(opts.id, opts.generation);
    let node = if faults.ignore_sigterm {
        // Fault fixture: a robot that ignores SIGTERM (the launcher must SIGKILL it).
        // SAFETY: setting a signal disposition to SIG_IGN.
        unsafe {
            libc::signal(libc::SIGTERM, libc::SIG_IGN);
        }
        SwarmNode::create_with_signal_handling(
            &opts.scope,
            &format!("robot-{}", opts.id),
            crate::ipc::SignalHandlingMode::Disabled,
        )?
    } else {
        SwarmNode::create(&opts.scope, &format!("robot-{}", opts.id))?
    };
    let ticks = node.subscriber::<shm_layout::WorldTick>(Service::WorldTick)?;
    let map_sub =
        node.slice_subscriber::<shm_layout::Obstacle, shm_layout::MapInfo>(Service::Map)?;
    let state_pub = node.publisher::<shm_layout::RobotState>(Service::RobotState)?;
    let oracle_sub = if cfg.strategy == StrategyKind::GreedyOracle {
        Some(node.subscriber::<shm_layout::OracleTarget>(Service::OracleTarget)?)
    } else {
        None
    };

    let term = Termination::new(&node);
    let map = wait_for_map(opts, &term, &map_sub)?;
    let Some(map) = map else {
        return Ok(RobotExit::Terminated);
    };
    let mut robot = Robot::new(cfg, opts.seed, opts.id, opts.generation);
    let pid = std::process::id();
    let mut seq = 0u64;
    let mut last_answered: Option<(u32, u64)> = None;
    let mut oracle: Option<shm_layout::OracleTarget> = None;
    let mut acted: u64 = 0;
    let mut first_seq: u64 = 0;
    loop {
        if term.requested() {
            return Ok(RobotExit::Terminated);
        }
        let Some(t) =
            ticks.receive_latest_until(Instant::now() + Duration::from_millis(100), opts.wait)?
        else {
            continue;
        };
        if t.done != 0 {
            return Ok(RobotExit::HuntOver);
        }
        // A restarted world replays ticks under a new generation: answer those again.
        let key = (t.header.generation, t.tick);
        if last_answered == Some(key) {
            continue;
        }
        let tick = tick_from_shm(&t);
        let Some(slot) = tick.slots.get(opts.id).copied() else {
            continue;
        };
        seq += 1;
        if first_seq == 0 {
            first_seq = seq;
        }
        let mut state = shm_layout::RobotState {
            header: Header::new(opts.id as u32, opts.generation, seq, monotonic_ns()),
            tick: t.tick,
            iteration: t.iteration,
            role: shm_layout::robot_to_world::role::NONE,
            pose: slot.pose.to_array(),
            fitness: slot.fitness,
            pid,
            ..Default::default()
        };
        if slot.generation != opts.generation || !slot.alive {
            // Not (yet) registered: announce this incarnation, act on nothing.
            state.flags = flags::ANNOUNCE;
            state_pub.send(&state)?;
            last_answered = Some(key);
            continue;
        }
        let oracle_target = match &oracle_sub {
            Some(sub) => {
                let found = wait_for_oracle(&term, sub, &mut oracle, t.tick, opts.wait)?;
                if !found {
                    continue;
                }
                oracle.map(|o| OracleTarget::for_reference_strategy(o.position.into()))
            }
            None => None,
        };
        let cmd = robot.act(&tick, &map, oracle_target);
        acted += 1;
        if faults.crash_after.is_some_and(|n| acted > n) {
            std::process::exit(1);
        }
        if faults.hang_after.is_some_and(|n| acted == n + 1) {
            // SAFETY: raise(3) on ourselves; SIGCONT resumes right here.
            unsafe {
                libc::raise(libc::SIGSTOP);
            }
        }
        state.role = cmd.role.code();
        state.velocity = cmd.velocity.to_array();
        if faults.nan_after.is_some_and(|n| acted > n) {
            state.velocity = [f32::NAN, 0.0];
        }
        if faults.replay_sequence && acted > 1 {
            state.header.sequence = first_seq;
        }
        if faults.old_generation && acted > 1 {
            state.header.generation = opts.generation.saturating_sub(1);
        }
        state.dp = cmd.dp.to_array();
        state.flags = flags::DP_VALID;
        state_pub.send(&state)?;
        last_answered = Some(key);
    }
}

fn wait_for_map(
    opts: &RobotOptions,
    term: &Termination<'_>,
    sub: &crate::ipc::SliceSubscriber<shm_layout::Obstacle, shm_layout::MapInfo>,
) -> Result<Option<Map>, SwarmError> {
    let give_up = Instant::now() + Duration::from_millis(opts.map_timeout_ms);
    while Instant::now() < give_up {
        if term.requested() {
            return Ok(None);
        }
        let until = (Instant::now() + Duration::from_millis(100)).min(give_up);
        if let Some((h, obs)) = sub.receive_latest_until(until, opts.wait)? {
            match map_from_shm(&h, &obs) {
                Some(map) => return Ok(Some(map)),
                None => {
                    return Err(SwarmError::Timeout(
                        "the world's map message holds an unknown or non-finite obstacle".into(),
                    ));
                }
            }
        }
    }
    Err(SwarmError::Timeout(format!(
        "no map from the world of swarm {:?} within {} ms",
        opts.scope.swarm_id(),
        opts.map_timeout_ms
    )))
}

/// Wait (briefly) until the oracle message of `tick` is at hand; false on termination.
fn wait_for_oracle(
    term: &Termination<'_>,
    sub: &crate::ipc::TopicSubscriber<shm_layout::OracleTarget>,
    latest: &mut Option<shm_layout::OracleTarget>,
    tick: u64,
    wait: WaitStrategy,
) -> Result<bool, SwarmError> {
    loop {
        if latest.is_some_and(|o| o.tick == tick) {
            return Ok(true);
        }
        if term.requested() {
            return Ok(false);
        }
        sub.receive_until(Instant::now() + Duration::from_millis(50), wait, |o| {
            *latest = Some(*o);
            if o.tick >= tick {
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
        if latest.is_some_and(|o| o.tick > tick) {
            return Ok(false);
        }
    }
}
