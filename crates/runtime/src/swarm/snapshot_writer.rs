//! The world's snapshot writer: a thread that writes the per-iteration snapshot (framed JSON,
//! temp file, fsync, rename — [`hfc_core::persist::write_json`]) off the tick path, so the
//! lock-step never waits for the disk.
//!
//! Invariants: the file on disk is always a complete snapshot (or absent, with the previous
//! complete one as `<path>.prev`); snapshots are written in the order they were taken, and
//! when the disk is slower than the hunt an unwritten older snapshot is replaced by the newer
//! one (only the newest matters for a resume); [`SnapshotWriter::finish`] returns once the
//! newest snapshot handed over is on disk. A write error is kept and returned by the next
//! [`SnapshotWriter::submit`] or by `finish`, so the world stops on it as it did when it wrote
//! in line.

use hfc_core::persist::{self, PersistError};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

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
    thread: Option<JoinHandle<()>>,
    target: Target,
}

/// Where and how a snapshot is written.
#[derive(Clone)]
struct Target {
    path: PathBuf,
    previous: PathBuf,
    kind: &'static str,
}

impl Target {
    /// Keep the one on disk as `previous` until the new one is complete, then write it.
    fn write<T: Serialize>(&self, snapshot: &T) -> Result<(), PersistError> {
        if self.path.exists() {
            let _ = std::fs::rename(&self.path, &self.previous);
        }
        persist::write_json(&self.path, self.kind, snapshot)
    }
}

impl<T: Serialize + Send + 'static> SnapshotWriter<T> {
    /// Start the writer of `path`; each snapshot is framed as `kind`, and the one on disk
    /// before it is kept as `previous(path)` until it is complete.
    pub fn start(path: PathBuf, previous: PathBuf, kind: &'static str) -> Self {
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
        let target = Target {
            path,
            previous,
            kind,
        };
        let (worker, to) = (shared.clone(), target.clone());
        let thread = std::thread::Builder::new()
            .name("snapshot-writer".into())
            .spawn(move || {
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
                            None => return,
                        }
                    };
                    let result = to.write(&next);
                    let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
                    slot.writing = false;
                    if let Err(e) = result
                        && slot.error.is_none()
                    {
                        slot.error = Some(e);
                    }
                    cv.notify_all();
                }
            })
            .ok();
        SnapshotWriter {
            shared,
            thread,
            target,
        }
    }

    /// Hand a snapshot over (replacing one not yet written). Returns an earlier write error.
    /// Without a writer thread (it could not be started) the snapshot is written in line.
    pub fn submit(&mut self, snapshot: T) -> Result<(), PersistError> {
        let (lock, cv) = &*self.shared;
        let mut slot = lock.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(e) = slot.error.take() {
            return Err(e);
        }
        if self.thread.is_none() {
            drop(slot);
            return self.target.write(&snapshot);
        }
        if slot.pending.replace(snapshot).is_some() {
            slot.coalesced += 1;
        }
        cv.notify_all();
        Ok(())
    }

    /// Wait until every snapshot handed over is on disk (or failed).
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

    /// Write what is pending, stop the thread, and return the first write error.
    pub fn finish(mut self) -> Result<(), PersistError> {
        self.close();
        let (lock, _) = &*self.shared;
        match lock.lock().unwrap_or_else(|p| p.into_inner()).error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn close(&mut self) {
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

    #[test]
    fn the_newest_snapshot_is_on_disk_after_finish_and_the_one_before_is_prev() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s");
        let prev = dir.path().join("s.prev");
        let mut w = SnapshotWriter::start(path.clone(), prev.clone(), "snapshot");
        w.submit(1u32).unwrap();
        w.flush();
        assert_eq!(persist::read_json::<u32>(&path, "snapshot").unwrap(), 1);
        for i in 2..50u32 {
            w.submit(i).unwrap();
        }
        w.finish().unwrap();
        let last: u32 = persist::read_json(&path, "snapshot").unwrap();
        assert_eq!(last, 49);
        let before: u32 = persist::read_json(&prev, "snapshot").unwrap();
        assert!(
            (1..49).contains(&before),
            "prev holds an older complete snapshot"
        );
    }

    #[test]
    fn a_write_error_is_returned_not_lost() {
        let dir = tempfile::tempdir().unwrap();
        // A path whose parent is a file: every write fails.
        let blocker = dir.path().join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let path = blocker.join("s");
        let mut w = SnapshotWriter::start(path.clone(), blocker.join("s.prev"), "snapshot");
        w.submit(1u32).unwrap();
        assert!(w.finish().is_err());
    }
}
