//! `swarm replay FILE`: a recording's summary (text, or with `--json` the keys of `swarm sim
//! --json` followed by `recording` and, with `--verify`, `verify`); `--verify` re-runs the
//! recorded seed and config in this process and compares trajectory_hash.
//!
//! Exit codes: 0 read (and, with `--verify`, reproduced); 2 for a missing file, a file that is
//! not an hfc-swarm recording, or one that cannot be re-run; 1 when the re-run does not
//! reproduce the recording, or on any other failure.

use crate::failure::{CliError, ToolError};
use crate::output::{print_summary, to_json};
use hfc_record::{self as record, RecordError};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The recording (`swarm sim --record`, `swarm-launch --record`; a `.partial` file too).
    file: PathBuf,
    /// Print one JSON object: the keys of `swarm sim --json`, plus `recording` (complete,
    /// ticks, warnings) and, with --verify, `verify`.
    #[arg(long)]
    json: bool,
    /// Re-run the recorded seed and config in this process and compare trajectory_hash;
    /// exit 1 on a mismatch.
    #[arg(long)]
    verify: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let rec = record::read(&args.file)?;
    for w in &rec.warnings {
        eprintln!("swarm replay: warning: {w}");
    }
    let Some(latest) = rec.summary() else {
        return Err(RecordError::BadMetadata {
            path: args.file.clone(),
            reason: "the recording holds no summary (cut short before its first iteration)".into(),
        }
        .into());
    };
    if !latest.is_final {
        eprintln!(
            "swarm replay: the hunt's end is not in the recording; summary as of tick {}",
            latest.tick
        );
    }
    let verification = if args.verify {
        Some(record::replay::verify(&rec)?)
    } else {
        None
    };
    if args.json {
        // The summary exactly as `swarm sim --json` prints it (same keys, same float text),
        // followed by the recording's own keys.
        let mut extras = serde_json::json!({
            "recording": {
                "complete": rec.complete,
                "final": latest.is_final,
                "ticks_recorded": rec.frames.len(),
                "events": rec.events.len(),
                "warnings": rec.warnings,
            }
        });
        if let (Some(ver), Some(o)) = (&verification, extras.as_object_mut()) {
            o.insert(
                "verify".into(),
                serde_json::to_value(ver).map_err(ToolError::Json)?,
            );
        }
        let a = to_json(&latest.summary)?;
        let b = to_json(&extras)?;
        println!("{},{}", &a[..a.len() - 1], &b[1..]);
    } else {
        print_summary(&latest.summary);
        println!(
            "recording: {} ticks, {} events{}",
            rec.frames.len(),
            rec.events.len(),
            if rec.complete { "" } else { " (incomplete)" }
        );
        if let Some(ver) = &verification {
            println!(
                "verify at tick {}{}: recorded {} · re-run {} · {}",
                ver.tick,
                if ver.at_end { " (end of hunt)" } else { "" },
                ver.recorded_hash,
                ver.replayed_hash,
                if ver.matches { "match" } else { "MISMATCH" }
            );
        }
    }
    if let Some(ver) = verification
        && !ver.matches
    {
        if let Some(note) = &ver.note {
            eprintln!("swarm replay: note: {note}");
        }
        return Err(ToolError::NotReproduced {
            recorded: ver.recorded_hash,
            now: ver.replayed_hash,
        }
        .into());
    }
    Ok(())
}
