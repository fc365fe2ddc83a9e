//! Purpose-built misbehaviour for the fault suite (in the style of dora-rs's fault-tolerance
//! nodes), switched on only by environment knobs, never by configuration or flags:
//!
//! - `HFC_FAULT_ROBOT="<id>:<generation|*>:<kind>[,…]"` for robot processes, with `<kind>` one of
//!   `crash-after=N` (exit with code 1 after answering N ticks), `hang-after=N` (stop itself
//!   with SIGSTOP after N ticks), `nan-after=N` (send a NaN velocity from then on),
//!   `ignore-sigterm`, `replay-sequence` (every state reuses the first sequence number after
//!   N=1 ticks), `old-generation` (announce, then publish with generation − 1);
//! - `HFC_FAULT_WORLD="<generation|*>:crash-in-snapshot=I"` for the world: at iteration I it
//!   writes half a snapshot into the temp file and aborts, as a kill mid-write would;
//! - `HFC_FAULT_TRAINER="<generation|*>:crash-in-checkpoint=K"` for the trainer: its K-th
//!   checkpoint of that generation is left half-written (weights file cut short, sidecar only
//!   in its temp file) and the process aborts; `slow-update=MS` makes every update of the
//!   learner take MS milliseconds longer (a learner slower than the swarm's transitions).
//!
//! With no knob set, every query here answers "no fault".

/// The faults switched on for one process.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Faults {
    pub crash_after: Option<u64>,
    pub hang_after: Option<u64>,
    pub nan_after: Option<u64>,
    pub ignore_sigterm: bool,
    pub replay_sequence: bool,
    pub old_generation: bool,
    pub crash_in_snapshot: Option<u32>,
    pub crash_in_checkpoint: Option<u32>,
    pub slow_update_ms: Option<u64>,
}

fn matches(field: &str, value: u32) -> bool {
    field == "*" || field.parse::<u32>().is_ok_and(|v| v == value)
}

fn apply(f: &mut Faults, kind: &str) {
    let (name, n) = match kind.split_once('=') {
        Some((a, b)) => (a, b.parse::<u64>().ok()),
        None => (kind, None),
    };
    match name {
        "crash-after" => f.crash_after = n,
        "hang-after" => f.hang_after = n,
        "nan-after" => f.nan_after = n,
        "ignore-sigterm" => f.ignore_sigterm = true,
        "replay-sequence" => f.replay_sequence = true,
        "old-generation" => f.old_generation = true,
        "crash-in-snapshot" => f.crash_in_snapshot = n.map(|v| v as u32),
        "crash-in-checkpoint" => f.crash_in_checkpoint = n.map(|v| v as u32),
        "slow-update" => f.slow_update_ms = n,
        _ => {}
    }
}

impl Faults {
    /// Faults of robot `id` in generation `generation`, from `HFC_FAULT_ROBOT`.
    pub fn for_robot(id: usize, generation: u32) -> Faults {
        Faults::parse_robot(
            std::env::var("HFC_FAULT_ROBOT").ok().as_deref(),
            id,
            generation,
        )
    }

    /// Faults of the world in generation `generation`, from `HFC_FAULT_WORLD`.
    pub fn for_world(generation: u32) -> Faults {
        Faults::parse_process(std::env::var("HFC_FAULT_WORLD").ok().as_deref(), generation)
    }

    /// Faults of the trainer in generation `generation`, from `HFC_FAULT_TRAINER`.
    pub fn for_trainer(generation: u32) -> Faults {
        Faults::parse_process(
            std::env::var("HFC_FAULT_TRAINER").ok().as_deref(),
            generation,
        )
    }

    fn parse_process(spec: Option<&str>, generation: u32) -> Faults {
        let mut f = Faults::default();
        for item in spec.unwrap_or_default().split(',') {
            if let Some((g, kind)) = item.split_once(':')
                && matches(g, generation)
            {
                apply(&mut f, kind);
            }
        }
        f
    }

    fn parse_robot(spec: Option<&str>, id: usize, generation: u32) -> Faults {
        let mut f = Faults::default();
        for item in spec.unwrap_or_default().split(',') {
            let mut parts = item.splitn(3, ':');
            if let (Some(i), Some(g), Some(kind)) = (parts.next(), parts.next(), parts.next())
                && matches(i, id as u32)
                && matches(g, generation)
            {
                apply(&mut f, kind);
            }
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knobs_select_robot_and_generation() {
        let spec = Some("1:0:crash-after=5,2:*:ignore-sigterm,*:1:nan-after=3");
        assert_eq!(Faults::parse_robot(spec, 1, 0).crash_after, Some(5));
        assert_eq!(Faults::parse_robot(spec, 1, 1).crash_after, None);
        assert_eq!(Faults::parse_robot(spec, 1, 1).nan_after, Some(3));
        assert!(Faults::parse_robot(spec, 2, 7).ignore_sigterm);
        assert_eq!(Faults::parse_robot(None, 0, 0), Faults::default());
    }

    #[test]
    fn trainer_knob_selects_the_generation() {
        let spec = Some("0:crash-in-checkpoint=2,*:slow-update=40");
        assert_eq!(Faults::parse_process(spec, 0).crash_in_checkpoint, Some(2));
        assert_eq!(Faults::parse_process(spec, 1).crash_in_checkpoint, None);
        assert_eq!(Faults::parse_process(spec, 1).slow_update_ms, Some(40));
    }
}
