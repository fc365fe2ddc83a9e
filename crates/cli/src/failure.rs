//! The error every subcommand returns, carrying the exit code that the error's own type chose
//! through [`Failure`]: [`CliError`] can only be built from a `Failure`, so an error type that
//! has not decided between exit 2 (bad input) and exit 1 does not compile into the tool.
//!
//! The tool's own failures (writing JSON, the file system around a command, a replay that does
//! not reproduce) are [`ToolError`]s: exit 1.

use hfc_runtime::cli::{EXIT_FAILURE, Failure};
use std::fmt;
use std::process::ExitCode;

/// A failed subcommand: the error with its whole chain of causes, and its exit code.
#[derive(Debug)]
pub struct CliError {
    code: i32,
    error: anyhow::Error,
}

impl CliError {
    /// The exit code the error's type chose.
    pub fn exit_code(&self) -> ExitCode {
        // Both codes fit in a byte (`EXIT_BAD_INPUT`, `EXIT_FAILURE`).
        ExitCode::from(u8::try_from(self.code).unwrap_or(u8::MAX))
    }
}

impl<E: Failure + Send + Sync + 'static> From<E> for CliError {
    fn from(error: E) -> Self {
        CliError {
            code: error.exit_code(),
            error: anyhow::Error::new(error),
        }
    }
}

/// The error and each of its causes, separated by `: `.
impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

/// A failure of the tool itself rather than of a library it calls.
#[derive(Debug, thiserror::Error)]
pub enum ToolError {
    /// A report could not be turned into JSON.
    #[error(transparent)]
    Json(serde_json::Error),
    /// The file system or the process environment failed around a command (the tool's own
    /// executable, a scratch directory).
    #[error(transparent)]
    Io(std::io::Error),
    /// `swarm replay --verify`: the re-run ended with another trajectory hash.
    #[error(
        "the re-run does not reproduce the recording: trajectory_hash {recorded} recorded, {now} now"
    )]
    NotReproduced { recorded: String, now: String },
}

impl Failure for ToolError {
    fn exit_code(&self) -> i32 {
        match self {
            ToolError::Json(_) | ToolError::Io(_) | ToolError::NotReproduced { .. } => EXIT_FAILURE,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_record::RecordError;
    use hfc_runtime::cli::EXIT_BAD_INPUT;
    use std::io::{Error, ErrorKind};

    #[test]
    fn the_error_type_chooses_the_code_and_the_whole_chain_is_printed() {
        let missing: CliError = RecordError::Io {
            path: "run.mcap".into(),
            source: Error::from(ErrorKind::NotFound),
        }
        .into();
        assert_eq!(missing.code, EXIT_BAD_INPUT);
        assert_eq!(
            missing.to_string(),
            "run.mcap: entity not found: entity not found"
        );

        let denied: CliError = RecordError::Io {
            path: "run.mcap".into(),
            source: Error::from(ErrorKind::PermissionDenied),
        }
        .into();
        assert_eq!(denied.code, EXIT_FAILURE);
    }

    #[test]
    fn the_tools_own_failures_exit_1() {
        let e: CliError = ToolError::Io(Error::from(ErrorKind::PermissionDenied)).into();
        assert_eq!(e.code, EXIT_FAILURE);
        assert_eq!(e.to_string(), "permission denied");
    }
}
