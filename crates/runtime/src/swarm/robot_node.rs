//! A robot process: receives the map once and every world tick, runs its own [`Robot`]
//! (strategy and planner) on each tick it is registered for, and publishes its state.
//!
//! A robot knows what a real robot would: its own pose and sensed fitness and its peers'
//! published states (all carried by the world tick), never the target — except the
//! `greedy-oracle` reference, which subscribes to the explicitly named oracle service.
//! A (re)started robot takes its pose from the world tick and announces its generation; until
//! the world has registered that generation it acts on nothing.
//!
//! With a trainer in the swarm (`train`), the robot also publishes one `Transition` per
//! tick it acted on (see `Experience`) and takes versioned actor weights from its weights
//! service: newer versions only, swapped in at the first tick of an iteration only
//! ([`WeightsGate`]), so an iteration is always driven by one policy. While it trains, its
//! actor's action also gets seeded exploration noise (`hfc_core::maddpg::exploration`: drawn
//! from the run's seed, the robot's slot and the tick, with `swarm train`'s decaying σ), so the
//! critic sees more than one action per state. Without a trainer none of this runs and the
//! robot is exactly the lock-step robot of `swarm sim`.

use super::convert::{map_from_shm, tick_from_shm, tick_from_shm_into, tick_view};
use super::fault::Faults;
use super::refusals::RefusalReport;
use super::{SwarmError, Termination};
use crate::ipc::{Flow, OsProcesses, SwarmNode, SwarmScope, TickClock, WaitStrategy, monotonic_ns};
use crate::trainer::weights::{WeightsGate, decode_actor};
use glam::Vec2;
use hfc_core::config::{Config, StrategyKind};
use hfc_core::lockstep::DropReason;
use hfc_core::maddpg::exploration::exploration_noise;
use hfc_core::robot::Robot;
use hfc_core::sender::SenderGate;
use hfc_core::tick_gate::{TickGate, TickShape};
use hfc_core::world::OracleTarget;
use hfc_core::world::map::Map;
use shm_layout::header::SENDER_WORLD;
use shm_layout::robot_to_world::flags;
use shm_layout::{Header, LAYOUT_VERSION, Service};
use std::collections::BTreeMap;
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
    /// A trainer is part of the swarm: publish transitions, take its weights.
    pub train: bool,
}

/// How a robot process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotExit {
    /// The world said the hunt is over.
    HuntOver,
    /// SIGINT / SIGTERM.
    Terminated,
}

/// Refuse to start when a live process already drives this slot (`survey`: the swarm's
/// nodes, listed by the same pass that cleaned its dead ones).
fn check_not_running(
    scope: &SwarmScope,
    survey: &crate::ipc::Survey,
    id: usize,
) -> Result<(), SwarmError> {
    let name = format!("robot-{id}");
    let me = std::process::id() as i32;
    for n in &survey.nodes {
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
    // One pass over the nodes for both the check and the cleanup: each pass parses every
    // node's details, which dominated a robot's start at N = 1,024.
    let survey = opts.scope.survey()?;
    check_not_running(&opts.scope, &survey, opts.id)?;
    let faults = Faults::for_robot(opts.id, opts.generation);
    let node = if faults.ignore_sigterm {
        // Fault fixture: a robot that ignores SIGTERM (the launcher must SIGKILL it).
        // SAFETY: setting a signal disposition to SIG_IGN.
        unsafe {
            libc::signal(libc::SIGTERM, libc::SIG_IGN);
        }
        SwarmNode::create_after_survey(
            &opts.scope,
            &format!("robot-{}", opts.id),
            crate::ipc::SignalHandlingMode::Disabled,
            &survey,
        )?
    } else {
        SwarmNode::create_after_survey(
            &opts.scope,
            &format!("robot-{}", opts.id),
            crate::ipc::SignalHandlingMode::HandleTerminationRequests,
            &survey,
        )?
    }
    .sized_for(cfg.hunters);
    let ticks =
        node.slice_subscriber::<shm_layout::RobotSlot, shm_layout::WorldTick>(Service::WorldTick)?;
    let map_sub =
        node.slice_subscriber::<shm_layout::Obstacle, shm_layout::MapInfo>(Service::Map)?;
    let state_pub = node.publisher::<shm_layout::RobotState>(Service::RobotState)?;
    let oracle_sub = if cfg.strategy == StrategyKind::GreedyOracle {
        Some(node.subscriber::<shm_layout::OracleTarget>(Service::OracleTarget)?)
    } else {
        None
    };

    let term = Termination::new(&node);
    // What the robot accepts from the world: only the world's process speaks, and only
    // messages a world could send (`hfc_core::tick_gate`).
    let procs = OsProcesses::of_this_process();
    let mut gate = TickGate::new(TickShape {
        layout_version: LAYOUT_VERSION,
        world_id: SENDER_WORLD,
        robots: cfg.hunters as u32,
        ticks_per_iteration: cfg.world.ticks_per_iteration,
        max_iterations: cfg.world.max_iterations,
    });
    let world_size = glam::Vec2::new(cfg.world.width, cfg.world.height);
    let mut refusals = RefusalReport::open(&node, opts.id as u32, opts.generation)?;
    let map = wait_for_map(opts, &term, &map_sub, &mut gate, &procs)?;
    let Some(map) = map else {
        return Ok(RobotExit::Terminated);
    };
    let mut robot = Robot::new(cfg, opts.seed, opts.id, opts.generation);
    let mut learning = if opts.train {
        Some(Experience::new(&node, opts, &robot)?)
    } else {
        None
    };
    let pid = std::process::id();
    // The robots and the world share the host's cores (`WaitStrategy::Auto`).
    let wait = opts.wait.resolve(cfg.hunters + 1);
    let mut seq = 0u64;
    let mut last_answered: Option<(u32, u64)> = None;
    let mut oracle: Option<shm_layout::OracleTarget> = None;
    let mut acted: u64 = 0;
    let mut first_seq: u64 = 0;
    // The world's tick clock (`ipc::clock`), used while the ticks come from the process that
    // ticks it: one futex broadcast wakes this robot, and its answer counts toward the one
    // wake-up of the world. Through a bridge, or without a clock file, the robot waits on
    // iceoryx2's listener as before.
    let mut clock = TickClock::open(&opts.scope);
    let mut clock_tries = 0u32;
    let mut tick_sender: Option<u32> = None;
    let mut counting = false;
    // The tick's slots as received and as the library's type, reused every tick.
    let mut slots: Vec<shm_layout::RobotSlot> = Vec::with_capacity(cfg.hunters);
    let mut tick = tick_from_shm(&shm_layout::WorldTick::default(), &[]);
    loop {
        if term.requested() {
            return Ok(RobotExit::Terminated);
        }
        if clock.is_none() && tick_sender.is_some() && clock_tries < CLOCK_TRIES {
            clock_tries += 1;
            clock = TickClock::open(&opts.scope);
        }
        let on_clock = clock
            .as_ref()
            .filter(|c| tick_sender.is_some_and(|p| p == c.world_pid()));
        if let Some(c) = on_clock
            && !counting
        {
            c.count_for(opts.id, pid);
            counting = true;
        }
        let until = Instant::now() + Duration::from_millis(100);
        let Some(t) = ticks.receive_latest_admitted_into_on(
            until,
            wait,
            on_clock.map(TickClock::tick),
            &mut slots,
            |t, slots, from| {
                let admitted = gate
                    .admit(&tick_view(t, slots, from.pid, world_size), &procs)
                    .is_ok();
                if admitted {
                    tick_sender = from.pid;
                }
                admitted
            },
        )?
        else {
            continue;
        };
        if refusals.is_due() {
            let mut all = gate.drops().clone();
            if let Some(l) = &learning {
                for (reason, n) in &l.refused {
                    *all.entry(*reason).or_insert(0) += n;
                }
            }
            refusals.update(&all, false)?;
        }
        // Only a tick that passed every check of the gate ends the robot.
        if t.done != 0 {
            return Ok(RobotExit::HuntOver);
        }
        // A restarted world replays ticks under a new generation: answer those again.
        let key = (t.header.generation, t.tick);
        if last_answered == Some(key) {
            continue;
        }
        tick_from_shm_into(&t, &slots, &mut tick);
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
            if let Some(c) = on_clock {
                c.answered();
            }
            last_answered = Some(key);
            if let Some(l) = &mut learning {
                l.pending = None;
            }
            continue;
        }
        let oracle_target = match &oracle_sub {
            Some(sub) => {
                let found =
                    wait_for_oracle(&term, sub, &mut oracle, t.tick, wait, &mut gate, &procs)?;
                if !found {
                    continue;
                }
                oracle.map(|o| OracleTarget::for_reference_strategy(o.position.into()))
            }
            None => None,
        };
        if let Some(l) = &mut learning {
            l.before_act(&mut robot, t.tick, t.tick_in_iteration == 0, &procs)?;
        }
        let cmd = robot.act(&tick, &map, oracle_target);
        if let Some(l) = &mut learning {
            l.after_act(&robot, &t, slot.pose, cmd.dp, cmd.velocity)?;
        }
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
        if let Some(c) = on_clock {
            c.answered();
        }
        last_answered = Some(key);
    }
}

/// How many more times a robot that found no tick clock looks for it (once per tick it
/// receives): a world that could not create one is not asked about every tick.
const CLOCK_TRIES: u32 = 16;

/// The robot's half of online training: its transitions out, its weights in.
struct Experience {
    id: usize,
    generation: u32,
    /// The run's seed, for the exploration noise.
    seed: u64,
    cfg: Config,
    transitions: crate::ipc::TopicPublisher<shm_layout::Transition>,
    weights: crate::ipc::SliceSubscriber<f32, shm_layout::PolicyWeights>,
    gate: WeightsGate,
    /// Only the trainer's process speaks for the trainer.
    trainer: SenderGate,
    /// Weights messages refused, by reason.
    refused: BTreeMap<DropReason, u64>,
    sizes: Option<Vec<usize>>,
    seq: u64,
    /// What the robot did at its previous acted tick, waiting for the next observation.
    pending: Option<Step>,
    /// Iteration of `arrived`.
    iteration: u32,
    /// Whether the robot came within `arrive_radius` of Dp in this iteration.
    arrived: bool,
    weights_errors: u64,
}

/// One acted tick: observation, action and what the reward needs.
struct Step {
    tick: u64,
    iteration: u32,
    obs: Vec<f32>,
    action: [f32; 2],
    pose: glam::Vec2,
    dp: glam::Vec2,
    velocity: glam::Vec2,
    version: u64,
}

impl Experience {
    fn new(node: &SwarmNode, opts: &RobotOptions, robot: &Robot) -> Result<Self, SwarmError> {
        let service = Service::PolicyWeights {
            robot_id: opts.id as u32,
        };
        Ok(Self {
            id: opts.id,
            generation: opts.generation,
            seed: opts.seed,
            cfg: opts.cfg.clone(),
            transitions: node.publisher(Service::Transition)?,
            weights: node.slice_subscriber(service)?,
            gate: WeightsGate::new(),
            trainer: SenderGate::new(),
            refused: BTreeMap::new(),
            sizes: robot.planner().actor_sizes(),
            seq: 0,
            pending: None,
            iteration: u32::MAX,
            arrived: false,
            weights_errors: 0,
        })
    }

    /// Takes in weights the trainer sent; swaps the newest in at an iteration's first tick;
    /// sets this tick's exploration noise.
    fn before_act(
        &mut self,
        robot: &mut Robot,
        tick: u64,
        iteration_start: bool,
        procs: &OsProcesses,
    ) -> Result<(), SwarmError> {
        let Some(sizes) = &self.sizes else {
            return Ok(());
        };
        let sigma = self.cfg.train.noise(tick);
        robot.planner_mut().set_exploration(exploration_noise(
            self.seed,
            self.id as u32,
            tick,
            sigma,
        ));
        let (gate, errors, id) = (&mut self.gate, &mut self.weights_errors, self.id);
        let (trainer, refused) = (&mut self.trainer, &mut self.refused);
        self.weights.drain_from(|h, flat, from| {
            // The trainer's header names the robot the weights are for.
            let check = if let Err(r) = trainer.would_admit(from.pid, procs) {
                Err(DropReason::from(r))
            } else if h.header.layout_version != LAYOUT_VERSION {
                Err(DropReason::WrongLayout)
            } else if h.header.robot_id as usize != id {
                Err(DropReason::WrongId)
            } else {
                Ok(())
            };
            if let Err(reason) = check {
                *refused.entry(reason).or_insert(0) += 1;
                return Flow::Continue;
            }
            if gate.wants(h.version) {
                match decode_actor(sizes, h.network_layout, flat) {
                    Ok(actor) => {
                        let _ = trainer.admit(from.pid, procs);
                        gate.offer(h.version, actor)
                    }
                    Err(e) => {
                        *refused.entry(DropReason::BadField).or_insert(0) += 1;
                        *errors += 1;
                        if *errors == 1 {
                            eprintln!(
                                "swarm-robot {id}: weights version {} refused: {e}",
                                h.version
                            );
                        }
                    }
                }
            }
            Flow::Continue
        })?;
        if let Some((_, actor)) = self.gate.take(iteration_start) {
            robot.planner_mut().swap_actor(actor);
        }
        Ok(())
    }

    /// Completes the previous tick's transition with this tick's observation and publishes
    /// it, then keeps this tick's step. A transition is published only within one iteration
    /// (the next observation must be toward the same Dp) and for consecutive ticks.
    fn after_act(
        &mut self,
        robot: &Robot,
        t: &shm_layout::WorldTick,
        pose: glam::Vec2,
        dp: glam::Vec2,
        velocity: glam::Vec2,
    ) -> Result<(), SwarmError> {
        let Some(exp) = robot.planner().experience() else {
            self.pending = None;
            return Ok(());
        };
        if t.iteration != self.iteration {
            self.iteration = t.iteration;
            self.arrived = false;
        }
        if let Some(prev) = self.pending.take()
            && prev.tick + 1 == t.tick
            && prev.iteration == t.iteration
            && exp.obs.len() <= shm_layout::OBS_MAX
        {
            let reward = self.reward(&prev, pose);
            self.seq += 1;
            let header = Header::new(self.id as u32, self.generation, self.seq, monotonic_ns());
            let version = u32::try_from(prev.version).unwrap_or(u32::MAX);
            self.transitions.send_with(|m| {
                m.header = header;
                m.tick = prev.tick;
                m.iteration = prev.iteration;
                m.obs_len = exp.obs.len() as u16;
                m.done = 0;
                m.obs[..prev.obs.len()].copy_from_slice(&prev.obs);
                m.next_obs[..exp.obs.len()].copy_from_slice(exp.obs);
                m.action = prev.action;
                m.reward = reward;
                m.policy_version = version;
            })?;
        }
        self.pending = Some(Step {
            tick: t.tick,
            iteration: t.iteration,
            obs: exp.obs.to_vec(),
            action: exp.action,
            pose,
            dp,
            velocity,
            version: self.gate.running(),
        });
        Ok(())
    }

    /// The planning task's reward (`maddpg::task`, as `swarm train` scores it) for the move
    /// from `prev` to `pose`: progress toward Dp, a contact when the world stopped the move
    /// short of the command, the time penalty until arrival and the arrival bonus.
    fn reward(&mut self, prev: &Step, pose: glam::Vec2) -> f32 {
        let r = &self.cfg.train.reward;
        let w = &self.cfg.world;
        let step = (prev.velocity * w.tick_dt).clamp_length_max(w.max_speed * w.tick_dt);
        let contact = (pose - (prev.pose + step)).length() > 1e-4;
        let d0 = (prev.pose - prev.dp).length();
        let d1 = (pose - prev.dp).length();
        let mut reward = r.progress * (d0 - d1);
        if contact {
            reward -= r.contact;
        }
        if !self.arrived {
            reward -= r.time;
            if d1 <= r.arrive_radius {
                reward += r.arrival;
                self.arrived = true;
            }
        }
        reward
    }
}

/// The world's map: the newest map message from the world's process that is a map of this
/// swarm's world (its size, finite obstacles of known kinds). Anything else is dropped and
/// counted, never a reason to exit.
fn wait_for_map(
    opts: &RobotOptions,
    term: &Termination<'_>,
    sub: &crate::ipc::SliceSubscriber<shm_layout::Obstacle, shm_layout::MapInfo>,
    gate: &mut TickGate,
    procs: &OsProcesses,
) -> Result<Option<Map>, SwarmError> {
    let w = &opts.cfg.world;
    let give_up = Instant::now() + Duration::from_millis(opts.map_timeout_ms);
    let mut mismatch = None;
    while Instant::now() < give_up {
        if term.requested() {
            return Ok(None);
        }
        let until = (Instant::now() + Duration::from_millis(100)).min(give_up);
        let found = sub.receive_latest_admitted_until(until, opts.wait, |h, obs, from| {
            let from_world = h.header.layout_version == LAYOUT_VERSION
                && h.header.robot_id == SENDER_WORLD
                && gate.admit_sender(from.pid, procs).is_ok();
            if !from_world {
                return false;
            }
            // The world's own map: a hunt other than ours is a reason to stop, not noise.
            if let Some(e) = hunt_mismatch(opts, h) {
                mismatch = Some(e);
                return false;
            }
            h.obstacle_count as usize == obs.len()
                && h.width == w.width
                && h.height == w.height
                && map_from_shm(h, obs).is_some()
        })?;
        if let Some(e) = mismatch {
            return Err(e);
        }
        if let Some(map) = found.and_then(|(h, obs)| map_from_shm(&h, &obs)) {
            return Ok(Some(map));
        }
    }
    Err(SwarmError::Timeout(format!(
        "no map from the world of swarm {:?} within {} ms",
        opts.scope.swarm_id(),
        opts.map_timeout_ms
    )))
}

/// Why the world's map describes another hunt than this robot's flags, if it does: the seed,
/// the team size, then the config digest (which covers the team size too, so it comes last).
fn hunt_mismatch(opts: &RobotOptions, h: &shm_layout::MapInfo) -> Option<SwarmError> {
    let differ = |flag, here: String, world: String| SwarmError::HuntMismatch {
        swarm_id: opts.scope.swarm_id().to_string(),
        flag,
        here,
        world,
    };
    let digest = opts.cfg.digest();
    if h.seed != opts.seed {
        Some(differ("--seed", opts.seed.to_string(), h.seed.to_string()))
    } else if h.hunters as usize != opts.cfg.hunters {
        Some(differ(
            "--hunters",
            opts.cfg.hunters.to_string(),
            h.hunters.to_string(),
        ))
    } else if h.config_digest != digest {
        Some(differ(
            "--config",
            format!("(digest {digest:016x})"),
            format!("(digest {:016x})", h.config_digest),
        ))
    } else {
        None
    }
}

/// Wait (briefly) until the oracle message of `tick` is at hand; false on termination.
fn wait_for_oracle(
    term: &Termination<'_>,
    sub: &crate::ipc::TopicSubscriber<shm_layout::OracleTarget>,
    latest: &mut Option<shm_layout::OracleTarget>,
    tick: u64,
    wait: WaitStrategy,
    gate: &mut TickGate,
    procs: &OsProcesses,
) -> Result<bool, SwarmError> {
    loop {
        if latest.is_some_and(|o| o.tick == tick) {
            return Ok(true);
        }
        if term.requested() {
            return Ok(false);
        }
        sub.receive_until_from(
            Instant::now() + Duration::from_millis(50),
            wait,
            |o, from| {
                let fits = o.header.layout_version == LAYOUT_VERSION
                    && o.header.robot_id == SENDER_WORLD
                    && Vec2::from(o.position).is_finite();
                if !fits || gate.admit_sender(from.pid, procs).is_err() {
                    return Flow::Continue;
                }
                *latest = Some(*o);
                if o.tick >= tick {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            },
        )?;
        if latest.is_some_and(|o| o.tick > tick) {
            return Ok(false);
        }
    }
}
