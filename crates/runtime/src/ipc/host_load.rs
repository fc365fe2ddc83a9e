//! Whether the host has other work than the swarm: the signal behind
//! [`WaitStrategy::SpinWhileIdle`](super::WaitStrategy), the default wait of a swarm with more
//! processes than cores.
//!
//! A waiting process that spins (and yields) gains when the cores are the swarm's alone: the
//! tick that wakes it finds it running, with no wake-up and no switch. It loses badly when
//! other work shares the host: each yield may hand the core to that work for a whole time
//! slice (BENCHMARKS.md, "A tick's cost: the floor of one process per robot"). On the hosts
//! this project runs on, other work runs at a lowered priority (`nice`), and the kernel
//! counts the CPU time of every niced process apart (`/proc/stat`, the `nice` column), so the
//! share of that column over a short window tells the two cases apart without knowing the
//! swarm's own processes: [`HostLoad::poll`] reports the host idle while niced processes
//! took less than [`NICE_SHARE_MAX`] of the CPU time of the last [`WINDOW`].
//!
//! Invariants: the verdict starts as "not idle" and becomes idle only after a whole window
//! with no niced work, so a process that cannot read `/proc/stat` never spins; a swarm that
//! itself runs niced counts as loaded and blocks. Work at normal priority is not seen (it
//! cannot be told from the swarm's own): such a host must choose `--wait block`.
//!
//! Two details keep the verdict about *other* work, from the hunt's first ticks on:
//! - The first window is short ([`FIRST_WINDOW`]) and starts when the sampler does
//!   ([`HostLoad::started`]), so a hunt's first 100 ms do not all block while the first
//!   whole window fills (a 1,000-tick hunt of 4 hunters lasts about 50 ms; BENCHMARKS.md,
//!   "The host's first window").
//! - The process's own niced thread (the world's snapshot writer, nice 19) is taken out of
//!   the `nice` column ([`HostLoad::excluding_thread`]); counted, its occasional clock tick
//!   made about one window in ten of a long hunt block.

use std::time::{Duration, Instant};

/// How long one sample of the host's CPU times covers.
pub const WINDOW: Duration = Duration::from_millis(100);

/// How long the first sample covers: long enough for the kernel's counters (10 ms ticks) to
/// have moved on both cores, short enough to end before a hunt's first ticks are done.
pub const FIRST_WINDOW: Duration = Duration::from_millis(20);

/// The share of CPU time niced processes may take in a window for the host to count as idle.
pub const NICE_SHARE_MAX: f64 = 0.02;

/// The host's CPU times from the first line of `/proc/stat`, in clock ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuTimes {
    /// Time of niced processes (the `nice` column).
    pub nice: u64,
    /// Every column added up (busy and idle).
    pub total: u64,
}

impl CpuTimes {
    /// The `cpu` line of `/proc/stat`'s text (`cpu  user nice system idle …`); None if the
    /// text has no such line or a field is not a number.
    pub fn parse(stat: &str) -> Option<CpuTimes> {
        let line = stat.lines().find(|l| l.starts_with("cpu "))?;
        let fields: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .map(str::parse)
            .collect::<Result<_, _>>()
            .ok()?;
        // guest and guest_nice (the last two of ten) are already in user and nice.
        let counted = fields.len().min(8);
        Some(CpuTimes {
            nice: *fields.get(1)?,
            total: fields[..counted].iter().sum(),
        })
    }

    /// The host's times now.
    pub fn read() -> Option<CpuTimes> {
        Self::parse(&std::fs::read_to_string("/proc/stat").ok()?)
    }
}

/// The CPU time (user + system, clock ticks) of thread `tid` of this process, from
/// `/proc/self/task/<tid>/stat`'s text; None if it cannot be read.
pub fn thread_ticks(tid: i32) -> Option<u64> {
    parse_thread_ticks(&std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).ok()?)
}

/// `utime + stime` from a `/proc/<pid>/stat` line (fields 14 and 15; the command name in
/// parentheses may hold spaces, so fields are counted after its closing parenthesis).
fn parse_thread_ticks(stat: &str) -> Option<u64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace().skip(11);
    let utime: u64 = fields.next()?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some(utime + stime)
}

/// Whether the host was idle of niced work between two readings: niced processes took less
/// than [`NICE_SHARE_MAX`] of the time that passed. No time passed (the kernel's counters move
/// in ticks of 10 ms or so): not idle.
pub fn idle_between(before: CpuTimes, after: CpuTimes) -> bool {
    let total = after.total.saturating_sub(before.total);
    let nice = after.nice.saturating_sub(before.nice);
    total > 0 && (nice as f64) < NICE_SHARE_MAX * total as f64
}

/// Samples the host's CPU times once per [`WINDOW`] (the first time after [`FIRST_WINDOW`])
/// and keeps the verdict.
#[derive(Debug)]
pub struct HostLoad {
    last: Option<(Instant, CpuTimes)>,
    idle: bool,
    /// A verdict has been reached (later windows are [`WINDOW`] long).
    judged: bool,
    /// A niced thread of this process whose time is not other work.
    own_thread: Option<i32>,
}

impl Default for HostLoad {
    fn default() -> Self {
        Self::new()
    }
}

impl HostLoad {
    /// Not idle until a whole window was seen; the first reading is the first [`poll`].
    ///
    /// [`poll`]: HostLoad::poll
    pub fn new() -> HostLoad {
        HostLoad {
            last: None,
            idle: false,
            judged: false,
            own_thread: None,
        }
    }

    /// Not idle yet, with the first reading taken now: the first verdict comes
    /// [`FIRST_WINDOW`] from here.
    pub fn started() -> HostLoad {
        let mut load = HostLoad::new();
        load.observe(Instant::now(), CpuTimes::read());
        load
    }

    /// Takes thread `tid` of this process (a niced helper thread) out of the `nice` column
    /// from the next reading on. The last reading is corrected by the thread's time so far,
    /// so that the window in progress counts only the thread's time within it.
    pub fn excluding_thread(&mut self, tid: i32) {
        self.own_thread = Some(tid);
        if let Some((_, t)) = &mut self.last {
            t.nice = t.nice.saturating_sub(thread_ticks(tid).unwrap_or(0));
        }
    }

    /// The verdict, reading `/proc/stat` if a window has passed since the last reading (one
    /// read of a small file every 100 ms; otherwise only a clock read).
    pub fn poll(&mut self, now: Instant) -> bool {
        let window = if self.judged { WINDOW } else { FIRST_WINDOW };
        if self
            .last
            .is_some_and(|(at, _)| now.duration_since(at) < window)
        {
            return self.idle;
        }
        let mut times = CpuTimes::read();
        if let (Some(t), Some(tid)) = (&mut times, self.own_thread) {
            // Both counters are cumulative, so the difference is a cumulative count of the
            // other niced work (an unreadable thread, e.g. one that ended, takes nothing off).
            t.nice = t.nice.saturating_sub(thread_ticks(tid).unwrap_or(0));
        }
        self.observe(now, times);
        self.idle
    }

    /// Takes a reading made at `now` (None: unreadable, which counts as loaded).
    pub fn observe(&mut self, now: Instant, times: Option<CpuTimes>) {
        match times {
            Some(t) => {
                self.idle = self.last.is_some_and(|(_, before)| idle_between(before, t));
                self.judged |= self.last.is_some();
                self.last = Some((now, t));
            }
            None => {
                self.idle = false;
                self.last = Some((now, CpuTimes::default()));
            }
        }
    }

    /// The last verdict.
    pub fn idle(&self) -> bool {
        self.idle
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STAT: &str = "cpu  100 20 30 400 5 0 1 0 0 0\ncpu0 50 10 15 200 2 0 0 0 0 0\n";

    #[test]
    fn the_cpu_line_is_read_and_guest_time_not_counted_twice() {
        assert_eq!(
            CpuTimes::parse(STAT),
            Some(CpuTimes {
                nice: 20,
                total: 556
            })
        );
        assert_eq!(CpuTimes::parse("cpu0 1 2 3\n"), None, "no total line");
        assert_eq!(CpuTimes::parse("cpu  1 x 3\n"), None);
        assert!(CpuTimes::read().is_some(), "this host's /proc/stat");
    }

    #[test]
    fn niced_work_makes_the_host_loaded() {
        let t0 = CpuTimes {
            nice: 1000,
            total: 10_000,
        };
        let quiet = CpuTimes {
            nice: 1000,
            total: 10_020,
        };
        let build = CpuTimes {
            nice: 1010,
            total: 10_020,
        };
        assert!(idle_between(t0, quiet));
        assert!(!idle_between(t0, build));
        assert!(!idle_between(t0, t0), "no time passed");
    }

    #[test]
    fn the_verdict_starts_loaded_and_follows_the_windows() {
        let t0 = Instant::now();
        let mut load = HostLoad::new();
        assert!(!load.idle());
        let at = |nice, total| Some(CpuTimes { nice, total });
        load.observe(t0, at(0, 100));
        assert!(!load.idle(), "one reading is not a window");
        load.observe(t0 + WINDOW, at(0, 120));
        assert!(load.idle());
        load.observe(t0 + 2 * WINDOW, at(5, 140));
        assert!(!load.idle(), "a niced process ran");
        load.observe(t0 + 3 * WINDOW, None);
        assert!(!load.idle(), "unreadable counts as loaded");
        // Within a window the verdict is kept without reading.
        let mut polled = HostLoad::new();
        polled.observe(t0, at(0, 100));
        polled.idle = true;
        assert!(polled.poll(t0 + FIRST_WINDOW / 2));
    }

    #[test]
    fn the_first_window_is_short_and_later_ones_whole() {
        let t0 = Instant::now();
        let mut load = HostLoad::new();
        load.observe(t0, Some(CpuTimes::default()));
        load.poll(t0 + FIRST_WINDOW / 2);
        assert_eq!(
            load.last.map(|(at, _)| at),
            Some(t0),
            "inside the first window"
        );
        let t1 = t0 + FIRST_WINDOW;
        load.poll(t1);
        assert_eq!(
            load.last.map(|(at, _)| at),
            Some(t1),
            "the first window ended"
        );
        assert!(load.judged);
        load.poll(t1 + FIRST_WINDOW);
        assert_eq!(load.last.map(|(at, _)| at), Some(t1), "now a whole window");
        load.poll(t1 + WINDOW);
        assert_eq!(load.last.map(|(at, _)| at), Some(t1 + WINDOW));
        let started = HostLoad::started();
        assert!(started.last.is_some() && !started.idle() && !started.judged);
    }

    #[test]
    fn a_threads_ticks_are_read_after_its_name() {
        let line = "4242 (snapshot (w) x) S 1 2 3 4 5 6 7 8 9 10 31 7 0 0 39 19 1 0";
        assert_eq!(parse_thread_ticks(line), Some(38));
        assert_eq!(parse_thread_ticks("4242 (x) S 1 2"), None);
        let tid = this_thread();
        let before = thread_ticks(tid).expect("this thread's stat");
        assert!(work_until_counted(tid) > before);
    }

    fn this_thread() -> i32 {
        // SAFETY: gettid takes no arguments.
        unsafe { libc::gettid() }
    }

    /// Works on this thread until the kernel counts it a clock tick more than at the start
    /// (at most 10 s); the thread's ticks then.
    fn work_until_counted(tid: i32) -> u64 {
        let before = thread_ticks(tid).expect("this thread's stat");
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut x = 0u64;
        loop {
            let now = thread_ticks(tid).unwrap();
            if now != before {
                return now;
            }
            assert!(
                Instant::now() < deadline,
                "10 s of work and no tick counted"
            );
            for _ in 0..100_000 {
                x = std::hint::black_box(x.wrapping_add(1));
            }
        }
    }

    #[test]
    fn an_excluded_threads_time_so_far_comes_off_the_window_in_progress() {
        let tid = this_thread();
        let so_far = work_until_counted(tid);
        let mut load = HostLoad::new();
        load.observe(
            Instant::now(),
            Some(CpuTimes {
                nice: 1_000_000,
                total: 2_000_000,
            }),
        );
        load.excluding_thread(tid);
        let nice = load.last.unwrap().1.nice;
        assert!(nice <= 1_000_000 - so_far, "{nice}");
        assert_eq!(load.own_thread, Some(tid));
    }
}
