//! Learning curves of the planner: success rate and contacts per episode against updates,
//! one line per series (e.g. each agent's actor as scored during `swarm train`, or the
//! trainer checkpoints of an online run), with the baselines as horizontal lines, in two
//! panels sharing the x axis.

use super::{DrawResult, FONT, Figure, PlotError, palette, render};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One line: its label and its points (updates, success rate in [0, 1], contacts per episode).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points, in x order.
    pub points: Vec<(f64, f64, f64)>,
}

/// A baseline drawn as a horizontal line in both panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// Legend label.
    pub label: String,
    /// Success rate in [0, 1].
    pub success: f64,
    /// Contacts per episode.
    pub contacts: f64,
}

/// A learning-curve figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    /// Figure title.
    pub title: String,
    /// The x axis label.
    pub x_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// The horizontal lines.
    pub baselines: Vec<Baseline>,
    /// A point to mark with a ring (x, success, contacts), e.g. the shipped candidate.
    pub marked: Option<(f64, f64, f64)>,
}

impl Figure for Curves {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, (FONT, 20))?;
        let (top, bottom) = root.split_vertically(root.dim_in_pixel().1 / 2);
        let pts = || self.series.iter().flat_map(|s| s.points.iter());
        let x_max = pts().map(|p| p.0).fold(1.0f64, f64::max);
        let c_max = pts()
            .map(|p| p.2)
            .chain(self.baselines.iter().map(|b| b.contacts))
            .fold(0.1f64, f64::max)
            * 1.1;
        let panels: [(&DrawingArea<DB, Shift>, &str, f64, bool); 2] = [
            (&top, "success rate (%)", 100.0, true),
            (&bottom, "contacts per episode", c_max, false),
        ];
        for (area, y_label, y_max, success) in panels {
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(48)
                .build_cartesian_2d(0f64..x_max * 1.02, 0f64..y_max)?;
            chart
                .configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(y_label)
                .label_style((FONT, 12))
                .draw()?;
            let y = |p: &(f64, f64, f64)| if success { 100.0 * p.1 } else { p.2 };
            for (k, b) in self.baselines.iter().enumerate() {
                let v = if success {
                    100.0 * b.success
                } else {
                    b.contacts
                };
                let shade = [BLACK.mix(0.55), RGBColor(200, 40, 40).mix(0.7)][k % 2];
                chart
                    .draw_series(LineSeries::new(
                        [(0.0, v), (x_max * 1.02, v)],
                        shade.stroke_width(2),
                    ))?
                    .label(format!("{} ({v:.2})", b.label))
                    .legend(move |(x, yy)| {
                        PathElement::new([(x, yy), (x + 16, yy)], shade.stroke_width(2))
                    });
            }
            for (k, s) in self.series.iter().enumerate() {
                let c = palette::robot(k);
                let color = RGBColor(c.0, c.1, c.2);
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().map(|p| (p.0, y(p))),
                        color.stroke_width(2),
                    ))?
                    .label(s.label.clone())
                    .legend(move |(x, yy)| {
                        PathElement::new([(x, yy), (x + 16, yy)], color.stroke_width(2))
                    });
                chart.draw_series(
                    s.points
                        .iter()
                        .map(|p| Circle::new((p.0, y(p)), 2, color.filled())),
                )?;
            }
            if let Some(m) = self.marked {
                chart.draw_series(std::iter::once(Circle::new(
                    (m.0, y(&m)),
                    7,
                    BLACK.stroke_width(2),
                )))?;
            }
            chart
                .configure_series_labels()
                .label_font((FONT, 11))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .position(if success {
                    SeriesLabelPosition::LowerRight
                } else {
                    SeriesLabelPosition::UpperRight
                })
                .draw()?;
        }
        Ok(())
    }
}

/// Draws `curves` into `out/NAME.png` and `.svg`; returns the files written.
pub fn plot_curves(curves: &Curves, out: &Path, name: &str) -> Result<Vec<PathBuf>, PlotError> {
    if curves.series.iter().all(|s| s.points.is_empty()) {
        return Err(PlotError::Empty("the learning curve has no points".into()));
    }
    super::ensure_dir(out)?;
    render(out, name, (960, 720), curves)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_both_files_and_refuses_an_empty_curve() {
        let dir = tempfile::tempdir().unwrap();
        let curves = Curves {
            title: "t".into(),
            x_label: "updates".into(),
            series: vec![Series {
                label: "agent 0".into(),
                points: vec![(100.0, 0.5, 1.0), (200.0, 0.7, 0.5)],
            }],
            baselines: vec![Baseline {
                label: "apf".into(),
                success: 0.4,
                contacts: 0.3,
            }],
            marked: Some((200.0, 0.7, 0.5)),
        };
        let files = plot_curves(&curves, dir.path(), "c").unwrap();
        assert_eq!(files.len(), 2);
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(crate::png_size(&png), Some((960, 720)));
        let empty = Curves {
            series: vec![],
            ..curves
        };
        assert!(plot_curves(&empty, dir.path(), "e").is_err());
    }
}
