//! Crash-safe file replacement and a content checksum.
//!
//! [`write_atomic`] writes into a temporary file in the destination's directory, fsyncs it,
//! renames it over the destination and fsyncs the directory: after a crash the destination is
//! either the old file or the complete new one, never a mix. One writer per directory is
//! assumed (the temporary name is derived from the destination's, so a crashed writer's
//! leftover is overwritten by the next save rather than piling up).
//! [`fnv1a64`] is the checksum a sidecar records, so a truncated or swapped weights file is
//! caught before its tensors are read.

use std::fs::File;
use std::path::{Path, PathBuf};

use super::error::{MaddpgError, Result};

/// The directory holding `path` (`.` for a bare file name).
pub(crate) fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Replaces `path` atomically with what `fill` writes into the temporary path it is given.
pub(crate) fn write_atomic(path: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = parent_dir(path);
    let name = path
        .file_name()
        .ok_or_else(|| MaddpgError::corrupt(path, "destination has no file name"))?;
    let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
    fill(&tmp)?;
    File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(|e| MaddpgError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| MaddpgError::io(path, e))?;
    File::open(&dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| MaddpgError::io(&dir, e))?;
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub(crate) fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| MaddpgError::io(tmp, e))
    })
}

/// Reads a whole file, naming it in the error.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| MaddpgError::io(path, e))
}

/// 64-bit FNV-1a of `bytes`, as 16 hex digits.
pub(crate) fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.bin");
        write_bytes_atomic(&p, b"old").unwrap();
        write_bytes_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        // Known FNV-1a vectors.
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
    }
}
