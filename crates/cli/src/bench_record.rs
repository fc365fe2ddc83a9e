//! `swarm bench-record`: what recording costs the in-process hunt — ticks/s with and without
//! the recorder (inline and with its writer thread), and bytes per 1000 ticks — measured on
//! hunts that never end early (capture switched off). Recordings go to a scratch directory
//! that is removed afterwards.
//!
//! Exit codes: 0 measured; 1 when the scratch directory or a recording cannot be written (2
//! if a recording's directory has vanished).

use crate::failure::{CliError, ToolError};
use crate::output::json_or_table;
use hfc_bench as bench;
use hfc_core::config::Config;

#[derive(clap::Args)]
pub struct Args {
    /// Hunts per measurement (seeds 0..N; capture is switched off so each runs
    /// max_iterations × ticks_per_iteration ticks).
    #[arg(long, default_value_t = 20)]
    hunts: u64,
    /// Measurements of each variant (interleaved hunt by hunt; medians are reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mut cfg = Config::default();
    cfg.capture.min_hunters = cfg.hunters;
    cfg.capture.radius = 0.01;
    let dir = std::env::temp_dir().join(format!("hfc-bench-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(ToolError::Io)?;
    let report = bench::record::measure(&cfg, args.hunts, args.repeats, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    let report = report?;
    json_or_table(args.json, &report, || bench::record::table(&report))
}
