//! The tick clock: one small file of shared memory beside a swarm's iceoryx2 services, through
//! which the world wakes all its robots with one futex broadcast per tick and the robots'
//! answers wake the world once, when the last one it waits for is in.
//!
//! Why: an iceoryx2 0.10 event service notifies listener by listener, one Unix datagram per
//! listener that blocked, and a listener's timed wait costs `fcntl`, `setsockopt` and two
//! receives. At N robots that block, a tick cost N sends, N such waits and up to N wake-ups
//! of the world, each answer waking it again (BENCHMARKS.md, "A tick's cost: the tick
//! clock"). The clock replaces the *wake-ups* only. Every message still travels through
//! iceoryx2 and passes every check it passed before (sender, generation, tick, …), so a clock
//! that lies, or a stranger writing into its file, can delay a wait by one bounded timeout
//! but never change what a process admits.
//!
//! The file (`/dev/shm/hfc_<swarm-id>_v<LAYOUT_VERSION>_<root hash>.clock`, [`CLOCK_BYTES`]
//! bytes) holds 32-bit words:
//! - `magic`, `version`: [`CLOCK_MAGIC`], [`CLOCK_VERSION`]; a file with others is not used;
//! - `world_pid`: the process that ticks through this clock (the world writes it at start);
//! - `tick`: raised by the world after it sent each world tick; robots sleep on it;
//! - `answers`: raised by each robot after it sent each state; the world sleeps on it;
//! - `expected`: the value of `answers` at which the world wants to be woken;
//! - `host_idle`: 1 while the world sees no other load on the host ([`super::HostLoad`]),
//!   so that a process waiting with [`WaitStrategy::SpinWhileIdle`](super::WaitStrategy)
//!   may spin before it sleeps; 0 (a fresh file, or a world that does not sample) blocks;
//! - `counting[k]`: the pid of the process that raises `answers` for robot slot k.
//!
//! Invariants: a receiver reads its word *before* it polls its subscriber and sleeps only
//! while the word still holds what it read ([`ClockWord::mark`], [`ClockWord::sleep`]), and a
//! sender raises the word *after* its message is in the subscriber's queue, so a message sent
//! after a poll always ends the sleep that follows; every sleep is bounded. A robot uses the
//! clock only while the ticks it receives come from the clock's `world_pid` (not through a
//! bridge); the world sleeps on the clock only while every robot it waits for is counted
//! (`counting[k]` is the registered pid of slot k), else it waits on iceoryx2's listener as
//! before. The world creates the file and removes it when its hunt ends; the launcher removes
//! it when the swarm ends (the file is this crate's own; iceoryx2's files are never removed by
//! hand). A file left behind by a process that was killed (a world run alone, a launcher
//! killed with SIGKILL) is removed by the next world of any swarm on the host
//! ([`TickClock::remove_abandoned`]): a clock whose world and every robot it counted are gone
//! belongs to no running swarm (a swarm whose world is restarting still has live robots).

use std::fs::{File, OpenOptions};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use shm_layout::{LAYOUT_VERSION, MAX_ROBOTS};

use super::{IpcError, SwarmScope};

/// The first word of a clock file.
pub const CLOCK_MAGIC: u32 = 0x6866_636b; // "hfck"

/// The clock file's own format version (the file name carries the message layout's).
pub const CLOCK_VERSION: u32 = 1;

/// Words before the per-slot table.
const HEAD_WORDS: usize = 16;

/// Size of a clock file: the head and one word per robot slot.
pub const CLOCK_BYTES: usize = 4 * (HEAD_WORDS + MAX_ROBOTS);

/// The words of a clock file, as mapped.
#[repr(C)]
struct Page {
    magic: AtomicU32,
    version: AtomicU32,
    world_pid: AtomicU32,
    tick: AtomicU32,
    answers: AtomicU32,
    expected: AtomicU32,
    host_idle: AtomicU32,
    _reserved: [AtomicU32; HEAD_WORDS - 7],
    counting: [AtomicU32; MAX_ROBOTS],
}

const _: () = assert!(std::mem::size_of::<Page>() == CLOCK_BYTES);

/// A mapped clock file.
#[derive(Debug)]
pub struct TickClock {
    map: memmap2::MmapRaw,
    path: PathBuf,
}

/// One futex word of a clock: a value that only grows (wrapping), and the sleep on it; with
/// the clock's `host_idle` word, which says whether a waiter may spin first.
#[derive(Debug, Clone, Copy)]
pub struct ClockWord<'a> {
    word: &'a AtomicU32,
    host_idle: &'a AtomicU32,
}

impl ClockWord<'_> {
    /// The word's value now; read it before polling, then [`ClockWord::sleep`] on it.
    pub fn mark(&self) -> u32 {
        self.word.load(Ordering::SeqCst)
    }

    /// Whether the world last saw the host free of other load ([`TickClock::set_host_idle`]).
    pub fn host_idle(&self) -> bool {
        self.host_idle.load(Ordering::Relaxed) == 1
    }

    /// Sleeps while the word still holds `mark`, at most `timeout` (a wake-up, a signal or a
    /// changed value ends it at once). Returns `Err` only when a signal interrupted it.
    pub fn sleep(&self, mark: u32, timeout: Duration) -> Result<(), Interrupted> {
        let ts = libc::timespec {
            tv_sec: timeout.as_secs().min(i64::MAX as u64) as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: the word lives in a mapping that outlives `self`; FUTEX_WAIT only reads it.
        // Not FUTEX_PRIVATE: the waker is another process mapping the same file.
        let rc = unsafe {
            libc::syscall(
                libc::SYS_futex,
                self.word.as_ptr(),
                libc::FUTEX_WAIT,
                mark,
                &ts as *const libc::timespec,
                std::ptr::null::<u32>(),
                0u32,
            )
        };
        if rc == -1 && std::io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) {
            return Err(Interrupted);
        }
        // 0 (woken), EAGAIN (the value had changed), ETIMEDOUT: the caller polls again.
        Ok(())
    }

    /// Raises the word by one and wakes up to `sleepers` processes sleeping on it; returns the
    /// new value.
    fn raise(&self, sleepers: i32) -> u32 {
        let v = self.word.fetch_add(1, Ordering::SeqCst).wrapping_add(1);
        wake(self.word, sleepers);
        v
    }
}

/// Where clock files live (shared memory, beside iceoryx2's segments).
const CLOCK_DIR: &str = "/dev/shm";

/// Whether a process `pid` exists (a zombie counts: it may still be reaped and replaced).
fn process_exists(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    // SAFETY: signal 0 sends nothing; it only asks whether the process exists.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// A sleep on a clock word was ended by a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interrupted;

fn wake(word: &AtomicU32, sleepers: i32) {
    // SAFETY: as in `ClockWord::sleep`; FUTEX_WAKE does not touch the word.
    unsafe {
        libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, sleepers);
    }
}

impl TickClock {
    /// The clock file of `scope`'s swarm: in `/dev/shm`, named by the swarm id, the layout
    /// version and the scope's iceoryx2 root (a test swarm in its own root has its own clock).
    pub fn path_of(scope: &SwarmScope) -> PathBuf {
        let root = scope.root_path();
        let mut h: u32 = 0x811c_9dc5;
        for b in root.as_os_str().as_encoded_bytes() {
            h = (h ^ u32::from(*b)).wrapping_mul(0x0100_0193);
        }
        PathBuf::from(format!(
            "{CLOCK_DIR}/hfc_{}_v{LAYOUT_VERSION}_{h:08x}.clock",
            scope.swarm_id()
        ))
    }

    /// The world's side: opens (creating it if need be) the swarm's clock and names this
    /// process its ticking world. A restarted world takes over its predecessor's file and
    /// counters.
    pub fn create(scope: &SwarmScope) -> Result<TickClock, IpcError> {
        let path = Self::path_of(scope);
        let removed = Self::remove_abandoned(Path::new(CLOCK_DIR), &path);
        if !removed.is_empty() {
            tracing::info!(
                files = removed.len(),
                "removed the tick clocks of swarms that are over"
            );
        }
        let fail = |e: std::io::Error| IpcError::Clock {
            path: path.clone(),
            reason: e.to_string(),
        };
        // The user's only, as iceoryx2's segments are.
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o600)
            .open(&path)
            .map_err(fail)?;
        if file.metadata().map_err(fail)?.len() < CLOCK_BYTES as u64 {
            file.set_len(CLOCK_BYTES as u64).map_err(fail)?;
        }
        let clock = Self::map(&file, &path)?;
        let page = clock.page();
        // The pid before the magic: a file with the magic and no live pid is abandoned
        // (`remove_abandoned`).
        page.world_pid.store(std::process::id(), Ordering::SeqCst);
        // Blocking until this world has sampled the host itself.
        page.host_idle.store(0, Ordering::Relaxed);
        page.version.store(CLOCK_VERSION, Ordering::SeqCst);
        page.magic.store(CLOCK_MAGIC, Ordering::SeqCst);
        Ok(clock)
    }

    /// A robot's side: the swarm's clock if a world made one on this host (None otherwise: the
    /// robot then waits on iceoryx2's listeners alone).
    pub fn open(scope: &SwarmScope) -> Option<TickClock> {
        let path = Self::path_of(scope);
        let file = OpenOptions::new().read(true).write(true).open(&path).ok()?;
        if file.metadata().ok()?.len() < CLOCK_BYTES as u64 {
            return None;
        }
        let clock = Self::map(&file, &path).ok()?;
        let page = clock.page();
        (page.magic.load(Ordering::SeqCst) == CLOCK_MAGIC
            && page.version.load(Ordering::SeqCst) == CLOCK_VERSION)
            .then_some(clock)
    }

    /// Removes the clock file of `scope`'s swarm (the launcher, when the swarm has ended).
    pub fn remove(scope: &SwarmScope) {
        let _ = std::fs::remove_file(Self::path_of(scope));
    }

    /// Removes, in `dir`, the clock files (`hfc_*.clock`) of this user that belong to no
    /// running swarm: of this format, with a world process that is gone and no robot process
    /// in the slot table that still exists. `keep` (the caller's own clock) is never removed,
    /// nor a file of another format, another user, or one being created (not yet marked).
    /// Returns the removed paths. A swarm whose world is being restarted keeps its file: its
    /// robots live. A pid reused by an unrelated process keeps a file too (it errs on the
    /// side of leaving a file of 4 KiB).
    pub fn remove_abandoned(dir: &Path, keep: &Path) -> Vec<PathBuf> {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return Vec::new();
        };
        // SAFETY: getuid(2) cannot fail.
        let uid = unsafe { libc::getuid() };
        let mut removed = Vec::new();
        for entry in entries.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if !(name.starts_with("hfc_") && name.ends_with(".clock")) {
                continue;
            }
            let path = entry.path();
            if path == keep {
                continue;
            }
            use std::os::unix::fs::MetadataExt;
            if !entry.metadata().is_ok_and(|m| m.uid() == uid) {
                continue;
            }
            let Ok(bytes) = std::fs::read(&path) else {
                continue;
            };
            if bytes.len() < CLOCK_BYTES {
                continue;
            }
            let word = |i: usize| {
                u32::from_ne_bytes(bytes[4 * i..4 * i + 4].try_into().unwrap_or_default())
            };
            if word(0) != CLOCK_MAGIC || word(1) != CLOCK_VERSION {
                continue;
            }
            let pids =
                std::iter::once(word(2)).chain((0..MAX_ROBOTS).map(|k| word(HEAD_WORDS + k)));
            if pids.filter(|&p| p != 0).any(process_exists) {
                continue;
            }
            if std::fs::remove_file(&path).is_ok() {
                removed.push(path);
            }
        }
        removed
    }

    fn map(file: &File, path: &Path) -> Result<TickClock, IpcError> {
        let map = memmap2::MmapOptions::new()
            .len(CLOCK_BYTES)
            .map_raw(file)
            .map_err(|e| IpcError::Clock {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
        Ok(TickClock {
            map,
            path: path.to_path_buf(),
        })
    }

    fn page(&self) -> &Page {
        // SAFETY: the mapping is CLOCK_BYTES long, page-aligned, shared and writable, and
        // lives as long as `self`; every field is an atomic u32, for which any bit pattern
        // (a fresh file's zeros, another process's writes) is valid.
        unsafe { &*(self.map.as_mut_ptr() as *const Page) }
    }

    /// Where the file is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The process that ticks through this clock (0: none yet).
    pub fn world_pid(&self) -> u32 {
        self.page().world_pid.load(Ordering::SeqCst)
    }

    /// The word robots sleep on: raised once per world tick.
    pub fn tick(&self) -> ClockWord<'_> {
        self.word(&self.page().tick)
    }

    /// The word the world sleeps on: raised once per robot state.
    pub fn answers(&self) -> ClockWord<'_> {
        self.word(&self.page().answers)
    }

    fn word<'a>(&'a self, word: &'a AtomicU32) -> ClockWord<'a> {
        ClockWord {
            word,
            host_idle: &self.page().host_idle,
        }
    }

    /// The world: whether it sees the host free of other load, for every waiter on this
    /// clock ([`ClockWord::host_idle`]).
    pub fn set_host_idle(&self, idle: bool) {
        self.page()
            .host_idle
            .store(u32::from(idle), Ordering::Relaxed);
    }

    /// The world, after it sent a tick: it wants waking once `awaited` answers past `base`
    /// are in, and it wakes every robot sleeping on the tick word (one system call for all).
    /// `base` is the answer count read *before* the tick was sent: a robot may answer before
    /// this call, and a count read after its answer would wait for one answer too many.
    pub fn ticked(&self, base: u32, awaited: usize) {
        let page = self.page();
        page.expected
            .store(base.wrapping_add(awaited as u32), Ordering::SeqCst);
        self.word(&page.tick).raise(i32::MAX);
    }

    /// The world: `n` of the robots it waited for will not answer this tick (missed); the
    /// last of the others wakes it.
    pub fn expect_fewer(&self, n: usize) {
        if n > 0 {
            self.page().expected.fetch_sub(n as u32, Ordering::SeqCst);
        }
    }

    /// A robot, after it sent its state: counts the answer, and wakes the world if it was the
    /// last the world waited for (or later than that).
    pub fn answered(&self) {
        let page = self.page();
        let v = page.answers.fetch_add(1, Ordering::SeqCst).wrapping_add(1);
        let expected = page.expected.load(Ordering::SeqCst);
        // Wrapping comparison: `v` at or past `expected`.
        if v.wrapping_sub(expected) < u32::MAX / 2 {
            wake(&page.answers, 1);
        }
    }

    /// A robot: its process (`pid`) raises `answers` for slot `slot` from now on.
    pub fn count_for(&self, slot: usize, pid: u32) {
        if let Some(w) = self.page().counting.get(slot) {
            w.store(pid, Ordering::SeqCst);
        }
    }

    /// Whether process `pid` said it raises `answers` for slot `slot`. Never for pid 0: a
    /// slot nobody wrote holds 0, and 0 is also what a remote robot (behind a bridge, which
    /// raises nothing) reports as its pid.
    pub fn counts(&self, slot: usize, pid: u32) -> bool {
        pid != 0
            && self
                .page()
                .counting
                .get(slot)
                .is_some_and(|w| w.load(Ordering::SeqCst) == pid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::testing::TestSwarm;

    #[test]
    fn the_file_is_named_by_swarm_layout_and_root() {
        let a = TestSwarm::new("clock-name");
        let b = a.beside("clock-name-2");
        let c = TestSwarm::new("clock-name");
        let pa = TickClock::path_of(&a.scope);
        assert!(pa.starts_with("/dev/shm"));
        let name = pa.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.contains(a.scope.swarm_id()), "{name}");
        assert!(name.contains(&format!("_v{LAYOUT_VERSION}_")), "{name}");
        assert_ne!(pa, TickClock::path_of(&b.scope), "another swarm id");
        // Same id prefix in another root: another file.
        let same_id = SwarmScope::with_root(a.scope.swarm_id(), &c.scope.root_path()).unwrap();
        assert_ne!(pa, TickClock::path_of(&same_id), "another iceoryx2 root");
    }

    #[test]
    fn world_and_robot_share_the_words() {
        let swarm = TestSwarm::new("clock-words");
        assert!(TickClock::open(&swarm.scope).is_none(), "no world yet");
        let world = TickClock::create(&swarm.scope).expect("create");
        let robot = TickClock::open(&swarm.scope).expect("open");
        assert_eq!(robot.world_pid(), std::process::id());
        let (tick0, answers0) = (robot.tick().mark(), world.answers().mark());
        world.ticked(answers0, 2);
        assert_eq!(robot.tick().mark(), tick0.wrapping_add(1));
        robot.answered();
        robot.answered();
        assert_eq!(world.answers().mark(), answers0.wrapping_add(2));
        assert!(!world.counts(3, 77));
        robot.count_for(3, 77);
        assert!(world.counts(3, 77));
        assert!(!world.counts(3, 78), "another process");
        assert!(!world.counts(MAX_ROBOTS, 77), "no such slot");
        assert!(
            !world.counts(4, 0),
            "an unwritten slot is not a remote robot's"
        );
        // A restarted world takes the file over, counters and all.
        drop(world);
        let again = TickClock::create(&swarm.scope).expect("create again");
        assert_eq!(again.tick().mark(), tick0.wrapping_add(1));
        assert!(again.counts(3, 77));
        // The host-load verdict reaches every waiter's words.
        assert!(!robot.tick().host_idle(), "a fresh clock blocks");
        again.set_host_idle(true);
        assert!(robot.tick().host_idle() && robot.answers().host_idle());
        again.set_host_idle(false);
        assert!(!robot.tick().host_idle());
        TickClock::remove(&swarm.scope);
        assert!(TickClock::open(&swarm.scope).is_none(), "removed");
    }

    #[test]
    fn a_file_of_another_format_is_not_used() {
        let swarm = TestSwarm::new("clock-foreign");
        let path = TickClock::path_of(&swarm.scope);
        std::fs::write(&path, vec![0xAB; CLOCK_BYTES]).unwrap();
        assert!(TickClock::open(&swarm.scope).is_none(), "wrong magic");
        std::fs::write(&path, [0u8; 16]).unwrap();
        assert!(TickClock::open(&swarm.scope).is_none(), "too short");
        TickClock::remove(&swarm.scope);
    }

    #[test]
    fn a_sleeper_wakes_on_a_raise_not_at_its_timeout() {
        let swarm = TestSwarm::new("clock-wake");
        let world = TickClock::create(&swarm.scope).expect("create");
        // A changed word ends the sleep at once.
        let mark = world.tick().mark();
        world.ticked(world.answers().mark(), 0);
        let t0 = std::time::Instant::now();
        world.tick().sleep(mark, Duration::from_secs(30)).unwrap();
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "slept on a changed word"
        );
        // A sleeper on the answer word is woken by the answer that completes the count.
        let scope = swarm.scope.clone();
        let base = world.answers().mark();
        world.ticked(base, 1);
        let sleeper = std::thread::spawn(move || {
            let robot_side = TickClock::open(&scope).expect("open");
            let t0 = std::time::Instant::now();
            robot_side
                .answers()
                .sleep(base, Duration::from_secs(30))
                .unwrap();
            t0.elapsed()
        });
        std::thread::sleep(Duration::from_millis(50));
        let robot = TickClock::open(&swarm.scope).expect("open");
        robot.answered();
        let slept = sleeper.join().unwrap();
        assert!(slept < Duration::from_secs(20), "not woken: {slept:?}");
        TickClock::remove(&swarm.scope);
    }

    /// A clock file's bytes: this format, world `world`, robot pids `(slot, pid)`.
    fn clock_bytes(magic: u32, world: u32, robots: &[(usize, u32)]) -> Vec<u8> {
        let mut words = vec![0u32; CLOCK_BYTES / 4];
        words[0] = magic;
        words[1] = CLOCK_VERSION;
        words[2] = world;
        for &(slot, pid) in robots {
            words[HEAD_WORDS + slot] = pid;
        }
        words.iter().flat_map(|w| w.to_ne_bytes()).collect()
    }

    /// The pid of a process that has exited and been reaped.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true")
            .spawn()
            .expect("run true");
        let pid = child.id();
        child.wait().expect("reap");
        assert!(!process_exists(pid), "pid {pid} reused at once");
        pid
    }

    #[test]
    fn only_clocks_of_swarms_that_are_over_are_removed() {
        let dir = tempfile::tempdir().expect("temp dir");
        let (dead, me) = (dead_pid(), std::process::id());
        let file = |name: &str, bytes: Vec<u8>| {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            p
        };
        let over = file(
            "hfc_a_v1_0.clock",
            clock_bytes(CLOCK_MAGIC, dead, &[(3, dead)]),
        );
        let never_ticked = file("hfc_b_v1_0.clock", clock_bytes(CLOCK_MAGIC, 0, &[]));
        let world_alive = file("hfc_c_v1_0.clock", clock_bytes(CLOCK_MAGIC, me, &[]));
        // The world is restarting: its robots still run.
        let robot_alive = file(
            "hfc_d_v1_0.clock",
            clock_bytes(CLOCK_MAGIC, dead, &[(MAX_ROBOTS - 1, me)]),
        );
        let foreign = file("hfc_e_v1_0.clock", clock_bytes(0xAB, dead, &[]));
        let being_created = file("hfc_f_v1_0.clock", Vec::new());
        let not_a_clock = file("hfc_g_v1_0.other", clock_bytes(CLOCK_MAGIC, dead, &[]));
        let own = file("hfc_h_v1_0.clock", clock_bytes(CLOCK_MAGIC, dead, &[]));
        let mut removed = TickClock::remove_abandoned(dir.path(), &own);
        removed.sort();
        assert_eq!(removed, vec![over.clone(), never_ticked.clone()]);
        assert!(!over.exists() && !never_ticked.exists());
        for kept in [
            world_alive,
            robot_alive,
            foreign,
            being_created,
            not_a_clock,
            own,
        ] {
            assert!(kept.exists(), "{} removed", kept.display());
        }
    }

    #[test]
    fn the_next_world_removes_a_clock_left_by_a_killed_one() {
        let killed = TestSwarm::new("clock-killed");
        let next = TestSwarm::new("clock-next");
        let left = TickClock::path_of(&killed.scope);
        // What a world killed with SIGKILL leaves: its file, its pid and its robots' pids.
        std::fs::write(
            &left,
            clock_bytes(CLOCK_MAGIC, dead_pid(), &[(0, dead_pid())]),
        )
        .unwrap();
        let running = TestSwarm::new("clock-running");
        let _live = TickClock::create(&running.scope).expect("a running swarm's clock");
        let _clock = TickClock::create(&next.scope).expect("create");
        assert!(!left.exists(), "the killed world's clock is still there");
        assert!(
            TickClock::path_of(&running.scope).exists(),
            "a running swarm's clock was removed"
        );
        TickClock::remove(&next.scope);
        TickClock::remove(&running.scope);
    }
}
