//! The live terminal view of a hunt (ratatui): the map with its obstacles, the target, the
//! robots coloured by role with their desired positions, each robot's role and fitness, the
//! launcher's process table (pid, generation, restarts, last tick, up/down), the tick rate and
//! the tick latency; keys select a robot, kill or restart it (through the launcher, like
//! `swarm-ctl`), pause the view, and quit.
//!
//! Guarantees: the view only observes (it publishes nothing a hunt reads), it fits an 80×24
//! terminal and works over SSH (plain ANSI through crossterm), and it always gives the
//! terminal back as it found it — on quit, on Ctrl-C, on SIGTERM, on an error and on a panic.

pub mod frames;
pub mod live;
pub mod render;
pub mod state;

pub use render::draw;
pub use state::{ProcessKind, ProcessRow, RobotView, ViewState};

use crate::ipc::IpcError;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use std::time::Duration;

/// Why the view stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The swarm's shared memory could not be opened (or the swarm id is invalid).
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The terminal could not be set up, read or drawn on.
    #[error("terminal: {0}")]
    Terminal(#[from] std::io::Error),
    /// An argument is out of range.
    #[error("{0}")]
    BadArgument(String),
}

impl ViewError {
    /// Whether the error is the user's input (bad swarm id, bad argument).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ViewError::BadArgument(_) | ViewError::Ipc(IpcError::InvalidName(_))
        )
    }
}

/// `swarm top`: attach to a running swarm.
#[derive(Debug, Clone, clap::Args)]
pub struct TopArgs {
    #[command(flatten)]
    pub swarm: crate::cli::SwarmArgs,
    /// Screen refreshes per second (1..=60).
    #[arg(long, default_value_t = 10)]
    pub fps: u32,
}

/// Gives the terminal back when dropped (also while unwinding from a panic).
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyAction {
    Quit,
    Up,
    Down,
    Kill,
    Restart,
    Pause,
    None,
}

/// The action of a key press.
pub fn key_action(code: KeyCode, modifiers: KeyModifiers) -> KeyAction {
    match code {
        KeyCode::Char('c') if modifiers.contains(KeyModifiers::CONTROL) => KeyAction::Quit,
        KeyCode::Char('q') | KeyCode::Esc => KeyAction::Quit,
        KeyCode::Up | KeyCode::Char('w') => KeyAction::Up,
        KeyCode::Down | KeyCode::Char('s') | KeyCode::Tab => KeyAction::Down,
        KeyCode::Char('k') => KeyAction::Kill,
        KeyCode::Char('r') => KeyAction::Restart,
        KeyCode::Char('p') | KeyCode::Char(' ') => KeyAction::Pause,
        _ => KeyAction::None,
    }
}

/// Run the view attached to the swarm of `args` until the user quits.
pub fn run_top(args: &TopArgs) -> Result<(), ViewError> {
    check_fps(args.fps)?;
    let scope = args.swarm.scope()?;
    let swarm = live::LiveSwarm::attach(&scope)?;
    run_view(
        swarm,
        format!("swarm {}", args.swarm.swarm_id),
        args.fps,
        &|| false,
    )
    .map(|_| ())
}

fn check_fps(fps: u32) -> Result<(), ViewError> {
    if (1..=60).contains(&fps) {
        Ok(())
    } else {
        Err(ViewError::BadArgument(format!(
            "--fps {fps} is outside 1..=60"
        )))
    }
}

/// Why `run_view` returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewExit {
    /// The user quit (q, Esc, Ctrl-C in the view) or the process was asked to terminate.
    Quit,
    /// `done()` became true (e.g. the hunt the view belongs to ended).
    Done,
}

/// `swarm-launch --view`: the view of the swarm this process supervises, drawn on this
/// terminal from a thread of the launcher until the user quits or `done` is set. The
/// terminal is restored before it returns.
pub fn run_embedded(
    scope: &crate::ipc::SwarmScope,
    fps: u32,
    done: &std::sync::atomic::AtomicBool,
) -> Result<ViewExit, ViewError> {
    check_fps(fps)?;
    let swarm =
        live::LiveSwarm::attach_with(scope, iceoryx2::prelude::SignalHandlingMode::Disabled)?;
    run_view(
        swarm,
        format!("swarm {} (swarm-launch)", scope.swarm_id()),
        fps,
        &|| done.load(std::sync::atomic::Ordering::SeqCst),
    )
}

/// The view's loop: poll the swarm, draw, handle keys, until quit or `done()`.
fn run_view(
    mut swarm: live::LiveSwarm,
    source: String,
    fps: u32,
    done: &dyn Fn() -> bool,
) -> Result<ViewExit, ViewError> {
    let mut state = ViewState {
        source,
        ..ViewState::default()
    };
    let frame = Duration::from_millis(1000 / fps as u64);
    let mut terminal = ratatui::try_init()?;
    let _guard = TerminalGuard;
    loop {
        swarm.poll(&mut state)?;
        terminal.draw(|f| draw(f, &state))?;
        if swarm.termination_requested() {
            return Ok(ViewExit::Quit);
        }
        if done() {
            return Ok(ViewExit::Done);
        }
        if event::poll(frame)?
            && let Event::Key(k) = event::read()?
            && k.kind == KeyEventKind::Press
        {
            match key_action(k.code, k.modifiers) {
                KeyAction::Quit => return Ok(ViewExit::Quit),
                KeyAction::Up => state.select(-1),
                KeyAction::Down => state.select(1),
                KeyAction::Kill => {
                    swarm.kill(state.selected)?;
                    state.message = format!("kill robot {} sent", state.selected);
                }
                KeyAction::Restart => {
                    swarm.restart(state.selected)?;
                    state.message = format!("restart robot {} sent", state.selected);
                }
                KeyAction::Pause => state.paused = !state.paused,
                KeyAction::None => {}
            }
        }
    }
}
