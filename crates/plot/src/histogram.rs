//! Histograms of capture iterations per method, from a comparison
//! (`swarm eval --compare --json`): one panel per strategy × planner on a shared x axis, the
//! hunts not captured counted in the caption of their panel.

use super::{DrawResult, FONT, Figure, PlotError, palette, render};
use hfc_core::sim::compare::CompareReport;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The file name (without extension) of the histogram figure.
pub const HISTOGRAM_NAME: &str = "eval_capture_iterations";

struct Histograms<'a> {
    report: &'a CompareReport,
}

impl Figure for Histograms<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = &self.report.rows;
        let cols = 5usize.min(rows.len()).max(1);
        let lines = rows.len().div_ceil(cols).max(1);
        let root = root.titled(
            &format!(
                "Capture iteration per method — {} hunts each (seeds {}..{})",
                self.report.episodes,
                self.report.seed,
                self.report.seed + self.report.episodes
            ),
            (FONT, 22),
        )?;
        let max_it = rows
            .iter()
            .flat_map(|r| r.capture_iterations.iter().flatten())
            .copied()
            .max()
            .unwrap_or(1)
            .max(1);
        let bin = (max_it as f64 / 30.0).ceil().max(1.0) as u32;
        let bins = max_it / bin + 1;
        let counts: Vec<Vec<u32>> = rows
            .iter()
            .map(|r| {
                let mut c = vec![0u32; bins as usize];
                for it in r.capture_iterations.iter().flatten() {
                    c[(*it / bin) as usize] += 1;
                }
                c
            })
            .collect();
        let y_max = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
        let panels = root.split_evenly((lines, cols));
        for (k, (panel, row)) in panels.iter().zip(rows).enumerate() {
            let r = &row.report;
            let missed = row
                .capture_iterations
                .iter()
                .filter(|c| c.is_none())
                .count();
            let title = format!(
                "{} + {} ({:.0} %{})",
                r.strategy,
                r.planner,
                100.0 * r.capture_rate,
                if missed > 0 {
                    format!(", {missed} missed")
                } else {
                    String::new()
                }
            );
            let mut chart = ChartBuilder::on(panel)
                .caption(title, (FONT, 13))
                .margin(6)
                .x_label_area_size(22)
                .y_label_area_size(34)
                .build_cartesian_2d(0f64..(bins * bin) as f64, 0f64..y_max)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .label_style((FONT, 10))
                .x_labels(4)
                .y_labels(4)
                .draw()?;
            let c = palette::robot(k);
            let color = RGBColor(c.0, c.1, c.2);
            chart.draw_series(counts[k].iter().enumerate().map(|(b, n)| {
                let x0 = (b as u32 * bin) as f64;
                Rectangle::new([(x0, 0.0), (x0 + bin as f64, *n as f64)], color.filled())
            }))?;
        }
        Ok(())
    }
}

/// Draw the histograms of `report` into `out`; returns the files written.
pub fn plot_comparison(report: &CompareReport, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if report.rows.is_empty() {
        return Err(PlotError::Empty("the comparison has no rows".into()));
    }
    super::ensure_dir(out)?;
    let lines = report.rows.len().div_ceil(5).max(1) as u32;
    render(
        out,
        HISTOGRAM_NAME,
        (1400, 120 + 260 * lines),
        &Histograms { report },
    )
}
