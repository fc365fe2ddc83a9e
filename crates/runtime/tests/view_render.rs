//! The live view draws a frame into ratatui's TestBackend at 80×24: the map with the robots
//! (by their glyphs), the target, the roles, the process table and the status line.

use glam::Vec2;
use hfc_core::config::Config;
use hfc_core::hfc::Role;
use hfc_core::sim::Hunt;
use hfc_runtime::view::{ProcessKind, ProcessRow, RobotView, ViewState, draw, key_action};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyModifiers};

fn state_of_a_real_hunt() -> ViewState {
    let cfg = Config::default();
    let mut hunt = Hunt::new(&cfg, 11).expect("hunt");
    let mut roles = Vec::new();
    for _ in 0..25 {
        hunt.step();
    }
    hunt.step_observed(&mut |v| roles = v.commands.to_vec());
    let tick = hunt.world().observe();
    ViewState {
        source: "swarm test".into(),
        map: Some(hunt.world().map().clone()),
        robots: tick
            .slots
            .iter()
            .zip(&roles)
            .map(|(s, c)| RobotView {
                pose: s.pose,
                fitness: s.fitness,
                alive: s.alive,
                generation: s.generation,
                role: c.role,
                dp: Some(c.dp),
            })
            .collect(),
        target: Some(hunt.world().target_position()),
        tick: tick.tick,
        iteration: tick.iteration,
        processes: (0..4)
            .map(|i| ProcessRow {
                kind: ProcessKind::Robot,
                id: i,
                pid: 1000 + i,
                generation: 0,
                restarts: 0,
                last_tick: tick.tick,
                alive: true,
            })
            .collect(),
        tick_rate: 1234.0,
        latency_us: Some(42.0),
        ..ViewState::default()
    }
}

fn screen(state: &ViewState, w: u16, h: u16) -> Vec<String> {
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("terminal");
    t.draw(|f| draw(f, state)).expect("draw");
    let buf = t.backend().buffer().clone();
    (0..h)
        .map(|y| (0..w).map(|x| buf[(x, y)].symbol().to_string()).collect())
        .collect()
}

#[test]
fn an_80x24_frame_shows_every_robot_the_target_and_the_tables() {
    let s = state_of_a_real_hunt();
    let lines = screen(&s, 80, 24);
    let text = lines.join("\n");
    // The map panel is the left part; every robot's glyph and the target are drawn in it.
    let map_part: String = lines
        .iter()
        .map(|l| l.chars().take(44).collect::<String>())
        .collect::<Vec<_>>()
        .join("\n");
    for g in ["1", "2", "3", "4", "T"] {
        assert!(map_part.contains(g), "{g} not on the map:\n{text}");
    }
    assert!(text.contains("leader"), "{text}");
    assert!(text.contains("processes"), "{text}");
    assert!(text.contains("1234 ticks/s"), "{text}");
    assert!(text.contains(&format!("tick {}", s.tick)), "{text}");
    assert!(text.contains("1003"), "pid of robot 4:\n{text}");
    assert!(lines.iter().all(|l| l.chars().count() == 80));
}

#[test]
fn the_robot_glyph_lands_where_the_robot_is() {
    let mut s = state_of_a_real_hunt();
    // One robot in the bottom-left corner, one in the top-right: the glyphs follow.
    s.robots.truncate(2);
    s.robots[0].pose = Vec2::new(0.5, 0.5);
    s.robots[1].pose = Vec2::new(19.5, 19.5);
    s.robots[0].dp = None;
    s.robots[1].dp = None;
    s.target = None;
    s.map.as_mut().expect("map").obstacles.clear();
    let lines = screen(&s, 80, 24);
    let find = |g: char| {
        // Inside the map's border: below the status line, above the keys line.
        lines[2..lines.len() - 2]
            .iter()
            .enumerate()
            .find_map(|(y, l)| {
                l.chars()
                    .skip(1)
                    .take(42)
                    .position(|c| c == g)
                    .map(|x| (x, y))
            })
    };
    let (x1, y1) = find('1').expect("robot 1 drawn");
    let (x2, y2) = find('2').expect("robot 2 drawn");
    assert!(x1 < x2 && y1 > y2, "1 at {x1},{y1}; 2 at {x2},{y2}");
}

#[test]
fn a_lost_robot_is_shown_lost_and_keys_map_to_actions() {
    let mut s = state_of_a_real_hunt();
    s.robots[2].alive = false;
    s.robots[2].role = Role::None;
    s.selected = 2;
    let text = screen(&s, 80, 24).join("\n");
    assert!(text.contains("lost"), "{text}");
    use hfc_runtime::view::KeyAction::*;
    assert_eq!(key_action(KeyCode::Char('q'), KeyModifiers::NONE), Quit);
    assert_eq!(key_action(KeyCode::Char('c'), KeyModifiers::CONTROL), Quit);
    assert_eq!(key_action(KeyCode::Char('k'), KeyModifiers::NONE), Kill);
    assert_eq!(key_action(KeyCode::Char('r'), KeyModifiers::NONE), Restart);
    assert_eq!(key_action(KeyCode::Char('p'), KeyModifiers::NONE), Pause);
    let mut s2 = s.clone();
    s2.select(-3);
    assert_eq!(s2.selected, 3);
}

#[test]
fn a_view_with_nothing_yet_still_draws() {
    let s = ViewState {
        source: "swarm nobody".into(),
        message: "no launcher answers".into(),
        ..ViewState::default()
    };
    let text = screen(&s, 80, 24).join("\n");
    assert!(text.contains("swarm nobody"));
    // A tiny terminal must not panic either.
    screen(&s, 20, 6);
    screen(&state_of_a_real_hunt(), 20, 6);
}

#[test]
fn several_targets_are_each_drawn_and_counted() {
    let mut s = state_of_a_real_hunt();
    s.robots.truncate(1);
    s.robots[0].pose = Vec2::new(10.0, 10.0);
    s.robots[0].dp = None;
    s.map.as_mut().expect("map").obstacles.clear();
    s.target = Some(Vec2::new(18.0, 2.0));
    s.targets = vec![(Vec2::new(2.0, 18.0), true), (Vec2::new(18.0, 2.0), false)];
    let lines = screen(&s, 80, 24);
    let text = lines.join("\n");
    assert!(text.contains("captured 1/2"), "{text}");
    let map_part: String = lines[2..lines.len() - 2]
        .iter()
        .map(|l| l.chars().skip(1).take(42).collect::<String>())
        .collect();
    assert!(map_part.contains('T'), "the free target:\n{text}");
    assert!(map_part.contains('t'), "the captured target:\n{text}");
}
