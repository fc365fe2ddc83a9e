//! `swarm sim`: one hunt in this process, its summary printed as text or (`--json`) as one
//! JSON object; with `--record FILE` the hunt is also recorded as MCAP.
//!
//! Exit codes: 0 whether or not the target was caught; 2 for a bad config or world, or a
//! recording path that does not exist; 1 when the recording cannot be written.

use crate::failure::CliError;
use crate::output::{print_json, print_summary};
use hfc_core::config::Config;
use hfc_core::sim::run_hunt;
use hfc_core::world::HuntSummary;
use hfc_record::{RecordOptions, record_hunt};
use hfc_runtime::cli::HuntArgs;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    hunt: HuntArgs,
    /// Print exactly one JSON object instead of the readable summary.
    #[arg(long)]
    json: bool,
    /// Record the hunt to this MCAP file (`swarm replay`, `swarm plot`, Foxglove).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let cfg = args.hunt.load_config()?;
    let summary = match &args.record {
        Some(path) => record(&cfg, args.hunt.seed, path)?,
        None => run_hunt(&cfg, args.hunt.seed)?,
    };
    if args.json {
        print_json(&summary)
    } else {
        print_summary(&summary);
        Ok(())
    }
}

/// Runs and records the hunt; what was written goes to stderr.
fn record(cfg: &Config, seed: u64, path: &Path) -> Result<HuntSummary, CliError> {
    let (summary, stats) = record_hunt(cfg, seed, path, RecordOptions::default())?;
    eprintln!(
        "recorded {} ticks ({} messages, {:.1} KiB) to {}",
        stats.ticks,
        stats.messages,
        stats.bytes as f64 / 1024.0,
        path.display()
    );
    Ok(summary)
}
