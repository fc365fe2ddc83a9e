//! `swarm plot FILE --out DIR`: the paper's figures (8–17) of a recording as PNG and SVG; with
//! `--eval RESULTS.json` instead, the capture-iteration histograms of a `swarm eval --compare
//! --json` file and its table as DIR/compare.md. Each written file's path is printed.
//!
//! Exit codes: 0 drawn; 2 for a missing input, an input that is not a recording (or not a
//! comparison), or one with nothing to draw; 1 when a figure cannot be drawn or written.

use crate::failure::CliError;
use hfc_core::sim::compare::{CompareReport, markdown_table};
use hfc_plot::PlotError;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The recording to draw the paper's figures of.
    #[arg(required_unless_present = "eval", conflicts_with = "eval")]
    file: Option<PathBuf>,
    /// A `swarm eval --compare --json` file: draw its capture-iteration histograms instead
    /// (and write its table as DIR/compare.md).
    #[arg(long, value_name = "RESULTS.json")]
    eval: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "plots")]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let files = match (&args.eval, &args.file) {
        (Some(results), _) => comparison(results, &args.out)?,
        (None, Some(file)) => recording(file, &args.out)?,
        (None, None) => Vec::new(),
    };
    for f in &files {
        println!("{}", f.display());
    }
    Ok(())
}

/// The figures of one recording.
fn recording(file: &Path, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    let rec = hfc_record::read(file)?;
    for w in &rec.warnings {
        eprintln!("swarm plot: warning: {w}");
    }
    Ok(hfc_plot::figures::plot_recording(&rec, out)?)
}

/// The histograms of a comparison, and its table as markdown beside them.
fn comparison(results: &Path, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    let text = std::fs::read_to_string(results).map_err(|e| PlotError::Io {
        path: results.to_path_buf(),
        source: e,
    })?;
    let report: CompareReport = serde_json::from_str(&text).map_err(|e| PlotError::Input {
        path: results.to_path_buf(),
        message: format!("not a `swarm eval --compare --json` file: {e}"),
    })?;
    let mut files = hfc_plot::histogram::plot_comparison(&report, out)?;
    // The table beside the figure, as markdown, with the command that made the numbers.
    let command = format!(
        "swarm eval --compare --episodes {} --seed {}{}",
        report.episodes,
        report.seed,
        if report.scenario == "random" {
            String::new()
        } else {
            format!(" --scenario {}", report.scenario)
        }
    );
    let md = out.join("compare.md");
    hfc_core::persist::atomic_write(&md, markdown_table(&report, &command).as_bytes())?;
    files.push(md);
    Ok(files)
}
