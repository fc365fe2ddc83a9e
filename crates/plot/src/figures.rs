//! The paper's figures for one recorded run: initial positions (Fig. 8), the target's path
//! (Fig. 9), all paths with the obstacles (Fig. 10), the capture moment (Fig. 11), the
//! leader's cost per iteration (Fig. 12), each robot's path (Figs. 13–16) and every robot's
//! cost per iteration (Fig. 17).
//!
//! A hunt of several targets draws every target's path in its own colour and rings each
//! capture with its iteration (Figs. 9–11); the costs are to the target in focus.
//!
//! The cost is the paper's: the distance from a robot to the target (what Fig. 12 shows
//! falling to zero), computed here from the recorded true positions — a figure may know what
//! no robot knows. Paths are coloured by the role the robot reported at each tick.

use super::{CHART_SIZE, DrawResult, FONT, Figure, MAP_SIZE, PlotError, palette, render};
use glam::Vec2;
use hfc_core::hfc::Role;
use hfc_core::world::map::ObstacleShape;
use hfc_record::messages::EventKind;
use hfc_record::{Frame, Recording};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Per robot, per frame: pose, role, alive.
fn tracks(rec: &Recording) -> Vec<Vec<(Vec2, Role, bool)>> {
    let n = rec.config.hunters;
    let mut out = vec![Vec::with_capacity(rec.frames.len()); n];
    let mut role = vec![Role::None; n];
    for f in &rec.frames {
        if let Some(r) = &f.robots {
            for d in &r.robots {
                if d.id < n {
                    role[d.id] = d.role;
                }
            }
        }
        for (i, s) in f.world.slots.iter().enumerate().take(n) {
            out[i].push((s.pose, role[i], s.alive));
        }
    }
    out
}

/// The frames that start an iteration (the target has just moved).
fn iteration_starts(rec: &Recording) -> Vec<&Frame> {
    rec.frames
        .iter()
        .filter(|f| f.world.tick_in_iteration == 0)
        .collect()
}

/// The target in focus at a frame (the only target of a hunt of one).
fn target_at(f: &Frame) -> Option<Vec2> {
    f.target.as_ref().map(|t| t.position)
}

/// The number of targets of the recorded hunt (1 for one, or for a recording before format
/// 3, which held the target in focus only).
fn target_count(rec: &Recording) -> usize {
    rec.frames
        .iter()
        .rev()
        .find_map(|f| f.target.as_ref())
        .map_or(1, |t| t.targets.len().max(1))
}

/// Target `k`'s position at a frame: its own with several, the one in focus for one.
fn target_k_at(f: &Frame, k: usize) -> Option<Vec2> {
    let t = f.target.as_ref()?;
    if t.targets.is_empty() {
        (k == 0).then_some(t.position)
    } else {
        t.targets.get(k).map(|p| p.position)
    }
}

/// The captures of a hunt of several targets: (target, where, iteration), from the last
/// frame (a captured target stays where it was caught). None for one target.
fn captures(rec: &Recording) -> Vec<(usize, Vec2, u32)> {
    let Some(t) = rec.frames.iter().rev().find_map(|f| f.target.as_ref()) else {
        return Vec::new();
    };
    t.targets
        .iter()
        .enumerate()
        .filter_map(|(k, p)| p.capture_iteration.map(|i| (k, p.position, i)))
        .collect()
}

/// Where robots were lost (crosses) and restarted (rings): (robot, pose, restarted).
fn fault_marks(rec: &Recording) -> Vec<(usize, Vec2, bool)> {
    let mut marks = Vec::new();
    for e in &rec.events {
        let restarted = match e.kind {
            EventKind::RobotLost => false,
            EventKind::RobotRestarted => true,
            _ => continue,
        };
        let Some(r) = e.robot else { continue };
        let frame = rec
            .frames
            .iter()
            .find(|f| f.world.tick >= e.tick)
            .or(rec.frames.last());
        if let Some(p) = frame.and_then(|f| f.world.slots.get(r)).map(|s| s.pose) {
            marks.push((r, p, restarted));
        }
    }
    marks
}

fn disc_points(c: Vec2, r: f32) -> Vec<(f32, f32)> {
    (0..48)
        .map(|k| {
            let a = std::f32::consts::TAU * k as f32 / 48.0;
            (c.x + r * a.cos(), c.y + r * a.sin())
        })
        .collect()
}

type MapChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf32, plotters::coord::types::RangedCoordf32>,
>;

/// The map chart: axes, obstacles, world border.
fn map_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    rec: &Recording,
    caption: &str,
) -> Result<MapChart<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let (w, h) = rec.world_size();
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(0f32..w, 0f32..h)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let ob = rgb(palette::OBSTACLE).mix(0.85).filled();
    if let Some(map) = &rec.map {
        for o in &map.obstacles {
            match o.shape {
                ObstacleShape::Disc { radius } => {
                    chart.draw_series(std::iter::once(Polygon::new(
                        disc_points(o.center, radius),
                        ob,
                    )))?;
                }
                ObstacleShape::Box { half_extents } => {
                    let (hx, hy) = (half_extents[0], half_extents[1]);
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [
                            (o.center.x - hx, o.center.y - hy),
                            (o.center.x + hx, o.center.y + hy),
                        ],
                        ob,
                    )))?;
                }
            }
        }
    }
    Ok(chart)
}

/// Draw one robot's path with role colours, start (square) and end (circle) marks.
fn draw_track<'a, DB: DrawingBackend + 'a>(
    chart: &mut MapChart<'a, DB>,
    track: &[(Vec2, Role, bool)],
    width: u32,
    marks: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut k = 0;
    while k + 1 < track.len() {
        let role = track[k].1;
        let alive = track[k].2;
        let mut pts = vec![(track[k].0.x, track[k].0.y)];
        while k + 1 < track.len() && track[k].1 == role && track[k].2 == alive {
            k += 1;
            pts.push((track[k].0.x, track[k].0.y));
        }
        let c = if alive {
            palette::role(role)
        } else {
            palette::LOST
        };
        chart.draw_series(std::iter::once(PathElement::new(
            pts,
            rgb(c).stroke_width(width),
        )))?;
    }
    if let (true, Some(first), Some(last)) = (marks, track.first(), track.last()) {
        let (s, e) = (first.0, last.0);
        chart.draw_series(std::iter::once(Rectangle::new(
            [(s.x - 0.18, s.y - 0.18), (s.x + 0.18, s.y + 0.18)],
            BLACK.filled(),
        )))?;
        chart.draw_series(std::iter::once(Circle::new((e.x, e.y), 5, BLACK.filled())))?;
    }
    Ok(())
}

fn draw_target_path<'a, DB: DrawingBackend + 'a>(
    chart: &mut MapChart<'a, DB>,
    rec: &Recording,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    // The line follows every tick (an evading target moves every tick, the walk once per
    // iteration); the markers stand at the iteration starts. Several targets: one path each,
    // in its own colour, and a ring with the iteration at each capture.
    let k_all = target_count(rec);
    let starts = iteration_starts(rec);
    for k in 0..k_all {
        let path: Vec<(f32, f32)> = rec
            .frames
            .iter()
            .filter_map(|f| target_k_at(f, k))
            .map(|p| (p.x, p.y))
            .collect();
        let pts: Vec<(f32, f32)> = starts
            .iter()
            .filter_map(|f| target_k_at(f, k))
            .map(|p| (p.x, p.y))
            .collect();
        let (c, label) = if k_all == 1 {
            (rgb(palette::TARGET), "target".to_string())
        } else {
            (rgb(palette::target(k)), format!("target T{}", k + 1))
        };
        chart
            .draw_series(std::iter::once(PathElement::new(path, c.stroke_width(2))))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart.draw_series(pts.iter().map(|p| TriangleMarker::new(*p, 5, c.filled())))?;
    }
    draw_captures(chart, rec)
}

/// With several targets: a ring at each capture, labelled with the target and the iteration.
fn draw_captures<'a, DB: DrawingBackend + 'a>(
    chart: &mut MapChart<'a, DB>,
    rec: &Recording,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = rec.world_size();
    for (k, p, i) in captures(rec) {
        let c = rgb(palette::target(k));
        // The label (about 5 m long at this size) stays inside the map.
        let at = (
            if p.x + 5.5 > w { p.x - 5.5 } else { p.x + 0.45 },
            if p.y + 1.2 > h { p.y - 0.9 } else { p.y + 0.75 },
        );
        chart.draw_series(std::iter::once(Circle::new(
            (p.x, p.y),
            11,
            BLACK.stroke_width(3),
        )))?;
        chart.draw_series(std::iter::once(Circle::new((p.x, p.y), 8, c.filled())))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("T{} caught, iteration {i}", k + 1),
            at,
            (FONT, 15),
        )))?;
    }
    Ok(())
}

fn draw_role_legend<'a, DB: DrawingBackend + 'a>(chart: &mut MapChart<'a, DB>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (name, role) in [
        ("leader", Role::Leader),
        ("follower", Role::Follower),
        ("antagonist", Role::Antagonist),
    ] {
        let c = rgb(palette::role(role));
        chart
            .draw_series(std::iter::empty::<PathElement<(f32, f32)>>())?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3)));
    }
    Ok(())
}

fn draw_faults<'a, DB: DrawingBackend + 'a>(
    chart: &mut MapChart<'a, DB>,
    rec: &Recording,
    only: Option<usize>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (r, p, restarted) in fault_marks(rec) {
        if only.is_some_and(|o| o != r) {
            continue;
        }
        if restarted {
            chart.draw_series(std::iter::once(Circle::new(
                (p.x, p.y),
                9,
                BLACK.stroke_width(2),
            )))?;
        } else {
            chart.draw_series(std::iter::once(Cross::new(
                (p.x, p.y),
                9,
                BLACK.stroke_width(3),
            )))?;
        }
    }
    Ok(())
}

fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut MapChart<'a, DB>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()?;
    Ok(())
}

/// Which map figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MapKind {
    Initial,
    TargetPath,
    AllPaths,
    Capture,
    Robot(usize),
}

struct MapFigure<'a> {
    rec: &'a Recording,
    kind: MapKind,
}

impl Figure for MapFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rec = self.rec;
        let tracks = tracks(rec);
        let s = rec.summary().map(|s| &s.summary);
        let several = target_count(rec) > 1;
        let caption = match self.kind {
            MapKind::Initial => "Fig. 8 — initial positions".to_string(),
            MapKind::TargetPath if several => "Fig. 9 — the targets' paths".to_string(),
            MapKind::TargetPath => "Fig. 9 — the target's path".to_string(),
            MapKind::AllPaths if several => {
                "Fig. 10 — paths of all robots and the targets".to_string()
            }
            MapKind::AllPaths => "Fig. 10 — paths of all robots and the target".to_string(),
            MapKind::Capture => match s.and_then(|s| s.capture_iteration) {
                Some(i) => format!("Fig. 11 — capture at iteration {i}"),
                None => "Fig. 11 — final positions (no capture)".to_string(),
            },
            MapKind::Robot(i) => format!("Fig. {} — path of hunter {}", 13 + i, i + 1),
        };
        let mut chart = map_chart(root, rec, &caption)?;
        match self.kind {
            MapKind::Initial => {
                if let Some(sc) = &rec.scenario {
                    for (i, p) in sc.hunters.iter().enumerate() {
                        let c = rgb(palette::robot(i));
                        chart.draw_series(std::iter::once(Circle::new(
                            (p.x, p.y),
                            7,
                            c.filled(),
                        )))?;
                        chart.draw_series(std::iter::once(Text::new(
                            format!("H{} ({:.2}, {:.2})", i + 1, p.x, p.y),
                            (p.x + 0.3, p.y + 0.3),
                            (FONT, 14),
                        )))?;
                    }
                    let t = sc.target;
                    let c = rgb(palette::TARGET);
                    chart.draw_series(std::iter::once(TriangleMarker::new(
                        (t.x, t.y),
                        9,
                        c.filled(),
                    )))?;
                    chart.draw_series(std::iter::once(Text::new(
                        format!("T ({:.2}, {:.2})", t.x, t.y),
                        (t.x + 0.3, t.y - 0.6),
                        (FONT, 14),
                    )))?;
                    // Several targets: the others where the first frame has them.
                    if let Some(first) = rec.frames.first() {
                        for k in 1..target_count(rec) {
                            let Some(t) = target_k_at(first, k) else {
                                continue;
                            };
                            let c = rgb(palette::target(k));
                            chart.draw_series(std::iter::once(TriangleMarker::new(
                                (t.x, t.y),
                                9,
                                c.filled(),
                            )))?;
                            chart.draw_series(std::iter::once(Text::new(
                                format!("T{} ({:.2}, {:.2})", k + 1, t.x, t.y),
                                (t.x + 0.3, t.y - 0.6),
                                (FONT, 14),
                            )))?;
                        }
                    }
                }
            }
            MapKind::TargetPath => {
                draw_target_path(&mut chart, rec)?;
                if let Some(sc) = &rec.scenario {
                    let t = sc.target;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(t.x - 0.18, t.y - 0.18), (t.x + 0.18, t.y + 0.18)],
                        BLACK.filled(),
                    )))?;
                }
                legend(&mut chart)?;
            }
            MapKind::AllPaths => {
                for t in &tracks {
                    draw_track(&mut chart, t, 2, true)?;
                }
                draw_target_path(&mut chart, rec)?;
                draw_faults(&mut chart, rec, None)?;
                draw_role_legend(&mut chart)?;
                legend(&mut chart)?;
            }
            MapKind::Capture => {
                let Some(last) = rec.frames.last() else {
                    return Ok(());
                };
                let radius = rec.config.capture.radius;
                let k_all = target_count(rec);
                let colour = |k: usize| {
                    rgb(if k_all == 1 {
                        palette::TARGET
                    } else {
                        palette::target(k)
                    })
                };
                // The last few iterations of each path, then the robots where they stand.
                let tail = (rec.config.world.ticks_per_iteration as usize * 3).max(1);
                let from = rec.frames.len().saturating_sub(tail);
                for k in 0..k_all {
                    if let Some(t) = target_k_at(last, k) {
                        chart.draw_series(std::iter::once(Polygon::new(
                            disc_points(t, radius),
                            colour(k).mix(0.12).filled(),
                        )))?;
                        chart.draw_series(std::iter::once(TriangleMarker::new(
                            (t.x, t.y),
                            9,
                            colour(k).filled(),
                        )))?;
                    }
                    let target_tail: Vec<(f32, f32)> = rec.frames[from..]
                        .iter()
                        .filter_map(|f| target_k_at(f, k))
                        .map(|p| (p.x, p.y))
                        .collect();
                    chart.draw_series(std::iter::once(PathElement::new(
                        target_tail,
                        colour(k).stroke_width(2),
                    )))?;
                }
                if k_all > 1 {
                    draw_captures(&mut chart, rec)?;
                }
                for (i, t) in tracks.iter().enumerate() {
                    let from = t.len().saturating_sub(tail);
                    draw_track(&mut chart, &t[from..], 2, false)?;
                    if let Some((p, role, alive)) = t.last() {
                        let c = if *alive {
                            palette::role(*role)
                        } else {
                            palette::LOST
                        };
                        chart.draw_series(std::iter::once(Circle::new(
                            (p.x, p.y),
                            8,
                            rgb(c).filled(),
                        )))?;
                        chart.draw_series(std::iter::once(Text::new(
                            format!("H{}", i + 1),
                            (p.x + 0.25, p.y + 0.25),
                            (FONT, 14),
                        )))?;
                    }
                }
                if let Some(p) = s.and_then(|s| s.capture_position) {
                    chart.draw_series(std::iter::once(Text::new(
                        format!("captured at ({:.4}, {:.4})", p[0], p[1]),
                        (0.5, 0.5),
                        (FONT, 16),
                    )))?;
                }
                draw_role_legend(&mut chart)?;
                legend(&mut chart)?;
            }
            MapKind::Robot(i) => {
                if let Some(t) = tracks.get(i) {
                    draw_track(&mut chart, t, 3, true)?;
                }
                draw_faults(&mut chart, rec, Some(i))?;
                draw_role_legend(&mut chart)?;
                legend(&mut chart)?;
            }
        }
        Ok(())
    }
}

/// Which cost figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CostKind {
    Leader,
    All,
}

struct CostFigure<'a> {
    rec: &'a Recording,
    kind: CostKind,
}

impl Figure for CostFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rec = self.rec;
        let starts = iteration_starts(rec);
        let n = rec.config.hunters;
        // cost[i][k]: robot i's distance to the target at iteration start k.
        let mut cost: Vec<Vec<(f32, f32)>> = vec![Vec::new(); n];
        let mut leader: Vec<(f32, f32)> = Vec::new();
        for f in &starts {
            let Some(t) = target_at(f) else { continue };
            let it = f.world.iteration as f32;
            for (i, s) in f.world.slots.iter().enumerate().take(n) {
                if s.alive {
                    cost[i].push((it, (s.pose - t).length()));
                }
            }
            if let Some(l) = f.world.leader.and_then(|l| f.world.slots.get(l)) {
                leader.push((it, (l.pose - t).length()));
            }
        }
        // The final frame: the cost at capture.
        if let (Some(last), Some(first)) = (rec.frames.last(), starts.last())
            && last.world.tick != first.world.tick
            && let Some(t) = target_at(last)
        {
            let it = last.world.iteration as f32 + 0.999;
            let best = last
                .world
                .slots
                .iter()
                .filter(|s| s.alive)
                .map(|s| (s.pose - t).length())
                .fold(f32::INFINITY, f32::min);
            if best.is_finite() {
                leader.push((it, best));
            }
            for (i, s) in last.world.slots.iter().enumerate().take(n) {
                if s.alive {
                    cost[i].push((it, (s.pose - t).length()));
                }
            }
        }
        let x_max = starts
            .last()
            .map_or(1.0, |f| f.world.iteration as f32 + 1.0)
            .max(2.0);
        let y_max = cost.iter().flatten().map(|p| p.1).fold(1.0f32, f32::max) * 1.05;
        let caption = match self.kind {
            CostKind::Leader => "Fig. 12 — the leader's cost (distance to the target)",
            CostKind::All => "Fig. 17 — every hunter's cost (distance to the target)",
        };
        let mut chart = ChartBuilder::on(root)
            .caption(caption, (FONT, 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(1f32..x_max, 0f32..y_max)?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc("cost (m)")
            .label_style((FONT, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        match self.kind {
            CostKind::Leader => {
                let c = rgb(palette::LEADER);
                chart
                    .draw_series(LineSeries::new(leader.clone(), c.stroke_width(2)))?
                    .label("leader")
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                chart.draw_series(leader.iter().map(|p| Circle::new(*p, 3, c.filled())))?;
            }
            CostKind::All => {
                for (i, pts) in cost.iter().enumerate() {
                    let c = rgb(palette::robot(i));
                    chart
                        .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                        .label(format!("hunter {}", i + 1))
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                        });
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()?;
        Ok(())
    }
}

/// The file names (without extension) of the figures of a recording with `hunters` robots, in
/// the paper's order.
pub fn figure_names(hunters: usize) -> Vec<String> {
    let mut v: Vec<String> = [
        "fig08_initial_positions",
        "fig09_target_path",
        "fig10_paths",
        "fig11_capture",
        "fig12_leader_cost",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for i in 0..hunters {
        v.push(format!("fig{}_hunter{}_path", 13 + i, i + 1));
    }
    v.push("fig17_costs".into());
    v
}

/// Draw every figure of `rec` into `out` (PNG and SVG each); returns the files written.
pub fn plot_recording(rec: &Recording, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if rec.frames.is_empty() {
        return Err(PlotError::Empty("the recording holds no tick".into()));
    }
    super::ensure_dir(out)?;
    let names = figure_names(rec.config.hunters);
    let mut files = Vec::new();
    let map = |kind| MapFigure { rec, kind };
    files.extend(render(out, &names[0], MAP_SIZE, &map(MapKind::Initial))?);
    files.extend(render(out, &names[1], MAP_SIZE, &map(MapKind::TargetPath))?);
    files.extend(render(out, &names[2], MAP_SIZE, &map(MapKind::AllPaths))?);
    files.extend(render(out, &names[3], MAP_SIZE, &map(MapKind::Capture))?);
    files.extend(render(
        out,
        &names[4],
        CHART_SIZE,
        &CostFigure {
            rec,
            kind: CostKind::Leader,
        },
    )?);
    for i in 0..rec.config.hunters {
        files.extend(render(
            out,
            &names[5 + i],
            MAP_SIZE,
            &map(MapKind::Robot(i)),
        )?);
    }
    files.extend(render(
        out,
        &names[5 + rec.config.hunters],
        CHART_SIZE,
        &CostFigure {
            rec,
            kind: CostKind::All,
        },
    )?);
    Ok(files)
}
