//! `swarm plot FILE --out DIR`: the paper's figures (8–17) of a recording as PNG and SVG; with
//! `--eval RESULTS.json` instead, the capture-iteration histograms of a `swarm eval --compare
//! --json` file and its table as DIR/compare.md; with `--train REPORT.json`, the learning
//! curves of a `swarm train --json` report (every candidate's score on the selection episodes
//! against updates, by agent, the baselines and the shipped candidate) as
//! DIR/planner_learning.png; with `--online CURVE.json`, the curve of an online training run
//! written by `scripts/online_curve.sh` (each agent's actor snapshot scored by `swarm eval
//! planner` against the trainer's updates, apf and straight as lines) as
//! DIR/online_learning.png. Each written file's path is printed.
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
    #[arg(required_unless_present_any = ["eval", "train", "online"],
          conflicts_with_all = ["eval", "train", "online"])]
    file: Option<PathBuf>,
    /// A `swarm eval --compare --json` file: draw its capture-iteration histograms instead
    /// (and write its table as DIR/compare.md).
    #[arg(long, value_name = "RESULTS.json")]
    eval: Option<PathBuf>,
    /// A `swarm train --json` report: draw its learning curves instead.
    #[arg(long, value_name = "REPORT.json", conflicts_with = "eval")]
    train: Option<PathBuf>,
    /// A `scripts/online_curve.sh` curve (`online_curve.json`): draw the online run's
    /// learning curve instead.
    #[arg(long, value_name = "CURVE.json", conflicts_with_all = ["eval", "train"])]
    online: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "plots")]
    out: PathBuf,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let files = match (&args.eval, &args.train, &args.online, &args.file) {
        (Some(results), _, _, _) => comparison(results, &args.out)?,
        (None, Some(report), _, _) => learning(report, &args.out)?,
        (None, None, Some(curve), _) => online(curve, &args.out)?,
        (None, None, None, Some(file)) => recording(file, &args.out)?,
        (None, None, None, None) => Vec::new(),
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

/// The parts of a `swarm train --json` report the learning curves need.
#[derive(serde::Deserialize)]
struct TrainCurves {
    seed: u64,
    candidates: Vec<hfc_learn::Candidate>,
    selection: SelectionPart,
}

#[derive(serde::Deserialize)]
struct SelectionPart {
    chosen: hfc_learn::Candidate,
    straight: (f64, f64),
    apf: (f64, f64),
}

/// The learning curves of a training report.
fn learning(report: &Path, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    use hfc_plot::curves::{Baseline, Curves, Series, plot_curves};
    let text = std::fs::read_to_string(report).map_err(|e| PlotError::Io {
        path: report.to_path_buf(),
        source: e,
    })?;
    let r: TrainCurves = serde_json::from_str(&text).map_err(|e| PlotError::Input {
        path: report.to_path_buf(),
        message: format!("not a `swarm train --json` report: {e}"),
    })?;
    let agents = r.candidates.iter().map(|c| c.agent + 1).max().unwrap_or(0);
    let series = (0..agents)
        .map(|a| Series {
            // One agent: a shared learner's single actor (`train.learner.shared`).
            label: if agents == 1 {
                "shared actor".to_string()
            } else {
                format!("agent {a}")
            },
            points: r
                .candidates
                .iter()
                .filter(|c| c.agent == a)
                .map(|c| (c.updates as f64, c.success_rate, c.contacts_per_episode))
                .collect(),
        })
        .collect();
    let c = &r.selection.chosen;
    let curves = Curves {
        title: format!(
            "swarm train --seed {}: each agent's actor on the selection episodes",
            r.seed
        ),
        x_label: "updates".into(),
        series,
        baselines: vec![
            Baseline {
                label: "straight".into(),
                success: r.selection.straight.0,
                contacts: r.selection.straight.1,
            },
            Baseline {
                label: "apf".into(),
                success: r.selection.apf.0,
                contacts: r.selection.apf.1,
            },
        ],
        marked: Some((c.updates as f64, c.success_rate, c.contacts_per_episode)),
    };
    Ok(plot_curves(&curves, out, "planner_learning")?)
}

/// The parts of `scripts/online_curve.sh`'s `online_curve.json` the figure needs.
#[derive(serde::Deserialize)]
struct OnlineCurve {
    seed: u64,
    minutes: u64,
    eval: String,
    baselines: OnlineBaselines,
    points: Vec<OnlinePoint>,
}

#[derive(serde::Deserialize)]
struct OnlineBaselines {
    apf: OnlineScore,
    straight: OnlineScore,
}

#[derive(serde::Deserialize)]
struct OnlineScore {
    success: f64,
    contacts: f64,
}

#[derive(serde::Deserialize)]
struct OnlinePoint {
    agent: usize,
    updates: u64,
    success: f64,
    contacts: f64,
}

/// The learning curve of an online training run.
fn online(curve: &Path, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    use hfc_plot::curves::{Baseline, Curves, Series, plot_curves};
    let text = std::fs::read_to_string(curve).map_err(|e| PlotError::Io {
        path: curve.to_path_buf(),
        source: e,
    })?;
    let c: OnlineCurve = serde_json::from_str(&text).map_err(|e| PlotError::Input {
        path: curve.to_path_buf(),
        message: format!("not an `online_curve.json` of scripts/online_curve.sh: {e}"),
    })?;
    if c.points.is_empty() {
        return Err(PlotError::Input {
            path: curve.to_path_buf(),
            message: "it has no points".into(),
        }
        .into());
    }
    let agents = c.points.iter().map(|p| p.agent + 1).max().unwrap_or(0);
    let series = (0..agents)
        .map(|a| {
            let mut points: Vec<(f64, f64, f64)> = c
                .points
                .iter()
                .filter(|p| p.agent == a)
                .map(|p| (p.updates as f64, p.success, p.contacts))
                .collect();
            points.sort_by(|x, y| x.0.total_cmp(&y.0));
            Series {
                label: format!("agent {a}"),
                points,
            }
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    let base = |label: &str, s: &OnlineScore| Baseline {
        label: label.into(),
        success: s.success,
        contacts: s.contacts,
    };
    let curves = Curves {
        title: format!(
            "swarm-launch --train, {} min, seed {}: {}",
            c.minutes, c.seed, c.eval
        ),
        x_label: "trainer updates".into(),
        series,
        baselines: vec![
            base("straight", &c.baselines.straight),
            base("apf", &c.baselines.apf),
        ],
        marked: None,
    };
    Ok(plot_curves(&curves, out, "online_learning")?)
}
