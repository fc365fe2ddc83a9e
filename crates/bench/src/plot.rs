//! The plots of `BENCHMARKS.md`, rendered with plotters from merged benchmark results: the
//! fan-out round trip against the swarm size, and the one-way latency against the payload
//! size, both on log-log axes, one colour per transport (thick: p50, thin: p99).
//!
//! Text is drawn with the DejaVu font compiled into the binary, so rendering needs no system
//! fonts. Nothing is plotted that is not in the results given.

use super::ipc::IpcResult;
use super::payload::PayloadResult;
use super::{BenchError, Transport};
use plotters::prelude::*;
use std::path::Path;

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn colour(t: Transport) -> RGBColor {
    match t {
        Transport::Iceoryx2 => RGBColor(0, 114, 178),
        Transport::Iceoryx2Poll => RGBColor(86, 180, 233),
        Transport::Uds => RGBColor(213, 94, 0),
        Transport::Tcp => RGBColor(204, 121, 167),
    }
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> BenchError {
    BenchError::Report(format!("plot {}: {e}", path.display()))
}

/// One series: a transport's (x, p50) and (x, p99) points.
struct Series {
    transport: Transport,
    p50: Vec<(f64, f64)>,
    p99: Vec<(f64, f64)>,
}

fn draw(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
    x_label: &dyn Fn(&f64) -> String,
) -> Result<(), BenchError> {
    register_font();
    let points = series.iter().flat_map(|s| s.p50.iter().chain(&s.p99));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in points {
        if x > 0.0 && y > 0.0 {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        return Err(plot_err(path, "nothing to plot"));
    }
    // Drawn in memory, then encoded and written atomically: a plot file is never half-written.
    const SIZE: (u32, u32) = (900, 560);
    let mut rgb = vec![0u8; SIZE.0 as usize * SIZE.1 as usize * 3];
    let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (x0 / 1.3..x1 * 1.3).log_scale(),
            (y0 / 1.5..y1 * 1.5).log_scale(),
        )
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(x_label)
        .y_label_formatter(&|y| {
            if *y >= 10.0 {
                format!("{y:.0}")
            } else {
                format!("{y:.1}")
            }
        })
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for s in series {
        let c = colour(s.transport);
        chart
            .draw_series(LineSeries::new(s.p50.clone(), c.stroke_width(3)))
            .map_err(|e| plot_err(path, e))?
            .label(format!("{} p50", s.transport.name()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
        chart
            .draw_series(s.p50.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(|e| plot_err(path, e))?;
        chart
            .draw_series(LineSeries::new(s.p99.clone(), c.stroke_width(1)))
            .map_err(|e| plot_err(path, e))?
            .label(format!("{} p99", s.transport.name()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(1)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    drop(chart);
    drop(root);
    let png = hfc_plot::encode_png(&rgb, SIZE).map_err(|e| plot_err(path, e))?;
    hfc_core::persist::atomic_write(path, &png).map_err(|e| plot_err(path, e))
}

/// Fan-out round trip (p50, p99) against N, one line per transport.
pub fn latency_vs_hunters(path: &Path, rows: &[IpcResult]) -> Result<(), BenchError> {
    let series: Vec<Series> = Transport::ALL
        .into_iter()
        .filter_map(|t| {
            let mut mine: Vec<&IpcResult> = rows.iter().filter(|r| r.transport == t).collect();
            mine.sort_by_key(|r| r.hunters);
            (!mine.is_empty()).then(|| Series {
                transport: t,
                p50: mine
                    .iter()
                    .map(|r| (r.hunters as f64, r.round_trip.p50_us))
                    .collect(),
                p99: mine
                    .iter()
                    .map(|r| (r.hunters as f64, r.round_trip.p99_us))
                    .collect(),
            })
        })
        .collect();
    draw(
        path,
        "Tick round trip: world → N robot processes → world",
        "robots N (processes)",
        "round trip, µs",
        &series,
        &|x| format!("{x:.0}"),
    )
}

/// One-way latency (p50, p99) against payload size, one line per transport.
pub fn latency_vs_payload(path: &Path, rows: &[PayloadResult]) -> Result<(), BenchError> {
    let series: Vec<Series> = Transport::ALL
        .into_iter()
        .filter_map(|t| {
            let mut mine: Vec<&PayloadResult> = rows.iter().filter(|r| r.transport == t).collect();
            mine.sort_by_key(|r| r.payload_bytes);
            (!mine.is_empty()).then(|| Series {
                transport: t,
                p50: mine
                    .iter()
                    .map(|r| (r.payload_bytes as f64, r.one_way.p50_us))
                    .collect(),
                p99: mine
                    .iter()
                    .map(|r| (r.payload_bytes as f64, r.one_way.p99_us))
                    .collect(),
            })
        })
        .collect();
    draw(
        path,
        "One-way latency against payload size",
        "payload",
        "one way, µs",
        &series,
        &|x| short_bytes(*x),
    )
}

/// An axis label for a byte count: `64 B`, `9.8 KiB`, `4 MiB`.
fn short_bytes(x: f64) -> String {
    let scaled = |v: f64, unit: &str| {
        if v >= 10.0 || (v - v.round()).abs() < 0.05 {
            format!("{v:.0} {unit}")
        } else {
            format!("{v:.1} {unit}")
        }
    };
    if x >= 1024.0 * 1024.0 {
        scaled(x / (1024.0 * 1024.0), "MiB")
    } else if x >= 1024.0 {
        scaled(x / 1024.0, "KiB")
    } else {
        format!("{x:.0} B")
    }
}
