//! Re-running a recorded hunt: the seed and config in the recording's metadata drive a fresh
//! in-process [`Hunt`], whose `trajectory_hash` must equal the recorded one — a regression
//! test of the whole algorithm (map, target, sensing, strategies, planners, contacts).
//!
//! A complete recording is compared on its final summary; one cut short on the newest
//! progress summary it holds (the re-run stops at the same tick). A recording with fault
//! events (robots lost or restarted, a world restart) came from processes that the
//! in-process loop does not reproduce, so a mismatch there is expected and said so.

use super::messages::EventKind;
use super::{RecordError, Recording};
use hfc_core::sim::Hunt;
use hfc_core::world::HuntSummary;
use serde::Serialize;

/// The outcome of a re-run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    /// Whether the re-run produced the recorded trajectory (and capture, ticks).
    pub matches: bool,
    /// The tick both were compared at.
    pub tick: u64,
    /// Whether that was the end of the hunt.
    pub at_end: bool,
    pub recorded_hash: String,
    pub replayed_hash: String,
    /// The re-run's summary at that tick.
    pub replayed: HuntSummary,
    /// Why a mismatch may be expected, if the recording says so.
    pub note: Option<String>,
}

/// Re-run `rec`'s hunt and compare.
pub fn verify(rec: &Recording) -> Result<Verification, RecordError> {
    let Some(target) = rec.summary() else {
        return Err(RecordError::Replay(
            "the recording holds no summary to compare with (it was cut short before its first iteration)".into(),
        ));
    };
    let mut hunt =
        Hunt::new(&rec.config, rec.seed).map_err(|e| RecordError::Replay(e.to_string()))?;
    while hunt.world().observe().tick < target.tick && hunt.step() {}
    let replayed = hunt.world().summary();
    let reached = hunt.world().observe().tick;
    let faults = rec
        .events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                EventKind::RobotLost | EventKind::RobotRestarted | EventKind::WorldRestarted
            )
        })
        .count();
    let recorded = &target.summary;
    let matches = reached == target.tick
        && replayed.trajectory_hash == recorded.trajectory_hash
        && replayed.captured == recorded.captured
        && replayed.capture_iteration == recorded.capture_iteration
        && replayed.ticks == recorded.ticks;
    Ok(Verification {
        matches,
        tick: target.tick,
        at_end: target.is_final,
        recorded_hash: recorded.trajectory_hash.clone(),
        replayed_hash: replayed.trajectory_hash.clone(),
        replayed,
        note: (faults > 0).then(|| {
            format!(
                "the recording has {faults} fault events (robots lost or restarted, world restarts); the in-process re-run has none"
            )
        }),
    })
}
