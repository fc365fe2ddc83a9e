//! The world's snapshot writer: a thread that writes the per-iteration snapshot off the tick
//! path, so the lock-step never waits for the disk, and writes it cheaply, so the thread does
//! not take the cores from the robots.
//!
//! **Files** ([`SnapshotFiles`]): `<path>` is the newest snapshot, `<path>.prev` the one before,
//! `<path>.durable` the newest one made durable (fsynced), and `.<name>.spare` (a dot-file
//! beside them) the one being written. Each holds one framed file ([`hfc_core::persist::frame`]:
//! magic, format, kind, length, checksum), so a torn or altered one is detected, never decoded.
//!
//! **One write** (BENCHMARKS.md, "A tick's cost: the snapshot writer"): the snapshot is written
//! into the spare in place (one `pwrite`, no new inode, no truncation unless its length
//! changed), then the spare and `<path>` are exchanged (`renameat2(RENAME_EXCHANGE)`), then the
//! spare (now the old newest) and `<path>.prev`. Each exchange is atomic, so `<path>` names a
//! complete snapshot at every instant (from the first write on), and `<path>.prev` a complete
//! older one; a crash in the middle of a write tears only the spare, which no reader opens. On a
//! file system without `RENAME_EXCHANGE` a write renames `<path>` to `<path>.prev` and the spare
//! to `<path>`, as the writer did before: between the two renames only `.prev` exists.
//!
//! **Durability.** A write is not fsynced: a process that crashes (SIGKILL, abort, panic) leaves
//! its writes in the page cache, so the next world reads them. Only a host crash (power loss,
//! kernel panic, VM reset) loses unsynced writes, and may tear `<path>` and `<path>.prev` (the
//! checksum tells). For it, the snapshot just written is also written to `<path>.durable` with
//! [`hfc_core::persist::atomic_write`] (temporary file, fsync, rename, directory fsync) once
//! every [`DURABLE_EVERY`], starting with the first; [`SnapshotWriter::finish`] (and drop) fsync
//! `<path>` and the directory, so the newest snapshot is on disk when it returns. So a host
//! crash loses at most the iterations of the last [`DURABLE_EVERY`] (plus the one durable
//! write under way), never the hunt: the reader takes the newest complete snapshot of the
//! three (by tick), and `<path>.durable` is always complete.
//!
//! The thread runs at nice 19 ([`WRITER_NICE`]), so handing it a snapshot never takes a core
//! from the world or a robot; under load it falls behind and coalesces instead.
//!
//! Invariants: snapshots are written in the order they were taken, and when the disk is slower
//! than the hunt (or the thread gets no core) an unwritten older snapshot is replaced by the
//! newer one (only the newest matters for a resume); [`SnapshotWriter::finish`] returns once
//! the newest snapshot handed over is on disk and fsynced, and removes the spare. A write error is kept and returned by
//! the next [`SnapshotWriter::submit`] or by `finish`, so the world stops on it as it did when
//! it wrote in line.

use hfc_core::persist::{self, PersistError};
use serde::Serialize;
use std::fs::{File, OpenOptions};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often the newest snapshot is also written durably (`<path>.durable`, fsynced): what a
/// host crash can lose at most. One durable write costs about what every write cost when each
/// was fsynced (BENCHMARKS.md, "A tick's cost: the snapshot writer").
pub const DURABLE_EVERY: Duration = Duration::from_secs(1);

/// The files of one snapshot path (module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SnapshotFiles {
    /// The newest complete snapshot.
    pub path: PathBuf,
    /// The one before it.
    pub previous: PathBuf,
    /// The newest snapshot made durable (fsynced), at most [`DURABLE_EVERY`] old.
    pub durable: PathBuf,
    /// Where the next one is written (never read).
    pub spare: PathBuf,
}

impl SnapshotFiles {
    /// The files of the snapshot at `path`.
    pub fn of(path: &Path) -> SnapshotFiles {
        let with = |suffix: &str| {
            let mut p = path.as_os_str().to_owned();
            p.push(suffix);
            PathBuf::from(p)
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        SnapshotFiles {
            path: path.to_path_buf(),
            previous: with(".prev"),
            durable: with(".durable"),
            spare: persist::parent_dir(path).join(format!(".{name}.spare")),
        }
    }

    /// The files a reader may resume from, newest first while no host crashed.
    pub fn readable(&self) -> [&Path; 3] {
        [&self.path, &self.previous, &self.durable]
    }

    /// Every file a writer of this path can leave.
    pub fn all(&self) -> [&Path; 4] {
        [&self.path, &self.previous, &self.durable, &self.spare]
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PersistError + '_ {
    move |source| PersistError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Atomically exchange the names `a` and `b` (both must exist).
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        std::ffi::CString::new(p.as_os_str().as_bytes())
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    };
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both are NUL-terminated paths that live across the call; the system call only
    // reads them.
    let r = unsafe {
        libc::syscall(
            libc::SYS_renameat2,
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The file system has no `RENAME_EXCHANGE` (or the kernel no `renameat2`).
fn unsupported(e: &std::io::Error) -> bool {
    matches!(
        e.raw_os_error(),
        Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::EOPNOTSUPP)
    )
}

/// The disk side of the writer: the files and how far they are synced.
struct Disk {
    files: SnapshotFiles,
    /// `RENAME_EXCHANGE` works here (until it first fails as unsupported).
    exchange: bool,
    /// The newest write is not fsynced yet.
    unsynced: bool,
    /// When `<path>.durable` was last written.
    durable_at: Option<Instant>,
}

impl Disk {
    fn new(files: SnapshotFiles) -> Disk {
        Disk {
            files,
            exchange: true,
            unsynced: false,
            durable_at: None,
        }
    }

    /// Write one framed snapshot as the newest (module docs: one write), and durably when
    /// [`DURABLE_EVERY`] has passed.
    fn write(&mut self, bytes: &[u8]) -> Result<(), PersistError> {
        let f = &self.files;
        {
            let spare = OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(false)
                .open(&f.spare)
                .map_err(io(&f.spare))?;
            spare.write_all_at(bytes, 0).map_err(io(&f.spare))?;
            let len = bytes.len() as u64;
            if spare.metadata().map_err(io(&f.spare))?.len() != len {
                spare.set_len(len).map_err(io(&f.spare))?;
            }
        }
        self.unsynced = true;
        self.rotate()?;
        if self.durable_at.is_none_or(|t| t.elapsed() >= DURABLE_EVERY) {
            persist::atomic_write(&self.files.durable, bytes)?;
            self.durable_at = Some(Instant::now());
        }
        Ok(())
    }

    /// The spare becomes `<path>`, `<path>` becomes `<path>.prev`, `<path>.prev` the spare.
    fn rotate(&mut self) -> Result<(), PersistError> {
        let f = &self.files;
        if self.exchange {
            match exchange(&f.spare, &f.path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    // The first snapshot at this path.
                    return std::fs::rename(&f.spare, &f.path).map_err(io(&f.path));
                }
                Err(e) if unsupported(&e) => {
                    self.exchange = false;
                    return self.rotate();
                }
                Err(e) => return Err(io(&f.path)(e)),
            }
            return match exchange(&f.spare, &f.previous) {
                Ok(()) => Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    std::fs::rename(&f.spare, &f.previous).map_err(io(&f.previous))
                }
                Err(e) => Err(io(&f.previous)(e)),
            };
        }
        if f.path.exists() {
            std::fs::rename(&f.path, &f.previous).map_err(io(&f.previous))?;
        }
        std::fs::rename(&f.spare, &f.path).map_err(io(&f.path))
    }

    /// Make the newest snapshot durable (fsync `<path>` and its directory) and remove the
    /// spare: the end of the writer.
    fn close(&mut self) -> Result<(), PersistError> {
        let _ = std::fs::remove_file(&self.files.spare);
        if !std::mem::take(&mut self.unsynced) {
            return Ok(());
        }
        let path = &self.files.path;
        File::open(path)
            .and_then(|f| f.sync_all())
            .map_err(io(path))?;
        let dir = persist::parent_dir(path);
        persist::sync_dir(&dir).map_err(io(&dir))
    }
}

/// The writer thread's nice value. Woken at its normal priority it took the core from the
/// world or a robot at every hand-over, in the middle of the tick (BENCHMARKS.md, "A tick's
/// cost: the snapshot writer"); at this one it writes when a core is free or in its small
/// share of a busy one, and falls behind (coalescing) rather than delay the hunt.
pub const WRITER_NICE: libc::c_int = 19;

/// Set the calling thread's nice value to [`WRITER_NICE`] (Linux: nice is per thread) and
/// return its thread id. Best effort: a thread that cannot lower its priority writes at the
/// process's own.
fn lower_this_threads_priority() -> i32 {
    // SAFETY: gettid and setpriority take no pointers; setpriority on our own thread id only
    // changes this thread's scheduling weight.
    unsafe {
        let tid = libc::gettid();
        let _ = libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, WRITER_NICE);
        tid
    }
}

struct Slot<T> {
    pending: Option<T>,
    error: Option<PersistError>,
    closed: bool,
    /// The thread is writing one now.
    writing: bool,
    /// Snapshots handed over and replaced before they were written.
    coalesced: u64,
}

/// Writes snapshots of type `T` to one path from a background thread.
pub struct SnapshotWriter<T: Serialize + Send + 'static> {
    shared: Arc<(Mutex<Slot<T>>, Condvar)>,
    /// The writer thread's id once it runs (0 before), for [`SnapshotWriter::thread_id`].
    tid: Arc<AtomicI32>,
    thread: Option<JoinHandle<()>>,
    /// The writer's disk when no thread could be started (snapshots are written in line).
    inline: Option<Disk>,
    kind: &'static str,
}

impl<T: Serialize + Send + 'static> SnapshotWriter<T> {
    /// Start the writer of `files`; each snapshot is framed as `kind`.
    pub fn start(files: SnapshotFiles, kind: &'static str) -> Self {
        let shared = Arc::new((
            Mutex::new(Slot {
                pending: None,
                error: None,
                closed: false,
                writing: false,
                coalesced: 0,
            }),
            Condvar::new(),
        ));
        let worker = shared.clone();
        let tid = Arc::new(AtomicI32::new(0));
        let worker_tid = tid.clone();
        let mut disk = Disk::new(files.clone());
        let thread = std::thread::Builder::new()
            .name("snapshot-writer".into())
            .spawn(move || {
                worker_tid.store(lower_this_threads_priority(), Ordering::Release);
                let (lock, cv) = &*worker;
                loop {
                    let next = {
                        let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
                        while slot.pending.is_none() && !slot.closed {
                            slot = cv.wait(slot).unwrap_or_else(|p| p.into_inner());
                        }
                        match slot.pending.take() {
                            Some(s) => {
                                slot.writing = true;
                                s
                            }
                            None => break,
                        }
                    };
                    let result = persist::encode_json(&disk.files.path, kind, &next)
                        .and_then(|b| disk.write(&b));
                    let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
                    slot.writing = false;
                    if let Err(e) = result
                        && slot.error.is_none()
                    {
                        slot.error = Some(e);
                    }
                    cv.notify_all();
                }
                let result = disk.close();
                let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
                if let Err(e) = result
                    && slot.error.is_none()
                {
                    slot.error = Some(e);
                }
            })
            .ok();
        let inline = thread.is_none().then(|| Disk::new(files));
        SnapshotWriter {
            shared,
            tid,
            thread,
            inline,
            kind,
        }
    }

    /// The writer thread's id (Linux), once the thread has started; None before that and
    /// when snapshots are written in line. Its niced time is the process's own, not other
    /// work on the host ([`crate::ipc::HostLoad::excluding_thread`]).
    pub fn thread_id(&self) -> Option<i32> {
        Some(self.tid.load(Ordering::Acquire)).filter(|&t| t > 0)
    }

    /// Hand a snapshot over (replacing one not yet written). Returns an earlier write error.
    /// Without a writer thread (it could not be started) the snapshot is written in line.
    pub fn submit(&mut self, snapshot: T) -> Result<(), PersistError> {
        if let Some(disk) = &mut self.inline {
            let bytes = persist::encode_json(&disk.files.path, self.kind, &snapshot)?;
            return disk.write(&bytes);
        }
        let (lock, cv) = &*self.shared;
        let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(e) = slot.error.take() {
            return Err(e);
        }
        if slot.pending.replace(snapshot).is_some() {
            slot.coalesced += 1;
        }
        cv.notify_one();
        Ok(())
    }

    /// Wait until every snapshot handed over is written (or failed); not fsynced.
    pub fn flush(&self) {
        let (lock, cv) = &*self.shared;
        let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
        while self.thread.is_some() && (slot.pending.is_some() || slot.writing) {
            slot = cv.wait(slot).unwrap_or_else(|p| p.into_inner());
        }
    }

    /// Snapshots replaced before they reached the disk.
    pub fn coalesced(&self) -> u64 {
        let (lock, _) = &*self.shared;
        lock.lock().unwrap_or_else(|p| p.into_inner()).coalesced
    }

    /// Write what is pending, fsync the newest, stop the thread, and return the first write
    /// error.
    pub fn finish(mut self) -> Result<(), PersistError> {
        self.close();
        let (lock, _) = &*self.shared;
        match lock.lock().unwrap_or_else(|p| p.into_inner()).error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn close(&mut self) {
        if let Some(disk) = &mut self.inline
            && let Err(e) = disk.close()
        {
            let (lock, _) = &*self.shared;
            lock.lock()
                .unwrap_or_else(|p| p.into_inner())
                .error
                .get_or_insert(e);
        }
        self.inline = None;
        {
            let (lock, cv) = &*self.shared;
            lock.lock().unwrap_or_else(|p| p.into_inner()).closed = true;
            cv.notify_all();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl<T: Serialize + Send + 'static> Drop for SnapshotWriter<T> {
    fn drop(&mut self) {
        self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files(dir: &tempfile::TempDir) -> SnapshotFiles {
        SnapshotFiles::of(&dir.path().join("s"))
    }

    fn names(dir: &tempfile::TempDir) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn the_newest_snapshot_is_on_disk_after_finish_and_the_one_before_is_prev() {
        let dir = tempfile::tempdir().unwrap();
        let f = files(&dir);
        let mut w = SnapshotWriter::start(f.clone(), "snapshot");
        w.submit(1u32).unwrap();
        w.flush();
        assert_eq!(persist::read_json::<u32>(&f.path, "snapshot").unwrap(), 1);
        assert_eq!(
            persist::read_json::<u32>(&f.durable, "snapshot").unwrap(),
            1
        );
        for i in 2..50u32 {
            w.submit(i).unwrap();
        }
        w.finish().unwrap();
        let last: u32 = persist::read_json(&f.path, "snapshot").unwrap();
        assert_eq!(last, 49);
        let before: u32 = persist::read_json(&f.previous, "snapshot").unwrap();
        assert!(
            (1..49).contains(&before),
            "prev holds an older complete snapshot"
        );
        assert_eq!(
            names(&dir),
            ["s", "s.durable", "s.prev"],
            "no spare is left"
        );
    }

    #[test]
    fn every_write_leaves_path_and_prev_complete_and_in_order_also_when_sizes_change() {
        let dir = tempfile::tempdir().unwrap();
        let f = files(&dir);
        let mut disk = Disk::new(f.clone());
        // Lengths that grow and shrink: an in-place write over a longer spare must not leave
        // its tail behind.
        let values: Vec<String> = (0..40).map(|i| "x".repeat((i * 37) % 101)).collect();
        for (i, v) in values.iter().enumerate() {
            disk.write(&persist::encode_json(&f.path, "snapshot", v).unwrap())
                .unwrap();
            assert_eq!(
                &persist::read_json::<String>(&f.path, "snapshot").unwrap(),
                v
            );
            if i > 0 {
                let prev: String = persist::read_json(&f.previous, "snapshot").unwrap();
                assert_eq!(prev, values[i - 1], "write {i}");
            }
        }
        assert!(disk.exchange, "this file system exchanges names");
        disk.close().unwrap();
        assert!(!f.spare.exists());
    }

    #[test]
    fn a_torn_spare_is_overwritten_and_never_read() {
        let dir = tempfile::tempdir().unwrap();
        let f = files(&dir);
        let mut disk = Disk::new(f.clone());
        disk.write(&persist::encode_json(&f.path, "snapshot", &7u64).unwrap())
            .unwrap();
        // A world killed mid-write leaves a long, torn spare.
        std::fs::write(&f.spare, vec![0xAB; 4096]).unwrap();
        assert_eq!(persist::read_json::<u64>(&f.path, "snapshot").unwrap(), 7);
        let mut disk = Disk::new(f.clone());
        disk.write(&persist::encode_json(&f.path, "snapshot", &8u64).unwrap())
            .unwrap();
        assert_eq!(persist::read_json::<u64>(&f.path, "snapshot").unwrap(), 8);
        assert_eq!(
            persist::read_json::<u64>(&f.previous, "snapshot").unwrap(),
            7
        );
        // The spare now holds no snapshot the reader would take: it is not among the files
        // read, and what it holds is whatever was renamed away.
        assert!(!f.readable().contains(&f.spare.as_path()));
    }

    #[test]
    fn without_rename_exchange_the_writer_renames_as_before() {
        let dir = tempfile::tempdir().unwrap();
        let f = files(&dir);
        let mut disk = Disk::new(f.clone());
        disk.exchange = false;
        for i in 0..5u32 {
            disk.write(&persist::encode_json(&f.path, "snapshot", &i).unwrap())
                .unwrap();
        }
        assert_eq!(persist::read_json::<u32>(&f.path, "snapshot").unwrap(), 4);
        assert_eq!(
            persist::read_json::<u32>(&f.previous, "snapshot").unwrap(),
            3
        );
        disk.close().unwrap();
        assert_eq!(names(&dir), ["s", "s.durable", "s.prev"]);
    }

    #[test]
    fn a_write_error_is_returned_not_lost() {
        let dir = tempfile::tempdir().unwrap();
        // A path whose parent is a file: every write fails.
        let blocker = dir.path().join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let mut w = SnapshotWriter::start(SnapshotFiles::of(&blocker.join("s")), "snapshot");
        w.submit(1u32).unwrap();
        assert!(w.finish().is_err());
    }
}
