//! Files the system writes, written so that nothing is ever half-written: every file is
//! framed (magic, kind, length, checksum) so a torn or corrupted file is detected on reading,
//! and replaced atomically (temp file in the same directory, fsync, rename, fsync of the
//! directory), so a reader sees either the old file or the new one, never a mix.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 4] = b"HFCF";
const FORMAT: u32 = 1;
const HEADER: usize = 4 + 4 + 8 + 8;

/// Why a file could not be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum PersistError {
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file is not one of ours, is of another kind, or was cut short or altered.
    #[error("{path}: {reason}")]
    Corrupt { path: PathBuf, reason: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PersistError + '_ {
    move |source| PersistError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// FNV-1a 64 over `bytes`: detects truncation and any flipped byte.
pub fn checksum(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

fn kind_tag(kind: &str) -> [u8; 8] {
    let mut tag = [b' '; 8];
    for (t, b) in tag.iter_mut().zip(kind.bytes()) {
        *t = b;
    }
    tag
}

/// Replace `path` atomically with `bytes`.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), PersistError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    {
        let mut f = File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    fs::rename(&tmp, path).map_err(io(path))?;
    if let Ok(d) = File::open(dir) {
        // Make the rename itself durable; not every file system supports it.
        let _ = d.sync_all();
    }
    Ok(())
}

/// Frame `payload` as a file of `kind` (at most 8 ASCII bytes).
pub fn frame(kind: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len() + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&kind_tag(kind));
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&checksum(payload).to_le_bytes());
    out
}

/// Check a framed file's bytes and return its payload.
pub fn unframe<'a>(path: &Path, kind: &str, bytes: &'a [u8]) -> Result<&'a [u8], PersistError> {
    let bad = |reason: String| PersistError::Corrupt {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.len() < HEADER + 8 {
        return Err(bad(format!(
            "truncated: {} bytes is shorter than any valid file",
            bytes.len()
        )));
    }
    if &bytes[0..4] != MAGIC {
        return Err(bad("not an hfc-swarm file (bad magic)".into()));
    }
    let format = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    if format != FORMAT {
        return Err(bad(format!(
            "file format {format}, this build reads {FORMAT}"
        )));
    }
    if bytes[8..16] != kind_tag(kind) {
        return Err(bad(format!(
            "holds a {:?}, expected a {kind:?}",
            String::from_utf8_lossy(&bytes[8..16]).trim()
        )));
    }
    let mut len8 = [0u8; 8];
    len8.copy_from_slice(&bytes[16..24]);
    let len = u64::from_le_bytes(len8) as usize;
    if bytes.len() != HEADER + len + 8 {
        return Err(bad(format!(
            "truncated or padded: header says {len} payload bytes, file has {}",
            bytes.len().saturating_sub(HEADER + 8)
        )));
    }
    let payload = &bytes[HEADER..HEADER + len];
    let mut sum8 = [0u8; 8];
    sum8.copy_from_slice(&bytes[HEADER + len..]);
    if u64::from_le_bytes(sum8) != checksum(payload) {
        return Err(bad("checksum mismatch: the file was altered or torn".into()));
    }
    Ok(payload)
}

/// Write `value` as JSON in a framed file of `kind`, atomically.
pub fn write_json<T: serde::Serialize>(
    path: &Path,
    kind: &str,
    value: &T,
) -> Result<(), PersistError> {
    let json = serde_json::to_vec(value).map_err(|e| PersistError::Corrupt {
        path: path.to_path_buf(),
        reason: format!("cannot encode: {e}"),
    })?;
    atomic_write(path, &frame(kind, &json))
}

/// Read a framed JSON file of `kind` written by [`write_json`].
pub fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    kind: &str,
) -> Result<T, PersistError> {
    let bytes = fs::read(path).map_err(io(path))?;
    let payload = unframe(path, kind, &bytes)?;
    serde_json::from_slice(payload).map_err(|e| PersistError::Corrupt {
        path: path.to_path_buf(),
        reason: format!("payload does not decode: {e}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_every_corruption_is_detected() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("snap.bin");
        write_json(&path, "snapshot", &vec![1.5f32, 2.5, -3.0]).expect("write");
        let back: Vec<f32> = read_json(&path, "snapshot").expect("read");
        assert_eq!(back, vec![1.5, 2.5, -3.0]);
        let good = fs::read(&path).expect("bytes");
        // Truncated anywhere.
        for cut in [0, 5, 20, good.len() - 1] {
            fs::write(&path, &good[..cut]).expect("write");
            assert!(
                read_json::<Vec<f32>>(&path, "snapshot").is_err(),
                "cut at {cut}"
            );
        }
        // Any flipped byte.
        for i in 0..good.len() {
            let mut b = good.clone();
            b[i] ^= 0x40;
            fs::write(&path, &b).expect("write");
            assert!(
                read_json::<Vec<f32>>(&path, "snapshot").is_err(),
                "flip at {i}"
            );
        }
        fs::write(&path, &good).expect("write");
        assert!(read_json::<Vec<f32>>(&path, "other").is_err(), "wrong kind");
        // No temp file is left behind.
        let names: Vec<_> = fs::read_dir(dir.path()).expect("dir").flatten().collect();
        assert_eq!(names.len(), 1);
    }
}
