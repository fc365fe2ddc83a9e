//! Drawing one frame of the live view: a status line, the map (obstacles, the target, robots
//! coloured by role with their Dp), the robots' roles and fitness, the process table, and the
//! keys. Laid out to fit an 80×24 terminal; larger terminals get a larger map.

use super::state::{ProcessRow, ViewState};
use hfc_core::hfc::Role;
use hfc_core::world::map::ObstacleShape;
use hfc_record::palette;
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Rectangle};
use ratatui::widgets::{Block, Borders, Paragraph, Row, Table};

fn color(c: (u8, u8, u8)) -> Color {
    Color::Rgb(c.0, c.1, c.2)
}

fn role_color(alive: bool, role: Role) -> Color {
    if !alive {
        Color::DarkGray
    } else {
        color(palette::role(role))
    }
}

fn role_name(r: Role) -> &'static str {
    match r {
        Role::Leader => "leader",
        Role::Follower => "follower",
        Role::Antagonist => "antag.",
        Role::None => "-",
    }
}

/// Draw `s` on the whole frame.
pub fn draw(f: &mut Frame, s: &ViewState) {
    let [top, body, keys] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(8),
        Constraint::Length(1),
    ])
    .areas(f.area());
    f.render_widget(Paragraph::new(status_line(s)), top);
    let [map_area, side] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(body);
    draw_map(f, s, map_area);
    let robots_h = (s.robots.len() as u16 + 3).min(side.height / 2).max(4);
    let [robots_area, procs_area] =
        Layout::vertical([Constraint::Length(robots_h), Constraint::Min(3)]).areas(side);
    draw_robots(f, s, robots_area);
    draw_processes(f, &s.processes, s, procs_area);
    f.render_widget(
        Paragraph::new(Line::from(vec![
            Span::styled(" ↑↓", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(" select  "),
            Span::styled("k", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(" kill  "),
            Span::styled("r", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(" restart  "),
            Span::styled("p", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(" pause view  "),
            Span::styled("q", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(" quit  "),
            Span::raw(s.message.clone()),
        ])),
        keys,
    );
}

fn status_line(s: &ViewState) -> Line<'static> {
    let state = if s.captured {
        "CAPTURED"
    } else if s.done {
        "done"
    } else if s.paused {
        "paused"
    } else {
        "hunting"
    };
    let latency = s
        .latency_us
        .map_or("-".to_string(), |l| format!("{l:.0} µs"));
    // Several targets: how many are caught so far.
    let caught = if s.targets.is_empty() {
        String::new()
    } else {
        let c = s.targets.iter().filter(|t| t.1).count();
        format!("captured {c}/{} · ", s.targets.len())
    };
    Line::from(vec![
        Span::styled(
            format!(" {} ", s.source),
            Style::new().add_modifier(Modifier::REVERSED),
        ),
        Span::raw(format!(
            " iter {} · tick {} · {:.0} ticks/s · latency {} · {caught}",
            s.iteration, s.tick, s.tick_rate, latency
        )),
        Span::styled(state, Style::new().add_modifier(Modifier::BOLD)),
    ])
}

fn draw_map(f: &mut Frame, s: &ViewState, area: Rect) {
    let (w, h) = s
        .map
        .as_ref()
        .map_or((20.0, 20.0), |m| (m.width as f64, m.height as f64));
    let canvas = Canvas::default()
        .block(Block::default().borders(Borders::ALL).title(" map "))
        .marker(Marker::Braille)
        .x_bounds([0.0, w])
        .y_bounds([0.0, h])
        .paint(|ctx| {
            if let Some(map) = &s.map {
                for o in &map.obstacles {
                    let (x, y) = (o.center.x as f64, o.center.y as f64);
                    match o.shape {
                        ObstacleShape::Disc { radius } => ctx.draw(&Circle {
                            x,
                            y,
                            radius: radius as f64,
                            color: Color::Gray,
                        }),
                        ObstacleShape::Box { half_extents } => {
                            let (hx, hy) = (half_extents[0] as f64, half_extents[1] as f64);
                            ctx.draw(&Rectangle {
                                x: x - hx,
                                y: y - hy,
                                width: 2.0 * hx,
                                height: 2.0 * hy,
                                color: Color::Gray,
                            });
                        }
                    }
                }
            }
            ctx.layer();
            for r in &s.robots {
                if let Some(dp) = r.dp {
                    ctx.print(
                        dp.x as f64,
                        dp.y as f64,
                        Span::styled("·", Style::new().fg(role_color(r.alive, r.role))),
                    );
                }
            }
            // One target: `T` at `target`; several: each, a captured one as a pale `t`.
            let one = s
                .target
                .filter(|_| s.targets.is_empty())
                .map(|t| (t, false));
            for (t, captured) in one.into_iter().chain(s.targets.iter().copied()) {
                let (glyph, rgb) = if captured {
                    ("t", palette::TARGET_CAPTURED)
                } else {
                    ("T", palette::TARGET)
                };
                ctx.print(
                    t.x as f64,
                    t.y as f64,
                    Span::styled(
                        glyph,
                        Style::new().fg(color(rgb)).add_modifier(Modifier::BOLD),
                    ),
                );
            }
            for (i, r) in s.robots.iter().enumerate() {
                let mut style = Style::new()
                    .fg(role_color(r.alive, r.role))
                    .add_modifier(Modifier::BOLD);
                if i == s.selected {
                    style = style.add_modifier(Modifier::REVERSED);
                }
                ctx.print(
                    r.pose.x as f64,
                    r.pose.y as f64,
                    Span::styled(robot_glyph(i), style),
                );
            }
        });
    f.render_widget(canvas, area);
}

/// The one-character label of robot `i` on the map: 1–9, then a–z, then `*`.
pub fn robot_glyph(i: usize) -> String {
    match i {
        0..=8 => ((b'1' + i as u8) as char).to_string(),
        9..=34 => ((b'a' + (i - 9) as u8) as char).to_string(),
        _ => "*".into(),
    }
}

fn draw_robots(f: &mut Frame, s: &ViewState, area: Rect) {
    let visible = area.height.saturating_sub(3) as usize;
    let first = s.selected.saturating_sub(visible.saturating_sub(1));
    let rows = s
        .robots
        .iter()
        .enumerate()
        .skip(first)
        .take(visible)
        .map(|(i, r)| {
            let dp =
                r.dp.map_or("-".to_string(), |d| format!("{:.1},{:.1}", d.x, d.y));
            let mut style = Style::new().fg(role_color(r.alive, r.role));
            if i == s.selected {
                style = style.add_modifier(Modifier::REVERSED);
            }
            Row::new(vec![
                robot_glyph(i),
                if r.alive {
                    role_name(r.role).to_string()
                } else {
                    "lost".into()
                },
                dp,
                format!("{:.2}", r.fitness),
            ])
            .style(style)
        });
    let table = Table::new(
        rows,
        [
            Constraint::Length(2),
            Constraint::Length(8),
            Constraint::Length(10),
            Constraint::Min(5),
        ],
    )
    .header(Row::new(vec!["#", "role", "Dp", "φ"]).style(Style::new().add_modifier(Modifier::BOLD)))
    .block(Block::default().borders(Borders::ALL).title(" robots "));
    f.render_widget(table, area);
}

fn draw_processes(f: &mut Frame, procs: &[ProcessRow], s: &ViewState, area: Rect) {
    let visible = area.height.saturating_sub(3) as usize;
    let rows = procs.iter().take(visible).map(|p| {
        let selected = p.kind == super::state::ProcessKind::Robot && p.id as usize == s.selected;
        let mut style = if p.alive {
            Style::new()
        } else {
            Style::new().fg(Color::Red)
        };
        if selected {
            style = style.add_modifier(Modifier::REVERSED);
        }
        Row::new(vec![
            format!(
                "{}{}",
                p.kind.name(),
                if p.kind == super::state::ProcessKind::Robot {
                    format!(" {}", robot_glyph(p.id as usize))
                } else {
                    String::new()
                }
            ),
            p.pid.to_string(),
            p.generation.to_string(),
            p.restarts.to_string(),
            p.last_tick.to_string(),
            if p.alive { "up".into() } else { "down".into() },
        ])
        .style(style)
    });
    let table = Table::new(
        rows,
        [
            Constraint::Length(8),
            Constraint::Length(7),
            Constraint::Length(3),
            Constraint::Length(3),
            Constraint::Length(7),
            Constraint::Min(4),
        ],
    )
    .header(
        Row::new(vec!["proc", "pid", "gen", "rst", "tick", "state"])
            .style(Style::new().add_modifier(Modifier::BOLD)),
    )
    .block(Block::default().borders(Borders::ALL).title(" processes "));
    f.render_widget(table, area);
}
