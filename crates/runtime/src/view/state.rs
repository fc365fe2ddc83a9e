//! What the live view shows, as plain data: filled from a running swarm's messages (or from
//! a recording), drawn by [`super::render`]. Keeping it apart from the terminal lets tests
//! draw a frame into ratatui's `TestBackend`.

use glam::Vec2;
use hfc_core::hfc::Role;
use hfc_core::world::map::Map;

/// One robot as the view knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotView {
    pub pose: Vec2,
    pub fitness: f32,
    pub alive: bool,
    pub generation: u32,
    /// The role the robot last reported.
    pub role: Role,
    /// The desired position it last reported.
    pub dp: Option<Vec2>,
}

/// What a process is (the launcher's process table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcessKind {
    World,
    Robot,
    Trainer,
    Recorder,
    Launcher,
    Bridge,
    Other,
}

impl ProcessKind {
    /// The shared-memory code's kind.
    pub fn from_code(k: u8) -> ProcessKind {
        use shm_layout::control::*;
        match k {
            PROCESS_WORLD => ProcessKind::World,
            PROCESS_ROBOT => ProcessKind::Robot,
            PROCESS_TRAINER => ProcessKind::Trainer,
            PROCESS_RECORDER => ProcessKind::Recorder,
            PROCESS_LAUNCHER => ProcessKind::Launcher,
            PROCESS_BRIDGE => ProcessKind::Bridge,
            _ => ProcessKind::Other,
        }
    }

    /// Short name for the table.
    pub fn name(self) -> &'static str {
        match self {
            ProcessKind::World => "world",
            ProcessKind::Robot => "robot",
            ProcessKind::Trainer => "trainer",
            ProcessKind::Recorder => "recorder",
            ProcessKind::Launcher => "launch",
            ProcessKind::Bridge => "bridge",
            ProcessKind::Other => "?",
        }
    }
}

/// One row of the process table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessRow {
    pub kind: ProcessKind,
    pub id: u32,
    pub pid: u32,
    pub generation: u32,
    pub restarts: u32,
    pub last_tick: u64,
    pub alive: bool,
}

/// Everything one frame of the view shows.
#[derive(Debug, Clone, Default)]
pub struct ViewState {
    /// Where the view is attached (the swarm id, or a file).
    pub source: String,
    pub map: Option<Map>,
    pub robots: Vec<RobotView>,
    /// The target (the one in focus), when the view may see it (the world's target service).
    pub target: Option<Vec2>,
    /// With several targets: every one, (position, captured), target 0 first. Empty for one
    /// target, which is `target`.
    pub targets: Vec<(Vec2, bool)>,
    pub tick: u64,
    pub iteration: u32,
    pub captured: bool,
    pub done: bool,
    pub processes: Vec<ProcessRow>,
    /// World ticks per second, over the last second.
    pub tick_rate: f64,
    /// Age of the newest world tick when it was read (publish → view), µs.
    pub latency_us: Option<f64>,
    /// The selected robot (keys act on it).
    pub selected: usize,
    /// The view is frozen (the swarm keeps running).
    pub paused: bool,
    /// The last thing a key did, or a problem, for the status line.
    pub message: String,
}

impl ViewState {
    /// Move the selection by `delta` robots, wrapping.
    pub fn select(&mut self, delta: i64) {
        let n = self.robots.len().max(1) as i64;
        self.selected = (self.selected as i64 + delta).rem_euclid(n) as usize;
    }

    /// The leader, if a robot reports the role.
    pub fn leader(&self) -> Option<usize> {
        self.robots
            .iter()
            .position(|r| r.alive && r.role == Role::Leader)
    }
}
