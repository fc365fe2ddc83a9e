//! Logs: one `tracing` subscriber per process, writing to stderr, installed by [`init`] from a
//! binary's `main` — library code only emits events, it never installs a subscriber.
//!
//! Which events: `RUST_LOG` (an `EnvFilter`: `info`, `hfc_runtime=debug,zenoh=info`, …).
//! Without it [`DEFAULT_FILTER`], which lets through only what a process printed before it had
//! logs (this project's warnings and errors, none of which it emits today, and iceoryx2's
//! errors), so default output is unchanged. How: `--log-format text` (default) or `json`, one
//! object a line ([`LogFormat`]), a flag of every process ([`crate::cli::SwarmArgs`]) that the
//! launcher passes on to its children, which inherit `RUST_LOG` with the rest of its
//! environment.
//!
//! Invariants:
//! - Every event of a process's main thread is inside its root span `process`, whose fields
//!   are `swarm_id`, `role` (its iceoryx2 node role: `world`, `robot-3`, `launcher`, …), `pid`
//!   and `generation` (in JSON, the line's `span` object).
//! - The events of a process's life are at level info, below the default filter: `started`
//!   and `stopped` (every role), the launcher's children started, exited and restarted, the
//!   world's robots lost, rejoined and registered, the trainer's checkpoints. `hfc-core` stays
//!   pure: the transport logs the transitions it sees.
//! - iceoryx2's log goes into tracing (target `iceoryx2`) at the level `IOX2_LOG_LEVEL` says,
//!   else the most verbose one `RUST_LOG` enables, else Error, as before there were logs
//!   ([`crate::ipc::quiet_iceoryx2_logs`]). Zenoh and the Foxglove server log through tracing
//!   themselves; the default filter leaves them off, as they were.

use std::fmt;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

use iceoryx2_log::{Log, LogLevel};
use tracing::level_filters::LevelFilter;
use tracing_subscriber::EnvFilter;

/// The filter without `RUST_LOG`: warnings and errors of this project's crates (`hfc_*`,
/// `swarm_*`) and iceoryx2's errors; nothing of the other crates (Zenoh, Foxglove), which
/// printed nothing before.
pub const DEFAULT_FILTER: &str = "off,hfc=warn,swarm=warn,iceoryx2=warn";

/// How log lines are written (`--log-format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LogFormat {
    /// One readable line per event.
    #[default]
    Text,
    /// One JSON object per line: `timestamp`, `level`, `target`, `fields` (with `message`),
    /// `span` (the process's fields).
    Json,
}

impl LogFormat {
    /// The flag's value (`text`, `json`).
    pub fn as_str(self) -> &'static str {
        match self {
            LogFormat::Text => "text",
            LogFormat::Json => "json",
        }
    }
}

impl fmt::Display for LogFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Who logs: the fields of the process's root span.
#[derive(Debug, Clone, Copy)]
pub struct Process<'a> {
    /// The swarm id.
    pub swarm_id: &'a str,
    /// The process's role, as in its iceoryx2 node name (`world`, `robot-3`, `launcher`).
    pub role: &'a str,
    /// This start's generation (0 for processes the launcher does not restart).
    pub generation: u32,
}

/// The process's root span, entered until it is dropped, which logs `stopped`.
#[must_use = "the process's span ends (and `stopped` is logged) when this is dropped"]
pub struct ProcessLog {
    _span: tracing::span::EnteredSpan,
}

impl Drop for ProcessLog {
    fn drop(&mut self) {
        tracing::info!(panicking = std::thread::panicking(), "stopped");
    }
}

static FORMAT: OnceLock<LogFormat> = OnceLock::new();
static ICEORYX2_LEVEL: AtomicU8 = AtomicU8::new(LogLevel::Error as u8);

/// The format this process logs in (the default before [`init`]); the launcher passes it on.
pub fn format() -> LogFormat {
    FORMAT.get().copied().unwrap_or_default()
}

/// The level iceoryx2 logs at unless `IOX2_LOG_LEVEL` says otherwise: Error, or the most
/// verbose level `RUST_LOG` enables.
pub fn iceoryx2_level() -> LogLevel {
    match ICEORYX2_LEVEL.load(Ordering::Relaxed) {
        0 => LogLevel::Trace,
        1 => LogLevel::Debug,
        2 => LogLevel::Info,
        3 => LogLevel::Warn,
        4 => LogLevel::Error,
        _ => LogLevel::Fatal,
    }
}

fn iceoryx2_level_of(max: Option<LevelFilter>) -> LogLevel {
    match max {
        None => LogLevel::Trace,
        Some(LevelFilter::OFF) => LogLevel::Fatal,
        Some(l) if l >= LevelFilter::TRACE => LogLevel::Trace,
        Some(l) if l >= LevelFilter::DEBUG => LogLevel::Debug,
        Some(l) if l >= LevelFilter::INFO => LogLevel::Info,
        Some(l) if l >= LevelFilter::WARN => LogLevel::Warn,
        Some(_) => LogLevel::Error,
    }
}

/// iceoryx2's logger: every message becomes a tracing event of target `iceoryx2`.
struct Iceoryx2ToTracing;

impl Log for Iceoryx2ToTracing {
    fn log(&self, level: LogLevel, origin: fmt::Arguments, message: fmt::Arguments) {
        match level {
            LogLevel::Trace => tracing::trace!(target: "iceoryx2", origin = %origin, "{message}"),
            LogLevel::Debug => tracing::debug!(target: "iceoryx2", origin = %origin, "{message}"),
            LogLevel::Info => tracing::info!(target: "iceoryx2", origin = %origin, "{message}"),
            LogLevel::Warn => tracing::warn!(target: "iceoryx2", origin = %origin, "{message}"),
            LogLevel::Error | LogLevel::Fatal => {
                tracing::error!(target: "iceoryx2", origin = %origin, "{message}")
            }
        }
    }
}

static ICEORYX2_TO_TRACING: Iceoryx2ToTracing = Iceoryx2ToTracing;

/// Installs this process's subscriber (stderr, `RUST_LOG` or [`DEFAULT_FILTER`], `format`),
/// routes iceoryx2's log into it, enters the root span of `process` and logs `started`. Call
/// it first thing in `main`, once the flags are parsed; a second call keeps the first
/// subscriber.
pub fn init(format: LogFormat, process: Process<'_>) -> ProcessLog {
    let env = std::env::var("RUST_LOG")
        .ok()
        .filter(|s| !s.trim().is_empty());
    let (filter, from_env) = match env.as_deref().map(EnvFilter::try_new) {
        Some(Ok(f)) => (f, true),
        Some(Err(e)) => {
            eprintln!("{}: RUST_LOG: {e}; logging as without it", process.role);
            (EnvFilter::new(DEFAULT_FILTER), false)
        }
        None => (EnvFilter::new(DEFAULT_FILTER), false),
    };
    if from_env {
        let level = iceoryx2_level_of(filter.max_level_hint());
        ICEORYX2_LEVEL.store(level as u8, Ordering::Relaxed);
    }
    let builder = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        // Plain text whatever features the executable's other crates turn on (Zenoh's
        // tracing-subscriber has ANSI colours): lines to grep, the same on a terminal.
        .with_ansi(false)
        .with_env_filter(filter);
    let installed = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder
            .json()
            .with_current_span(true)
            .with_span_list(false)
            .try_init(),
    };
    if installed.is_ok() {
        let _ = FORMAT.set(format);
        iceoryx2_log::set_logger(&ICEORYX2_TO_TRACING);
    }
    crate::ipc::quiet_iceoryx2_logs();
    let span = tracing::error_span!(
        "process",
        swarm_id = %process.swarm_id,
        role = %process.role,
        pid = std::process::id(),
        generation = process.generation,
    )
    .entered();
    tracing::info!("started");
    ProcessLog { _span: span }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iceoryx2_logs_at_the_most_verbose_level_the_filter_enables() {
        let level = |f: &str| iceoryx2_level_of(EnvFilter::new(f).max_level_hint()) as u8;
        assert_eq!(level("info"), LogLevel::Info as u8);
        assert_eq!(level("warn,iceoryx2=debug"), LogLevel::Debug as u8);
        assert_eq!(level("off"), LogLevel::Fatal as u8);
        assert_eq!(level(DEFAULT_FILTER), LogLevel::Warn as u8);
    }
}
