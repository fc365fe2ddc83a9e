//! The trainer process's iceoryx2 loop: transitions in, joined ([`hfc_runtime::trainer::joiner`]), learned
//! from ([`crate::learner`]), versioned actor weights out — one `PolicyWeights` service per
//! robot, whose history holds the newest weights for a (re)started robot.
//!
//! This thread only receives, admits, joins and publishes; the learner runs on its own thread
//! ([`crate::learner_thread`]), so an update or a checkpoint never keeps this loop from
//! draining the subscriber. Weights are published every `publish_every` updates (never right
//! after a resume: the robots keep the weights they run until the resumed learner has made
//! newer ones); a checkpoint is written every `checkpoint_every` updates and on a termination
//! request (SIGINT/SIGTERM), every agent's actor as a policy file every `actors_every`. A
//! status file (`trainer.status`, framed JSON, atomic) is rewritten about twice a second and at
//! the end, for the launcher's summary and for tests.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use shm_layout::{Header, OBS_MAX, PolicyWeights, Service};

use crate::learner::OnlineLearner;
use crate::learner_thread::{LearnerThread, LearnerView, Schedule};
use hfc_core::config::{Config, PlannerKind};
use hfc_core::lockstep::DropReason;
use hfc_core::persist;
use hfc_core::planner::maddpg::{policy_path, shared_policy};
use hfc_core::sender::{Processes, SenderGate};
use hfc_runtime::ipc::{
    Flow, IpcError, OsProcesses, SlicePublisher, SwarmNode, SwarmScope, WaitStrategy,
};
use hfc_runtime::swarm::Termination;
use hfc_runtime::swarm::fault::Faults;
use hfc_runtime::swarm::refusals::RefusalReport;
use hfc_runtime::trainer::TrainerError;
use hfc_runtime::trainer::joiner::{Joiner, Part};
use hfc_runtime::trainer::status::{STATUS_FILE, STATUS_KIND, TrainerStatus};
use hfc_runtime::trainer::weights::network_layout;
use shm_layout::header::SENDER_TRAINER;

/// Ticks the joiner keeps waiting for their missing parts: more than a robot's subscriber
/// buffer holds (`TopicQos` of `Service::Transition`), since one robot's queue can be drained
/// a whole buffer ahead of another's.
const JOIN_WINDOW: usize = 512;

/// How to run the trainer.
#[derive(Debug, Clone)]
pub struct TrainerOptions {
    pub scope: SwarmScope,
    pub cfg: Config,
    pub seed: u64,
    pub generation: u32,
    /// Checkpoints, the version file and the status file.
    pub dir: PathBuf,
    /// Updates between two weights publications (≥ 1).
    pub publish_every: u64,
    /// Updates between two checkpoints (≥ 1).
    pub checkpoint_every: u64,
    /// Updates between two actor snapshots as policy files in `DIR/actors/`; 0 = none.
    pub actors_every: u64,
    pub wait: WaitStrategy,
}

/// Admits a robot's transition: published by the process that speaks for that robot
/// (`senders`, one gate per robot), of this layout, for a robot of the swarm, with an
/// observation of the actor's size and only finite numbers.
fn admit_transition(
    t: &shm_layout::Transition,
    sender: Option<u32>,
    senders: &mut [SenderGate],
    procs: &dyn Processes,
    obs_dim: usize,
) -> Result<(), DropReason> {
    let Some(gate) = senders.get_mut(t.header.robot_id as usize) else {
        return Err(DropReason::WrongId);
    };
    gate.would_admit(sender, procs)?;
    if t.header.layout_version != shm_layout::LAYOUT_VERSION {
        return Err(DropReason::WrongLayout);
    }
    let n = t.obs_len as usize;
    if n != obs_dim || n > OBS_MAX || t.done > 1 {
        return Err(DropReason::BadField);
    }
    let finite = t.obs[..n]
        .iter()
        .chain(&t.next_obs[..n])
        .chain(&t.action)
        .all(|v| v.is_finite())
        && t.reward.is_finite();
    if !finite {
        return Err(DropReason::NonFinite);
    }
    gate.admit(sender, procs)?;
    Ok(())
}

fn part_of(t: &shm_layout::Transition) -> Part {
    let n = (t.obs_len as usize).min(OBS_MAX);
    Part {
        robot: t.header.robot_id as usize,
        generation: t.header.generation,
        tick: t.tick,
        obs: t.obs[..n].to_vec(),
        action: t.action,
        reward: t.reward,
        next_obs: t.next_obs[..n].to_vec(),
        done: t.done != 0,
        policy_version: t.policy_version,
        sequence: t.header.sequence,
    }
}

/// Runs the trainer until SIGINT/SIGTERM (then checkpoints and returns).
pub fn run_trainer(opts: &TrainerOptions) -> Result<TrainerStatus, TrainerError> {
    let cfg = &opts.cfg;
    if cfg.planner != PlannerKind::Maddpg {
        return Err(TrainerError::NotMaddpg(cfg.planner.name().to_string()));
    }
    let policy = shared_policy(cfg).map_err(|e| TrainerError::Policy {
        path: policy_path(cfg),
        reason: e.to_string(),
    })?;
    let faults = Faults::for_trainer(opts.generation);
    let mut learner = OnlineLearner::open(&opts.dir, cfg, opts.seed, &policy.actor)?;
    learner.set_observation(policy.spec.clone());
    if let Some(from) = &learner.start_info().resumed_from {
        eprintln!(
            "swarm-trainer: resumed from {} ({} updates, {} joint transitions){}",
            from.display(),
            learner.updates(),
            learner.joints(),
            if learner.start_info().skipped.is_empty() {
                String::new()
            } else {
                format!("; skipped: {}", learner.start_info().skipped.join("; "))
            }
        );
    }
    let node = SwarmNode::create(&opts.scope, "trainer")?.sized_for(cfg.hunters);
    let term = Termination::new(&node);
    let transitions = node.subscriber::<shm_layout::Transition>(Service::Transition)?;
    let weights: Vec<SlicePublisher<f32, PolicyWeights>> = (0..cfg.hunters)
        .map(|i| node.slice_publisher(Service::PolicyWeights { robot_id: i as u32 }))
        .collect::<Result<_, _>>()?;
    let sizes = policy.actor.layer_sizes();
    let layout_id = network_layout(&sizes);

    let obs_dim = policy.actor.obs_dim();
    let mut joiner = Joiner::new(cfg.hunters, obs_dim, JOIN_WINDOW);
    // Who speaks for each robot's transitions, and what was refused.
    let procs = OsProcesses::of_this_process();
    let mut senders = vec![SenderGate::new(); cfg.hunters];
    let mut drops: BTreeMap<DropReason, u64> = BTreeMap::new();
    let mut refusals = RefusalReport::open(&node, SENDER_TRAINER, opts.generation)?;
    joiner.set_stats(learner.resumed_join_stats());
    let (updates0, joints0) = (learner.updates(), learner.joints());
    let mut status = TrainerStatus {
        generation: opts.generation,
        pid: std::process::id(),
        start: learner.start_info().clone(),
        ..TrainerStatus::default()
    };
    // From here on the learner lives on its own thread: this one only receives, joins and
    // publishes, so an update never keeps it from draining the subscriber.
    let mut learning = LearnerThread::spawn(
        learner,
        Schedule {
            publish_every: opts.publish_every,
            checkpoint_every: opts.checkpoint_every,
            actors_every: opts.actors_every,
        },
        faults,
    )?;
    let status_path = opts.dir.join(STATUS_FILE);
    // The status file is written (and fsynced) on a thread of its own: an fsync can take
    // longer than the subscriber buffer lasts while a checkpoint is being written.
    let mut status_writer = StatusWriter::spawn(status_path.clone())?;
    let mut first_part: Option<Instant> = None;
    let mut last_status = Instant::now() - Duration::from_secs(1);
    let mut seq = 0u64;
    let mut parts: Vec<Part> = Vec::with_capacity(64);
    // (generation, sequence) of each robot's latest transition, for `lost_parts`.
    let mut last_seq: Vec<Option<(u32, u64)>> = vec![None; cfg.hunters];
    let (mut lost_parts, mut received_parts) = (0u64, 0u64);
    let fill_status = |status: &mut TrainerStatus,
                       learner: &LearnerView,
                       (overflow, queue_peak): (u64, usize),
                       joiner: &Joiner,
                       first: Option<Instant>| {
        status.join = joiner.stats();
        status.updates = learner.updates;
        status.joints = learner.joints;
        status.updates_this_run = learner.updates - updates0;
        status.joints_this_run = learner.joints - joints0;
        status.elapsed_s = first.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let rate = |v: u64| {
            if status.elapsed_s > 0.0 {
                v as f64 / status.elapsed_s
            } else {
                0.0
            }
        };
        status.joints_per_s = rate(status.joints_this_run);
        status.updates_per_s = rate(status.updates_this_run);
        status.updates_per_s_learning = match learner.first_update {
            Some(t) if t.elapsed().as_secs_f64() > 0.0 => {
                status.updates_this_run.saturating_sub(1) as f64 / t.elapsed().as_secs_f64()
            }
            _ => 0.0,
        };
        status.weights_version = learner.weights_version;
        status.robot_versions = joiner.robot_versions().to_vec();
        status.robot_generations = joiner.robot_generations().to_vec();
        status.checkpoints_this_run = learner.checkpoints;
        status.replay_len = learner.replay_len;
        status.learner_overflow = overflow;
        status.learner_queue_peak = queue_peak;
        status.updates_skipped = learner.updates_skipped;
    };
    loop {
        if term.requested() {
            break;
        }
        parts.clear();
        let mut admit =
            |t: &shm_layout::Transition, from: hfc_runtime::ipc::Sender| match admit_transition(
                t,
                from.pid,
                &mut senders,
                &procs,
                obs_dim,
            ) {
                Ok(()) => true,
                Err(reason) => {
                    *drops.entry(reason).or_insert(0) += 1;
                    false
                }
            };
        let got = transitions.drain_from(|t, from| {
            if admit(t, from) {
                parts.push(part_of(t));
            }
            if parts.len() >= 64 {
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
        if got == 0 {
            match transitions.receive_until_from(
                Instant::now() + Duration::from_millis(20),
                opts.wait,
                |t, from| {
                    if admit(t, from) {
                        parts.push(part_of(t));
                        Flow::Stop
                    } else {
                        Flow::Continue
                    }
                },
            ) {
                Err(IpcError::Interrupted { .. }) => {
                    term.set();
                    break;
                }
                other => {
                    other?;
                }
            }
        }
        if !parts.is_empty() && first_part.is_none() {
            first_part = Some(Instant::now());
        }
        received_parts += parts.len() as u64;
        for p in &parts {
            if let Some(last) = last_seq.get_mut(p.robot) {
                if let Some((g, s)) = *last
                    && g == p.generation
                    && p.sequence > s
                {
                    lost_parts += p.sequence - s - 1;
                }
                *last = Some((p.generation, p.sequence));
            }
        }
        status.lost_parts = lost_parts;
        status.received_parts = received_parts;
        status.drops = drops.iter().map(|(r, n)| (format!("{r:?}"), *n)).collect();
        refusals.update(&drops, false)?;
        for p in parts.drain(..) {
            if let Some(joint) = joiner.push(p) {
                learning.offer(joint, joiner.stats())?;
            }
        }
        while let Some(w) = learning.take_weights()? {
            for (i, (publisher, flat)) in weights.iter().zip(&w.actors).enumerate() {
                seq += 1;
                let header = PolicyWeights {
                    header: Header::new(
                        i as u32,
                        opts.generation,
                        seq,
                        hfc_runtime::ipc::monotonic_ns(),
                    ),
                    version: w.version,
                    byte_len: (flat.len() * 4) as u64,
                    network_layout: layout_id,
                    _pad: 0,
                };
                publisher.send(&header, flat)?;
            }
            status.published_this_run += 1;
        }
        if last_status.elapsed() >= Duration::from_millis(500) {
            last_status = Instant::now();
            // Late-joining (restarted) robots get the history: the newest weights.
            for p in &weights {
                p.update_connections()?;
            }
            let counters = (learning.overflow(), learning.queued_peak());
            fill_status(&mut status, &learning.view(), counters, &joiner, first_part);
            status_writer.write(&status)?;
        }
    }
    status_writer.finish()?;
    let counters = (learning.overflow(), learning.queued_peak());
    let last = learning.stop(joiner.stats())?;
    fill_status(&mut status, &last, counters, &joiner, first_part);
    status.finished = true;
    persist::write_json(&status_path, STATUS_KIND, &status)?;
    Ok(status)
}

/// Writes the status file on a thread of its own, newest status first: a status handed over
/// while the previous one is still being written replaces it.
struct StatusWriter {
    latest: std::sync::Arc<(std::sync::Mutex<StatusSlot>, std::sync::Condvar)>,
    handle: Option<std::thread::JoinHandle<Result<(), TrainerError>>>,
}

#[derive(Default)]
struct StatusSlot {
    next: Option<TrainerStatus>,
    closed: bool,
}

impl StatusWriter {
    fn spawn(path: PathBuf) -> Result<Self, TrainerError> {
        let latest = std::sync::Arc::new((
            std::sync::Mutex::new(StatusSlot::default()),
            std::sync::Condvar::new(),
        ));
        let shared = std::sync::Arc::clone(&latest);
        let handle = std::thread::Builder::new()
            .name("status".into())
            .spawn(move || -> Result<(), TrainerError> {
                let (slot, ready) = &*shared;
                loop {
                    let next = {
                        let Ok(mut s) = slot.lock() else {
                            return Ok(());
                        };
                        while s.next.is_none() && !s.closed {
                            s = match ready.wait(s) {
                                Ok(s) => s,
                                Err(_) => return Ok(()),
                            };
                        }
                        match s.next.take() {
                            Some(n) => n,
                            None => return Ok(()),
                        }
                    };
                    persist::write_json(&path, STATUS_KIND, &next)?;
                }
            })
            .map_err(|e| TrainerError::LearnerStopped(format!("no status thread: {e}")))?;
        Ok(Self {
            latest,
            handle: Some(handle),
        })
    }

    /// Hands `status` over (never waits for a write); fails if the writer failed.
    fn write(&mut self, status: &TrainerStatus) -> Result<(), TrainerError> {
        if self.handle.as_ref().is_some_and(|h| h.is_finished()) {
            return self.finish();
        }
        let (slot, ready) = &*self.latest;
        if let Ok(mut s) = slot.lock() {
            s.next = Some(status.clone());
        }
        ready.notify_one();
        Ok(())
    }

    /// Writes what is pending, ends the thread and returns its error, if any.
    fn finish(&mut self) -> Result<(), TrainerError> {
        let (slot, ready) = &*self.latest;
        if let Ok(mut s) = slot.lock() {
            s.closed = true;
        }
        ready.notify_one();
        match self.handle.take() {
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(TrainerError::LearnerStopped(
                    "the status thread panicked".into(),
                ))
            }),
            None => Ok(()),
        }
    }
}
