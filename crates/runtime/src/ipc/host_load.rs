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

use std::time::{Duration, Instant};

/// How long one sample of the host's CPU times covers.
pub const WINDOW: Duration = Duration::from_millis(100);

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

/// Whether the host was idle of niced work between two readings: niced processes took less
/// than [`NICE_SHARE_MAX`] of the time that passed. No time passed (the kernel's counters move
/// in ticks of 10 ms or so): not idle.
pub fn idle_between(before: CpuTimes, after: CpuTimes) -> bool {
    let total = after.total.saturating_sub(before.total);
    let nice = after.nice.saturating_sub(before.nice);
    total > 0 && (nice as f64) < NICE_SHARE_MAX * total as f64
}

/// Samples the host's CPU times once per [`WINDOW`] and keeps the verdict.
#[derive(Debug)]
pub struct HostLoad {
    last: Option<(Instant, CpuTimes)>,
    idle: bool,
}

impl Default for HostLoad {
    fn default() -> Self {
        Self::new()
    }
}

impl HostLoad {
    /// Not idle until a whole window was seen.
    pub fn new() -> HostLoad {
        HostLoad {
            last: None,
            idle: false,
        }
    }

    /// The verdict, reading `/proc/stat` if a window has passed since the last reading (one
    /// read of a small file every 100 ms; otherwise only a clock read).
    pub fn poll(&mut self, now: Instant) -> bool {
        if self
            .last
            .is_some_and(|(at, _)| now.duration_since(at) < WINDOW)
        {
            return self.idle;
        }
        let times = CpuTimes::read();
        self.observe(now, times);
        self.idle
    }

    /// Takes a reading made at `now` (None: unreadable, which counts as loaded).
    pub fn observe(&mut self, now: Instant, times: Option<CpuTimes>) {
        match times {
            Some(t) => {
                self.idle = self.last.is_some_and(|(_, before)| idle_between(before, t));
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
        assert!(polled.poll(t0 + WINDOW / 2));
    }
}
