//! The comparison table: the same seeds S..S+N for every strategy with every planner, each
//! row an [`EvalReport`] (capture rate with its 95 % Wilson interval, capture iteration
//! median and p90, collisions per hunt, mean path length, wall time) plus every hunt's
//! capture iteration (for histograms).
//!
//! A planner that cannot run here (e.g. `maddpg` without its policy file) is skipped with a
//! note naming why, never silently. Rows are in the fixed order of `StrategyKind::ALL` ×
//! `PlannerKind::ALL`, so the table of a seed range never depends on scheduling.

use super::SimError;
use super::eval::{EvalReport, evaluate};
use crate::config::{Config, PlannerKind, StrategyKind};
use serde::{Deserialize, Serialize};

/// One method's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    #[serde(flatten)]
    pub report: EvalReport,
    /// Per hunt (seed order): the capture iteration, or null when not captured.
    pub capture_iterations: Vec<Option<u32>>,
}

/// The whole comparison, as `swarm eval --compare --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareReport {
    pub episodes: u64,
    pub seed: u64,
    pub scenario: String,
    pub hunters: usize,
    pub rows: Vec<CompareRow>,
    /// Methods that could not run, with the reason.
    pub skipped: Vec<String>,
    /// Total wall time of the comparison, s.
    pub wall_time_s: f64,
}

/// Run every strategy × planner on seeds `seed..seed + episodes`; `progress` is told each
/// method's name before it starts.
pub fn compare(
    base: &Config,
    seed: u64,
    episodes: u64,
    threads: usize,
    progress: &(dyn Fn(&str) + Sync),
    per_hunt: &(dyn Fn(u64) + Sync),
) -> Result<CompareReport, SimError> {
    base.validate()?;
    let start = std::time::Instant::now();
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for planner in PlannerKind::ALL {
        let mut cfg = base.clone();
        cfg.planner = planner;
        if let Err(e) = cfg.validate() {
            skipped.push(format!("planner {}: {e}", planner.name()));
            continue;
        }
        for strategy in StrategyKind::ALL {
            cfg.strategy = strategy;
            if let Err(e) = cfg.validate() {
                skipped.push(format!("{} + {}: {e}", strategy.name(), planner.name()));
                continue;
            }
            progress(&format!("{} + {}", strategy.name(), planner.name()));
            let (report, runs) = evaluate(&cfg, seed, episodes, threads, per_hunt)?;
            rows.push(CompareRow {
                report,
                capture_iterations: runs.iter().map(|r| r.capture_iteration).collect(),
            });
        }
    }
    Ok(CompareReport {
        episodes,
        seed,
        scenario: base.scenario.name().into(),
        hunters: base.hunters,
        rows,
        skipped,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.1}"))
}

const HEADERS: [&str; 9] = [
    "strategy",
    "planner",
    "capture rate",
    "95 % CI",
    "iter. median",
    "iter. p90",
    "collisions/hunt",
    "path length (m)",
    "wall time (s)",
];

fn cells(r: &EvalReport) -> [String; 9] {
    [
        r.strategy.clone(),
        r.planner.clone(),
        format!("{:.1} %", 100.0 * r.capture_rate),
        format!(
            "{:.1}–{:.1} %",
            100.0 * r.capture_rate_ci95[0],
            100.0 * r.capture_rate_ci95[1]
        ),
        opt(r.capture_iteration_median),
        opt(r.capture_iteration_p90),
        format!("{:.2}", r.collisions_per_hunt),
        format!("{:.2}", r.path_length_mean),
        format!("{:.2}", r.wall_time_s),
    ]
}

/// The table as aligned text for a terminal.
pub fn text_table(c: &CompareReport) -> String {
    let rows: Vec<[String; 9]> = c.rows.iter().map(|r| cells(&r.report)).collect();
    let mut width: Vec<usize> = HEADERS.iter().map(|h| h.chars().count()).collect();
    for r in &rows {
        for (w, cell) in width.iter_mut().zip(r) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&width)
            .enumerate()
            .map(|(k, (s, w))| {
                let pad = w - s.chars().count();
                if k < 2 {
                    format!("{s}{}", " ".repeat(pad))
                } else {
                    format!("{}{s}", " ".repeat(pad))
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
    };
    let mut out = format!(
        "{} hunts per method (seeds {}..{}) · {} hunters · scenario {}\n",
        c.episodes,
        c.seed,
        c.seed + c.episodes,
        c.hunters,
        c.scenario
    );
    out += &line(&HEADERS.map(String::from));
    out.push('\n');
    for r in &rows {
        out += &line(r);
        out.push('\n');
    }
    for s in &c.skipped {
        out += &format!("skipped: {s}\n");
    }
    out
}

/// The table as GitHub markdown, with the command that made it.
pub fn markdown_table(c: &CompareReport, command: &str) -> String {
    let mut out = format!(
        "`{command}` — {} hunts per method (seeds {}..{}), {} hunters, scenario {}:\n\n",
        c.episodes,
        c.seed,
        c.seed + c.episodes,
        c.hunters,
        c.scenario
    );
    out += &format!("| {} |\n", HEADERS.join(" | "));
    out += &format!(
        "|{}\n",
        HEADERS
            .iter()
            .enumerate()
            .map(|(k, _)| if k < 2 { "---|" } else { "---:|" })
            .collect::<String>()
    );
    for r in &c.rows {
        out += &format!("| {} |\n", cells(&r.report).join(" | "));
    }
    for s in &c.skipped {
        out += &format!("\nSkipped: {s}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_runnable_method_gets_a_row_in_fixed_order() {
        let c = compare(&Config::default(), 0, 3, 1, &|_| {}, &|_| {}).expect("compare");
        // straight and apf always run; a planner that cannot run here is skipped whole.
        assert!(
            c.rows.len() >= 2 * StrategyKind::ALL.len(),
            "{:?}",
            c.skipped
        );
        assert_eq!(c.rows.len() % StrategyKind::ALL.len(), 0);
        assert_eq!(c.rows[0].report.strategy, "hfc");
        assert_eq!(c.rows[0].report.planner, "straight");
        for r in &c.rows {
            assert_eq!(r.capture_iterations.len(), 3);
            assert_eq!(
                r.capture_iterations.iter().filter(|c| c.is_some()).count() as u64,
                r.report.captured
            );
        }
        let md = markdown_table(&c, "swarm eval --compare --episodes 3");
        assert_eq!(md.matches("\n| ").count(), c.rows.len() + 1);
        assert!(text_table(&c).contains("greedy-oracle"));
    }
}
