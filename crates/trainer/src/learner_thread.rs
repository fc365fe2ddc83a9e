//! The learner thread: the trainer's updates and checkpoints run beside its receive loop,
//! never inside it.
//!
//! [`LearnerThread::spawn`] moves the [`OnlineLearner`] onto a thread of its own. The receive
//! loop ([`crate::node`]) hands it each joint transition through a bounded queue
//! ([`LearnerThread::offer`], which never blocks) and collects the actor weights it makes
//! ([`LearnerThread::take_weights`]) to publish them: iceoryx2 ports are not `Send`, so every
//! port stays on the receive thread. An update (tens of milliseconds at the default batch) or
//! a checkpoint (the whole replay buffer) therefore no longer leaves the robots' transitions
//! waiting in the subscriber's 64-sample buffer, where the oldest were overwritten.
//!
//! Between two updates the thread stores everything queued, then runs the updates that
//! became due (`MaddpgConfig::should_update`: one per `update_every` transitions). A learner
//! slower than the swarm (the unpaced swarm makes transitions faster than one core updates
//! at the default schedule) keeps every transition and runs fewer updates per transition:
//! at most [`MAX_DUE`] owed updates are carried over, the rest are counted as skipped. So the
//! queue drains at the speed of storing (microseconds per transition), not of updating.
//!
//! Invariants:
//! - transitions are stored in the order they were offered;
//! - a transition is dropped only when the queue ([`QUEUE_CAPACITY`]) is full, and every such
//!   drop is counted ([`LearnerThread::overflow`]);
//! - a weights version is claimed (written to the version file) before its weights leave the
//!   thread;
//! - [`LearnerThread::stop`] stores everything queued before it, then writes the final
//!   checkpoint (owed updates are not run);
//! - an error on the thread ends it; the receive loop gets that error from its next
//!   [`LearnerThread::offer`], [`LearnerThread::take_weights`] or [`LearnerThread::stop`].

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::learner::OnlineLearner;
use hfc_runtime::swarm::fault::Faults;
use hfc_runtime::trainer::TrainerError;
use hfc_runtime::trainer::joiner::{JoinStats, JointTransition};
use hfc_runtime::trainer::weights::encode_actor;

/// Joint transitions the queue holds (about 1.2 KB each with 4 robots): more than the
/// unpaced 4-robot swarm makes while the learner writes a checkpoint of a full-sized replay
/// buffer (BENCHMARKS.md, "The trainer's receive loop").
pub const QUEUE_CAPACITY: usize = 65_536;

/// Owed updates carried over when the learner is behind its schedule; beyond, skipped.
pub const MAX_DUE: u64 = 10;

/// Joint transitions stored at most between two updates, so that a flood cannot starve
/// the updates.
const STORE_BATCH: usize = 4096;

/// The learner's counters, as the receive loop reads them for the status file.
#[derive(Debug, Clone, Default)]
pub struct LearnerView {
    /// Updates over all runs.
    pub updates: u64,
    /// Joint transitions pushed over all runs.
    pub joints: u64,
    /// Rows in the replay buffer.
    pub replay_len: usize,
    /// Checkpoints written by this run.
    pub checkpoints: u64,
    /// Newest weights version claimed (all runs).
    pub weights_version: u64,
    /// When this run's first update ran.
    pub first_update: Option<Instant>,
    /// Updates the schedule called for that were skipped (the learner was behind).
    pub updates_skipped: u64,
}

impl LearnerView {
    fn of(l: &OnlineLearner, first_update: Option<Instant>, updates_skipped: u64) -> Self {
        Self {
            updates: l.updates(),
            joints: l.joints(),
            replay_len: l.replay_len(),
            checkpoints: l.checkpoints(),
            weights_version: l.weights_version(),
            first_update,
            updates_skipped,
        }
    }
}

/// One publication: every robot's actor, encoded for the wire, under one version.
#[derive(Debug, Clone)]
pub struct Weights {
    /// The claimed version.
    pub version: u64,
    /// Robot i's actor, [`encode_actor`]d.
    pub actors: Vec<Vec<f32>>,
}

/// How often the thread publishes and checkpoints.
#[derive(Debug, Clone, Copy)]
pub struct Schedule {
    /// Updates between two weights publications (≥ 1).
    pub publish_every: u64,
    /// Updates between two checkpoints (≥ 1).
    pub checkpoint_every: u64,
    /// Updates between two actor snapshots ([`OnlineLearner::save_actors`]); 0 = none.
    pub actors_every: u64,
}

enum Job {
    /// A joint transition, and the joiner's counters when it was made (for checkpoints).
    Joint(Box<JointTransition>, JoinStats),
    /// Push what is queued, checkpoint with these counters, return.
    Stop(JoinStats),
}

/// The handle the receive loop holds (see the module doc).
pub struct LearnerThread {
    jobs: SyncSender<Job>,
    weights: Receiver<Weights>,
    view: Arc<Mutex<LearnerView>>,
    queued: Arc<AtomicUsize>,
    handle: Option<JoinHandle<Result<LearnerView, TrainerError>>>,
    overflow: u64,
    queued_peak: usize,
}

impl LearnerThread {
    /// Starts the thread that owns `learner`.
    pub fn spawn(
        learner: OnlineLearner,
        schedule: Schedule,
        faults: Faults,
    ) -> Result<Self, TrainerError> {
        let (jobs, job_rx) = mpsc::sync_channel(QUEUE_CAPACITY);
        let (weights_tx, weights) = mpsc::channel();
        let view = Arc::new(Mutex::new(LearnerView::of(&learner, None, 0)));
        let queued = Arc::new(AtomicUsize::new(0));
        let (v, q) = (Arc::clone(&view), Arc::clone(&queued));
        let handle = std::thread::Builder::new()
            .name("learner".into())
            .spawn(move || learn(learner, &job_rx, &weights_tx, &v, &q, schedule, &faults))
            .map_err(|e| TrainerError::LearnerStopped(format!("cannot start it: {e}")))?;
        Ok(Self {
            jobs,
            weights,
            view,
            queued,
            handle: Some(handle),
            overflow: 0,
            queued_peak: 0,
        })
    }

    /// Queues one joint transition without waiting; when the queue is full it is dropped
    /// and counted in [`Self::overflow`]. Fails when the thread has stopped (its error).
    pub fn offer(&mut self, joint: JointTransition, join: JoinStats) -> Result<(), TrainerError> {
        match self.jobs.try_send(Job::Joint(Box::new(joint), join)) {
            Ok(()) => {
                let q = self.queued.fetch_add(1, Ordering::Relaxed) + 1;
                self.queued_peak = self.queued_peak.max(q);
                Ok(())
            }
            Err(TrySendError::Full(_)) => {
                self.overflow += 1;
                Ok(())
            }
            Err(TrySendError::Disconnected(_)) => Err(self.failure()),
        }
    }

    /// The next weights the thread made, if any. Fails when the thread has stopped.
    pub fn take_weights(&mut self) -> Result<Option<Weights>, TrainerError> {
        match self.weights.try_recv() {
            Ok(w) => Ok(Some(w)),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => Err(self.failure()),
        }
    }

    /// The learner's counters as of its latest push.
    pub fn view(&self) -> LearnerView {
        self.view.lock().map(|v| v.clone()).unwrap_or_default()
    }

    /// Joint transitions dropped because the queue was full.
    pub fn overflow(&self) -> u64 {
        self.overflow
    }

    /// Most joint transitions ever waiting in the queue.
    pub fn queued_peak(&self) -> usize {
        self.queued_peak
    }

    /// Pushes everything queued, writes the final checkpoint with `join`, ends the thread
    /// and returns the learner's final counters.
    pub fn stop(mut self, join: JoinStats) -> Result<LearnerView, TrainerError> {
        if self.jobs.send(Job::Stop(join)).is_err() {
            return Err(self.failure());
        }
        self.join()
    }

    fn join(&mut self) -> Result<LearnerView, TrainerError> {
        match self.handle.take() {
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(TrainerError::LearnerStopped(
                    "the learner thread panicked".into(),
                ))
            }),
            None => Err(TrainerError::LearnerStopped("already stopped".into())),
        }
    }

    /// Why the thread is gone: its own error, or that it ended without one.
    fn failure(&mut self) -> TrainerError {
        match self.join() {
            Err(e) => e,
            Ok(_) => TrainerError::LearnerStopped("it ended before it was asked to".into()),
        }
    }
}

/// The thread's body (see the module doc). Periodic checkpoints honour the
/// `crash-in-checkpoint` fault; the final one, as before, does not.
fn learn(
    mut learner: OnlineLearner,
    jobs: &Receiver<Job>,
    weights: &mpsc::Sender<Weights>,
    view: &Mutex<LearnerView>,
    queued: &AtomicUsize,
    schedule: Schedule,
    faults: &Faults,
) -> Result<LearnerView, TrainerError> {
    let mut join = learner.resumed_join_stats();
    let mut first_update: Option<Instant> = None;
    let (mut since_publish, mut since_checkpoint, mut since_actors) = (0u64, 0u64, 0u64);
    let (mut due, mut skipped) = (0u64, 0u64);
    let mut stopping = false;
    while !stopping {
        // Wait only when no update is owed; then take what is queued.
        let mut next = if due == 0 {
            match jobs.recv() {
                Ok(job) => Some(job),
                // The receive loop went away without `Stop` (its own error): checkpoint.
                Err(_) => break,
            }
        } else {
            jobs.try_recv().ok()
        };
        let mut stored = 0;
        while let Some(job) = next.take() {
            match job {
                Job::Joint(joint, stats) => {
                    queued.fetch_sub(1, Ordering::Relaxed);
                    join = stats;
                    due += u64::from(learner.store(&joint)?);
                    stored += 1;
                }
                Job::Stop(stats) => {
                    join = stats;
                    stopping = true;
                    break;
                }
            }
            if stored < STORE_BATCH {
                next = jobs.try_recv().ok();
            }
        }
        if due > MAX_DUE {
            skipped += due - MAX_DUE;
            due = MAX_DUE;
        }
        if due > 0 && !stopping {
            due -= 1;
            learner.update()?;
            first_update.get_or_insert_with(Instant::now);
            if let Some(ms) = faults.slow_update_ms {
                // Fault fixture: an update this much slower than the machine makes it.
                std::thread::sleep(Duration::from_millis(ms));
            }
            since_publish += 1;
            since_checkpoint += 1;
            since_actors += 1;
            if since_publish >= schedule.publish_every {
                since_publish = 0;
                let version = learner.next_version()?;
                let actors = (0..learner.agents())
                    .map(|i| learner.actor(i).map(|a| encode_actor(&a)))
                    .collect::<Result<_, _>>()?;
                // The receive loop is gone only on its way out: nothing left to publish to.
                let _ = weights.send(Weights { version, actors });
            }
            if since_checkpoint >= schedule.checkpoint_every {
                since_checkpoint = 0;
                checkpoint(&mut learner, join, faults)?;
            }
            if schedule.actors_every > 0 && since_actors >= schedule.actors_every {
                since_actors = 0;
                learner.save_actors()?;
            }
        }
        if let Ok(mut v) = view.lock() {
            *v = LearnerView::of(&learner, first_update, skipped);
        }
    }
    let t0 = Instant::now();
    let path = learner.checkpoint(join)?;
    log_checkpoint(&path, &learner, t0);
    let last = LearnerView::of(&learner, first_update, skipped);
    if let Ok(mut v) = view.lock() {
        *v = last.clone();
    }
    Ok(last)
}

fn checkpoint(
    learner: &mut OnlineLearner,
    join: JoinStats,
    faults: &Faults,
) -> Result<(), TrainerError> {
    let k = learner.checkpoints() + 1;
    if faults
        .crash_in_checkpoint
        .is_some_and(|c| u64::from(c) == k)
    {
        // Fault fixture: die in the middle of writing checkpoint k.
        learner.write_partial_checkpoint()?;
        eprintln!(
            "swarm-trainer: fault: killed writing the checkpoint of step {}",
            learner.joints()
        );
        std::process::abort();
    }
    let t0 = Instant::now();
    let path = learner.checkpoint(join)?;
    log_checkpoint(&path, learner, t0);
    Ok(())
}

/// The log event of a checkpoint written (`hfc_runtime::logging`).
fn log_checkpoint(path: &std::path::Path, learner: &OnlineLearner, started: Instant) {
    tracing::info!(
        path = %path.display(),
        joints = learner.joints(),
        replay_len = learner.replay_len(),
        checkpoints = learner.checkpoints(),
        ms = started.elapsed().as_millis() as u64,
        "checkpoint written"
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_core::config::Config;
    use hfc_learn::{Mlp, OutputActivation, seeded_rng};

    fn learner(dir: &std::path::Path, update_every: usize) -> OnlineLearner {
        let actor = Mlp::new(
            "a",
            &[3, 8, 2],
            OutputActivation::Tanh,
            &mut seeded_rng(3, 0),
            &candle_core::Device::Cpu,
        )
        .unwrap()
        .to_actor()
        .unwrap();
        let mut c = Config {
            hunters: 2,
            ..Config::default()
        };
        c.train.learner.batch_size = 4;
        c.train.learner.learning_starts = 4;
        c.train.learner.update_every = update_every;
        c.train.learner.buffer_capacity = 1000;
        c.train.learner.critic_hidden = vec![8];
        OnlineLearner::open(dir, &c, 1, &actor).unwrap()
    }

    fn joint(k: u64) -> JointTransition {
        let v = k as f32 * 0.01;
        JointTransition {
            tick: k,
            obs: vec![v; 6],
            actions: vec![0.1; 4],
            rewards: vec![v; 2],
            next_obs: vec![v * 2.0; 6],
            done: vec![false; 2],
        }
    }

    #[test]
    fn every_offered_transition_is_stored_and_weights_come_back_versioned() {
        let dir = tempfile::tempdir().unwrap();
        let schedule = Schedule {
            publish_every: 1,
            checkpoint_every: 1000,
            actors_every: 5,
        };
        let mut t =
            LearnerThread::spawn(learner(dir.path(), 2), schedule, Faults::default()).unwrap();
        for k in 0..40 {
            t.offer(joint(k), JoinStats::default()).unwrap();
        }
        let mut versions = Vec::new();
        let start = Instant::now();
        let settled = |v: LearnerView| v.joints == 40 && v.updates + v.updates_skipped == 19;
        while !settled(t.view()) && start.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(5));
        }
        while let Some(w) = t.take_weights().unwrap() {
            assert_eq!(w.actors.len(), 2);
            versions.push(w.version);
        }
        assert_eq!(t.overflow(), 0);
        let last = t.stop(JoinStats::default()).unwrap();
        assert_eq!((last.joints, last.replay_len), (40, 40));
        // Updates are due at joints 4, 6, ..., 40: 19; stored faster than updated, those
        // beyond MAX_DUE owed at once are skipped.
        assert_eq!(last.updates + last.updates_skipped, 19, "{last:?}");
        assert!(last.updates >= MAX_DUE, "{last:?}");
        assert!(versions.windows(2).all(|w| w[0] < w[1]), "{versions:?}");
        assert_eq!(last.checkpoints, 1, "the final checkpoint");
        let snapshots = std::fs::read_dir(dir.path().join(crate::learner::ACTORS_DIR))
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "safetensors"))
            })
            .count() as u64;
        assert_eq!(
            snapshots,
            2 * (last.updates / 5),
            "one per agent every 5 updates"
        );
        let r = learner(dir.path(), 2);
        assert_eq!(
            r.joints(),
            40,
            "the final checkpoint holds every transition"
        );
    }

    #[test]
    fn an_error_on_the_thread_reaches_the_receive_loop() {
        let dir = tempfile::tempdir().unwrap();
        let schedule = Schedule {
            publish_every: 1,
            checkpoint_every: 1,
            actors_every: 0,
        };
        let mut t =
            LearnerThread::spawn(learner(dir.path(), 1), schedule, Faults::default()).unwrap();
        // A transition of the wrong width: the replay buffer refuses it and the thread ends.
        let mut bad = joint(0);
        bad.obs.pop();
        t.offer(bad, JoinStats::default()).unwrap();
        let start = Instant::now();
        let err = loop {
            match t.take_weights() {
                Err(e) => break e,
                Ok(_) if start.elapsed() < Duration::from_secs(60) => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Ok(_) => panic!("the thread never stopped"),
            }
        };
        assert!(!matches!(err, TrainerError::LearnerStopped(_)), "{err}");
    }
}
