//! The one home of the file primitives: atomic replacement, the FNV-1a checksum, and the
//! framed files the system writes.
//!
//! [`atomic_write`] / [`atomic_write_with`] write into a temporary file in the destination's
//! directory, fsync it, rename it over the destination and fsync the directory, so a reader
//! (or a process started after a crash) sees either the old file or the complete new one,
//! never a mix. The temporary file is a dot-file named after the destination and the writer's
//! pid, so two processes replacing the same file never write into each other's temporary;
//! a crash leaves at most that dot-file behind, which no reader lists.
//!
//! [`checksum`] is 64-bit FNV-1a, the one hash of the project: framed files, the weights
//! files' sidecars ([`checksum_hex`]) and the world's `trajectory_hash`
//! ([`fnv1a64_update`], streaming) all use it, so equal inputs give equal values everywhere.
//!
//! Framed files ([`frame`], [`write_json`]) carry magic, format, kind, length and checksum, so
//! a torn or altered file is detected on reading rather than decoded.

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
    /// A file was to be written at a path that names no file (`/`, `..`).
    #[error("{path}: destination has no file name")]
    NoFileName { path: PathBuf },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PersistError + '_ {
    move |source| PersistError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// FNV-1a 64's offset basis: the hash of no bytes.
pub const FNV1A64_OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const FNV1A64_PRIME: u64 = 0x0000_0100_0000_01B3;

/// FNV-1a 64 of `hash`'s input followed by `bytes` (start from [`FNV1A64_OFFSET_BASIS`]).
pub const fn fnv1a64_update(mut hash: u64, bytes: &[u8]) -> u64 {
    let mut i = 0;
    while i < bytes.len() {
        hash ^= bytes[i] as u64;
        hash = hash.wrapping_mul(FNV1A64_PRIME);
        i += 1;
    }
    hash
}

/// FNV-1a 64 over `bytes`: detects truncation and any flipped byte.
pub fn checksum(bytes: &[u8]) -> u64 {
    fnv1a64_update(FNV1A64_OFFSET_BASIS, bytes)
}

/// [`checksum`] as 16 lower-case hex digits (as sidecars record it).
pub fn checksum_hex(bytes: &[u8]) -> String {
    format!("{:016x}", checksum(bytes))
}

fn kind_tag(kind: &str) -> [u8; 8] {
    let mut tag = [b' '; 8];
    for (t, b) in tag.iter_mut().zip(kind.bytes()) {
        *t = b;
    }
    tag
}

/// The directory holding `path` (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Reads a whole file, naming it in the error.
pub fn read(path: &Path) -> Result<Vec<u8>, PersistError> {
    fs::read(path).map_err(io(path))
}

/// Replace `path` atomically with `bytes`.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), PersistError> {
    atomic_write_with(path, |tmp| {
        let mut f = File::create(tmp).map_err(io(tmp))?;
        f.write_all(bytes).map_err(io(tmp))?;
        Ok(())
    })
}

/// Replace `path` atomically with what `fill` writes into the temporary path it is given
/// (for writers that only write to a path, e.g. candle's safetensors); `fill` may read the
/// file back (to checksum it) before it is committed.
pub fn atomic_write_with<E: From<PersistError>>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let dir = parent_dir(path);
    let name = path.file_name().ok_or_else(|| PersistError::NoFileName {
        path: path.to_path_buf(),
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp.{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    fill(&tmp)?;
    File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(io(&tmp))?;
    fs::rename(&tmp, path).map_err(io(path))?;
    // The rename is durable only once the directory is synced.
    sync_dir(&dir).map_err(|e| io(&dir)(e).into())
}

/// Syncs directory `dir`, so the renames into it are durable. A file system that cannot sync
/// a directory says so with EINVAL / ENOTSUP, which is not an error; anything else is.
pub fn sync_dir(dir: &Path) -> std::io::Result<()> {
    match File::open(dir).and_then(|d| d.sync_all()) {
        Err(e)
            if !matches!(
                e.kind(),
                std::io::ErrorKind::InvalidInput | std::io::ErrorKind::Unsupported
            ) =>
        {
            Err(e)
        }
        _ => Ok(()),
    }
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

/// The bytes of a framed file of `kind` holding `value` as JSON (`path` names the file in
/// the error).
pub fn encode_json<T: serde::Serialize>(
    path: &Path,
    kind: &str,
    value: &T,
) -> Result<Vec<u8>, PersistError> {
    let json = serde_json::to_vec(value).map_err(|e| PersistError::Corrupt {
        path: path.to_path_buf(),
        reason: format!("cannot encode: {e}"),
    })?;
    Ok(frame(kind, &json))
}

/// Write `value` as JSON in a framed file of `kind`, atomically.
pub fn write_json<T: serde::Serialize>(
    path: &Path,
    kind: &str,
    value: &T,
) -> Result<(), PersistError> {
    atomic_write(path, &encode_json(path, kind, value)?)
}

/// Read a framed JSON file of `kind` written by [`write_json`].
pub fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    kind: &str,
) -> Result<T, PersistError> {
    let bytes = read(path)?;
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

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.bin");
        atomic_write(&p, b"old").unwrap();
        atomic_write(&p, b"new").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new");
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        // A writer that only writes to a path, reading its file back before the commit.
        let mut len = 0;
        atomic_write_with::<PersistError>(&p, |tmp| {
            fs::write(tmp, b"newer").map_err(io(tmp))?;
            len = read(tmp)?.len();
            Ok(())
        })
        .unwrap();
        assert_eq!((fs::read(&p).unwrap(), len), (b"newer".to_vec(), 5));
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
        assert!(matches!(
            atomic_write(Path::new("/"), b"x"),
            Err(PersistError::NoFileName { .. })
        ));
    }

    #[test]
    fn fnv1a64_matches_the_published_vectors() {
        assert_eq!(checksum_hex(b""), "cbf29ce484222325");
        assert_eq!(checksum_hex(b"a"), "af63dc4c8601ec8c");
        assert_eq!(checksum(b"foobar"), 0x85944171f73967e8);
        // Streaming in pieces is hashing the concatenation.
        let h = fnv1a64_update(fnv1a64_update(FNV1A64_OFFSET_BASIS, b"foo"), b"bar");
        assert_eq!(h, checksum(b"foobar"));
    }
}
