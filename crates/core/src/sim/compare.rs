//! The comparison table: the same seeds S..S+N for every strategy with every planner, each
//! row an [`EvalReport`] (capture rate with its 95 % Wilson interval, capture iteration
//! median and p90, collisions per hunt, mean path length, wall time) plus every hunt's
//! capture iteration (for histograms).
//!
//! A planner that cannot run here (e.g. `maddpg` without its policy file) is skipped with a
//! note naming why, never silently. Rows are in the fixed order of `StrategyKind::ALL` ×
//! `PlannerKind::ALL`, so the table of a seed range never depends on scheduling.

//!
//! [`compare_suite`] runs every strategy with the configured planner on each family of a
//! suite ([`Suite::Hard`]: the paper's walk, evaders at three speeds, noisy and dropping
//! sensors, 8 hunters against 2 targets), one table per family.

use super::SimError;
use super::eval::{EvalReport, evaluate};
use crate::config::{Config, PlannerKind, StrategyKind, TargetBehaviour};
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
    /// Targets per hunt (`target.count`).
    #[serde(default = "one")]
    pub targets: usize,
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
        targets: base.target.count as usize,
        rows,
        skipped,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

/// A documented set of hunt families for `swarm eval --compare --suite`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    /// Issue 20's harder hunts, one factor changed from the paper's hunt at a time: `walk`
    /// (the paper), `evade-0.8` / `evade-1.0` / `evade-1.2` (an evader at that multiple of
    /// the hunters' speed), `noise-0.5` (the walk, sensed distance noise σ = 0.5 m) and
    /// `dropout-0.3` (the walk, 30 % of readings missing) and `8-vs-2` (the walk, 8 hunters
    /// against 2 targets).
    Hard,
}

/// One family of a suite: its name and its configuration.
#[derive(Debug, Clone)]
pub struct Family {
    pub name: String,
    pub config: Config,
}

impl Suite {
    /// The families of the suite, each the base configuration with one change.
    pub fn families(self, base: &Config) -> Vec<Family> {
        let family = |name: &str, change: &dyn Fn(&mut Config)| {
            let mut config = base.clone();
            change(&mut config);
            Family {
                name: name.into(),
                config,
            }
        };
        let evade = |speed: f32| {
            move |c: &mut Config| {
                c.target.behaviour = TargetBehaviour::Evade;
                c.target.speed = speed;
            }
        };
        match self {
            Suite::Hard => vec![
                family("walk", &|c| c.target.behaviour = TargetBehaviour::Walk),
                family("evade-0.8", &evade(0.8)),
                family("evade-1.0", &evade(1.0)),
                family("evade-1.2", &evade(1.2)),
                family("noise-0.5", &|c| {
                    c.target.behaviour = TargetBehaviour::Walk;
                    c.sensing.noise_std = 0.5;
                }),
                family("dropout-0.3", &|c| {
                    c.target.behaviour = TargetBehaviour::Walk;
                    c.sensing.dropout = 0.3;
                }),
                family("8-vs-2", &|c| {
                    c.target.behaviour = TargetBehaviour::Walk;
                    c.hunters = 8;
                    c.target.count = 2;
                }),
            ],
        }
    }
}

/// One family's table of a suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyReport {
    pub family: String,
    #[serde(flatten)]
    pub compare: CompareReport,
}

/// A whole suite, as `swarm eval --compare --suite S --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuiteReport {
    pub families: Vec<FamilyReport>,
    /// Total wall time of the suite, s.
    pub wall_time_s: f64,
}

/// Every strategy with `base`'s planner, on seeds `seed..seed + episodes` of every family
/// of `suite`; `progress` is told each family and method before it starts.
pub fn compare_suite(
    base: &Config,
    suite: Suite,
    seed: u64,
    episodes: u64,
    threads: usize,
    progress: &(dyn Fn(&str) + Sync),
    per_hunt: &(dyn Fn(u64) + Sync),
) -> Result<SuiteReport, SimError> {
    let start = std::time::Instant::now();
    let mut families = Vec::new();
    for f in suite.families(base) {
        f.config.validate()?;
        let t0 = std::time::Instant::now();
        let mut rows = Vec::new();
        let mut skipped = Vec::new();
        let mut cfg = f.config.clone();
        for strategy in StrategyKind::ALL {
            cfg.strategy = strategy;
            if let Err(e) = cfg.validate() {
                skipped.push(format!("{}: {e}", strategy.name()));
                continue;
            }
            progress(&format!("{} {}", f.name, strategy.name()));
            let (report, runs) = evaluate(&cfg, seed, episodes, threads, per_hunt)?;
            rows.push(CompareRow {
                report,
                capture_iterations: runs.iter().map(|r| r.capture_iteration).collect(),
            });
        }
        families.push(FamilyReport {
            family: f.name,
            compare: CompareReport {
                episodes,
                seed,
                scenario: base.scenario.name().into(),
                hunters: cfg.hunters,
                targets: cfg.target.count as usize,
                rows,
                skipped,
                wall_time_s: t0.elapsed().as_secs_f64(),
            },
        });
    }
    Ok(SuiteReport {
        families,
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

fn one() -> usize {
    1
}

/// The table as GitHub markdown, with the command that made it.
pub fn markdown_table(c: &CompareReport, command: &str) -> String {
    let against = if c.targets > 1 {
        format!(" against {} targets", c.targets)
    } else {
        String::new()
    };
    let mut out = format!(
        "`{command}` — {} hunts per method (seeds {}..{}), {} hunters{against}, scenario {}:\n\n",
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

    #[test]
    fn the_hard_suite_changes_one_factor_per_family() {
        let base = Config::default();
        let fams = Suite::Hard.families(&base);
        let names: Vec<&str> = fams.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "walk",
                "evade-0.8",
                "evade-1.0",
                "evade-1.2",
                "noise-0.5",
                "dropout-0.3",
                "8-vs-2"
            ]
        );
        assert_eq!(fams[0].config, base);
        assert_eq!(fams[2].config.target.behaviour, TargetBehaviour::Evade);
        assert_eq!(fams[3].config.target.speed, 1.2);
        assert_eq!(fams[5].config.sensing.dropout, 0.3);
        assert_eq!(
            (fams[6].config.hunters, fams[6].config.target.count),
            (8, 2)
        );
        let mut small = base.clone();
        small.planner = PlannerKind::Straight;
        small.world.max_iterations = 20;
        let r = compare_suite(&small, Suite::Hard, 0, 2, 1, &|_| {}, &|_| {}).expect("suite");
        assert_eq!(r.families.len(), 7);
        for f in &r.families {
            assert_eq!(f.compare.rows.len(), StrategyKind::ALL.len());
        }
    }
}
