//! The capability to change a running swarm: the launcher's control token.
//!
//! Anyone who can open the swarm's control service can publish a request, so a request that
//! changes the swarm (kill, restart, stop) must carry a secret only the launcher's user can
//! read. At start the launcher draws 128 random bits from the operating system (not from the
//! hunt's seed: the token is no part of the hunt, and a token derived from a public seed would
//! be no secret) and writes them, with its pid, to `<iceoryx2 root>/hfc.<swarm-id>.control`,
//! mode 0600, atomically; `swarm-ctl` and the live view read it. A status request needs no
//! token. The file is removed when the launcher ends; a file left by a launcher that died is
//! replaced by the next one.
//!
//! Whoever can read the user's files can stop the user's hunt — as they could `kill` its
//! processes; what the token rules out is a process that only publishes on the bus.

use std::io::Write as _;
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::PathBuf;

use crate::ipc::SwarmScope;

/// A launcher's control token and its pid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControlToken {
    /// The secret, as `ControlRequest::token` carries it.
    pub value: [u64; 2],
    /// The launcher's pid (a client accepts replies only from it).
    pub launcher_pid: u32,
}

/// Why a token could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum TokenError {
    #[error("cannot draw a control token from the operating system: {0}")]
    Random(String),
    #[error("control token {path}: {message}")]
    File { path: PathBuf, message: String },
}

/// Where `scope`'s launcher keeps its token.
pub fn token_path(scope: &SwarmScope) -> PathBuf {
    scope
        .root_path()
        .join(format!("hfc.{}.control", scope.swarm_id()))
}

impl ControlToken {
    /// A fresh token for this process.
    pub fn generate() -> Result<Self, TokenError> {
        let mut bytes = [0u8; 16];
        getrandom::fill(&mut bytes).map_err(|e| TokenError::Random(e.to_string()))?;
        let (a, b) = bytes.split_at(8);
        Ok(Self {
            value: [
                u64::from_le_bytes(a.try_into().expect("8 bytes")),
                u64::from_le_bytes(b.try_into().expect("8 bytes")),
            ],
            launcher_pid: std::process::id(),
        })
    }

    /// Writes the token for `scope` (mode 0600; a temporary file renamed into place).
    pub fn write(&self, scope: &SwarmScope) -> Result<PathBuf, TokenError> {
        let path = token_path(scope);
        let err = |e: std::io::Error| TokenError::File {
            path: path.clone(),
            message: e.to_string(),
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let tmp = path.with_extension(format!("control.{}.tmp", std::process::id()));
        let _ = std::fs::remove_file(&tmp);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&tmp)
            .map_err(err)?;
        writeln!(
            f,
            "{:016x}{:016x} {}",
            self.value[0], self.value[1], self.launcher_pid
        )
        .and_then(|()| f.sync_all())
        .map_err(err)?;
        std::fs::rename(&tmp, &path).map_err(err)?;
        Ok(path)
    }

    /// The token of `scope`'s launcher, if its file is there and well-formed.
    pub fn read(scope: &SwarmScope) -> Option<Self> {
        let text = std::fs::read_to_string(token_path(scope)).ok()?;
        let (hex, pid) = text.trim().split_once(' ')?;
        if hex.len() != 32 {
            return None;
        }
        Some(Self {
            value: [
                u64::from_str_radix(&hex[..16], 16).ok()?,
                u64::from_str_radix(&hex[16..], 16).ok()?,
            ],
            launcher_pid: pid.parse().ok()?,
        })
    }

    /// Removes `scope`'s token file if it is this token's.
    pub fn remove(&self, scope: &SwarmScope) {
        if Self::read(scope) == Some(*self) {
            let _ = std::fs::remove_file(token_path(scope));
        }
    }
}

/// What of swarm `scope` is left on this machine: its iceoryx2 nodes and services
/// ([`SwarmScope::residue`]), a launcher's control token and the world's tick clock file.
/// Empty after a clean shutdown;
/// the integration tests check it after every hunt.
pub fn swarm_residue(scope: &SwarmScope) -> Result<Vec<String>, crate::ipc::IpcError> {
    let mut out = scope.residue()?;
    let token = token_path(scope);
    if token.exists() {
        out.push(token.display().to_string());
    }
    let clock = crate::ipc::TickClock::path_of(scope);
    if clock.exists() {
        out.push(clock.display().to_string());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt as _;

    #[test]
    fn a_written_token_reads_back_and_only_its_user_can_read_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scope = SwarmScope::with_root("token-test", dir.path()).expect("scope");
        assert_eq!(ControlToken::read(&scope), None);
        let t = ControlToken::generate().expect("token");
        let path = t.write(&scope).expect("write");
        assert_eq!(ControlToken::read(&scope), Some(t));
        let mode = std::fs::metadata(&path).expect("meta").permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
        let other = ControlToken::generate().expect("token");
        assert_ne!(other.value, t.value, "two draws differ");
        other.remove(&scope);
        assert!(path.exists(), "only the owner's token is removed");
        t.remove(&scope);
        assert!(!path.exists());
    }
}
