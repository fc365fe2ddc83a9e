//! The step threads of a [`VecHunt`](super::VecHunt): a pool whose caller never waits for work
//! that no other thread has started.
//!
//! A job is `n` chunks, numbered 0..n, and a function that runs one chunk. [`StepPool::run`]
//! publishes the job, then the calling thread claims chunks from a claim counter itself, like
//! every pool thread; when no chunk is left to claim it waits only for the chunks that other
//! threads claimed and are running. A pool thread that is slow to wake (or asleep, or
//! descheduled) claims nothing and so costs the step nothing beyond the wake-up call; this is
//! what a rayon scope cannot do, since a scope waits for every job spawned into it to be run
//! (BENCHMARKS.md, "VecHunt's threads at 16 envs").
//!
//! Waiting between jobs: a pool thread spins for at most [`SPIN`] before it parks, but only
//! while `HostIdle` sees no work on the host besides this process's and there are no more
//! threads than cores; otherwise it parks at once. Waking a parked thread on another core takes
//! tens of microseconds on a virtual machine, a large share of a small step, and a kernel that
//! packs wake-ups onto the waker's core may put the woken thread on the caller's own core,
//! where it only takes turns with the caller. So a spinning pool thread that finds itself on
//! the core the caller last ran on moves off it (its affinity becomes the allowed set minus that
//! core) instead of taking the caller's time.
//!
//! Invariants: every chunk of a job runs exactly once, on whichever thread claimed it; `run`
//! returns only when every chunk has finished, and no thread reads the job after that (a claim
//! past the end fails without touching it), so the job may borrow the caller's data; a panic
//! in a chunk is caught and reported, never unwinds through a pool thread; which thread runs a
//! chunk never changes what the chunk computes.

use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a pool thread spins for the next job before it parks (idle host only). A few
/// 16-env steps' worth, so that a caller stepping in a loop with a short gap between steps (a
/// small policy's forward pass) finds the thread running.
pub const SPIN: Duration = Duration::from_micros(200);

/// One job: run chunk `i`.
struct Job<'a> {
    run: &'a (dyn Fn(usize) + Sync),
}

/// What the caller and the pool threads share.
struct Shared {
    /// The claim word: the job's chunk count in the high 32 bits, the next unclaimed chunk in
    /// the low 32 (a claim is one `fetch_add`; it succeeds while low < high).
    claims: AtomicU64,
    /// Chunks of the current job finished by pool threads.
    done: AtomicUsize,
    /// The current job, valid while a claim can succeed (and until its claimed chunks are
    /// done); points into [`StepPool::run`]'s frame.
    job: AtomicPtr<Job<'static>>,
    /// A chunk panicked on a pool thread in the current job.
    panicked: AtomicBool,
    /// The core the caller last published a job from (`usize::MAX`: unknown).
    caller_cpu: AtomicUsize,
    /// Whether pool threads may spin between jobs ([`HostIdle`]'s verdict, and no more threads
    /// than cores).
    spin: AtomicBool,
    stop: AtomicBool,
    /// Per pool thread: it is parked or about to park (the caller then unparks it).
    parked: Vec<AtomicBool>,
}

const LOW: u64 = 0xffff_ffff;

impl Shared {
    fn open(&self) -> bool {
        let w = self.claims.load(Ordering::Acquire);
        (w & LOW) < (w >> 32)
    }

    /// Claims one chunk of the current job: its index, or None when none is left.
    fn claim(&self) -> Option<usize> {
        if !self.open() {
            return None;
        }
        let w = self.claims.fetch_add(1, Ordering::Acquire);
        let (i, n) = (w & LOW, w >> 32);
        (i < n).then_some(i as usize)
    }
}

/// `threads − 1` pool threads started once; the caller of [`StepPool::run`] is the last.
pub struct StepPool {
    shared: Arc<Shared>,
    threads: Vec<(Thread, JoinHandle<()>)>,
    cores: usize,
}

impl StepPool {
    /// A pool of `workers` threads besides the caller's (at least 1).
    pub fn new(workers: usize) -> std::io::Result<StepPool> {
        let shared = Arc::new(Shared {
            claims: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            panicked: AtomicBool::new(false),
            caller_cpu: AtomicUsize::new(usize::MAX),
            spin: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            parked: (0..workers).map(|_| AtomicBool::new(false)).collect(),
        });
        let mut pool = StepPool {
            shared: shared.clone(),
            threads: Vec::with_capacity(workers),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        for k in 0..workers {
            let shared = shared.clone();
            let handle = std::thread::Builder::new()
                .name(format!("vec-hunt-{k}"))
                .spawn(move || worker(&shared, k))?;
            pool.threads.push((handle.thread().clone(), handle));
        }
        Ok(pool)
    }

    /// Runs `f(0)`, …, `f(n − 1)` on the caller and the pool threads, each exactly once;
    /// returns when all have finished. False if one panicked. `n` must be below 2³² (a
    /// VecHunt's chunks are at most its 65,536 envs).
    pub fn run(&mut self, n: usize, f: &(dyn Fn(usize) + Sync)) -> bool {
        let n = u32::try_from(n).expect("at most 2^32 − 1 chunks") as u64;
        let spin = self.threads.len() < self.cores && HostIdle::poll_shared(Instant::now());
        let sh = &*self.shared;
        sh.spin.store(spin, Ordering::Relaxed);
        let job = Job { run: f };
        // SAFETY (of the lifetime erased here): the pointer is read only by a thread holding a
        // successful claim of this job, and this function returns only after every claimed
        // chunk has finished and no claim can succeed any more (see `Shared::claim`).
        let ptr = (&job as *const Job<'_>).cast_mut().cast::<Job<'static>>();
        sh.job.store(ptr, Ordering::Relaxed);
        sh.done.store(0, Ordering::Relaxed);
        sh.panicked.store(false, Ordering::Relaxed);
        sh.caller_cpu.store(current_cpu(), Ordering::Relaxed);
        // Publishes the job (release: the stores above are seen by a successful claim).
        sh.claims.store(n << 32, Ordering::SeqCst);
        for (k, (thread, _)) in self.threads.iter().enumerate() {
            if sh.parked[k].load(Ordering::SeqCst) {
                thread.unpark();
            }
        }
        let mut mine = 0usize;
        let mut ok = true;
        while let Some(i) = sh.claim() {
            ok &= std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(i))).is_ok();
            mine += 1;
        }
        // What is left was claimed by running threads: wait for them only.
        let theirs = n as usize - mine;
        let mut spins = 0u32;
        while sh.done.load(Ordering::Acquire) < theirs {
            spins += 1;
            if spins < 1 << 12 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        ok && !sh.panicked.load(Ordering::Relaxed)
    }
}

impl Drop for StepPool {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for (thread, _) in &self.threads {
            thread.unpark();
        }
        for (_, handle) in self.threads.drain(..) {
            let _ = handle.join();
        }
    }
}

/// A pool thread: claim and run chunks, then wait for the next job (spin, then park).
fn worker(sh: &Shared, k: usize) {
    let mut affinity = Affinity::of_this_thread();
    loop {
        while let Some(i) = sh.claim() {
            // SAFETY: a successful claim of the current job; `run` has not returned (module
            // doc), and the claim's acquire saw the store of the pointer.
            let job = unsafe { &*sh.job.load(Ordering::Acquire) };
            if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (job.run)(i))).is_err() {
                sh.panicked.store(true, Ordering::Relaxed);
            }
            sh.done.fetch_add(1, Ordering::Release);
        }
        let since = Instant::now();
        let mut polls = 0u32;
        loop {
            if sh.stop.load(Ordering::Acquire) {
                return;
            }
            if sh.open() {
                break;
            }
            if sh.spin.load(Ordering::Relaxed) && since.elapsed() < SPIN {
                polls = polls.wrapping_add(1);
                if polls.is_multiple_of(64) {
                    affinity.leave(sh.caller_cpu.load(Ordering::Relaxed));
                }
                std::hint::spin_loop();
                continue;
            }
            // Park; the caller stores the claim word before it reads `parked`, this thread
            // stores `parked` before it reads the claim word (both SeqCst): one sees the other.
            sh.parked[k].store(true, Ordering::SeqCst);
            let w = sh.claims.load(Ordering::SeqCst);
            if (w & LOW) >= (w >> 32) && !sh.stop.load(Ordering::SeqCst) {
                std::thread::park();
            }
            sh.parked[k].store(false, Ordering::SeqCst);
            if sh.spin.load(Ordering::Relaxed) {
                affinity.leave(sh.caller_cpu.load(Ordering::Relaxed));
            }
        }
    }
}

/// The core this thread runs on now (`usize::MAX` where unknown).
fn current_cpu() -> usize {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: no arguments, no memory.
        let c = unsafe { libc::sched_getcpu() };
        if c >= 0 {
            return c as usize;
        }
    }
    usize::MAX
}

/// A pool thread's cores: the set the process allowed it at start, minus the caller's core
/// once it was found sharing it.
struct Affinity {
    #[cfg(target_os = "linux")]
    allowed: Option<libc::cpu_set_t>,
}

impl Affinity {
    fn of_this_thread() -> Affinity {
        #[cfg(target_os = "linux")]
        {
            // SAFETY: a zeroed cpu_set_t is a valid empty set; the call writes at most its size.
            let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
            let got = unsafe {
                libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set)
            };
            Affinity {
                allowed: (got == 0).then_some(set),
            }
        }
        #[cfg(not(target_os = "linux"))]
        Affinity {}
    }

    /// If this thread runs on `caller` and another allowed core exists, move to the others.
    fn leave(&mut self, caller: usize) {
        #[cfg(target_os = "linux")]
        {
            let Some(allowed) = self.allowed else {
                return;
            };
            if caller == usize::MAX || current_cpu() != caller {
                return;
            }
            let mut set = allowed;
            // SAFETY: CPU_CLR/CPU_COUNT check the index against the set's size.
            unsafe { libc::CPU_CLR(caller, &mut set) };
            if unsafe { libc::CPU_COUNT(&set) } == 0 {
                return;
            }
            // SAFETY: a valid set of the right size for this thread (0).
            unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
        }
        #[cfg(not(target_os = "linux"))]
        let _ = caller;
    }
}

/// Whether the host runs nothing but this process: over the last [`HostIdle::WINDOW`], the
/// host's busy time (from `/proc/stat`) less this process's CPU time was under
/// [`HostIdle::OTHERS_MAX`] of the host's time. One verdict per process (every VecHunt's
/// steps read it), read again at most once a window; it starts as "not idle", and an
/// unreadable `/proc/stat` (or another OS) stays "not idle", so pool threads never spin there.
struct HostIdle {
    last: Option<(Instant, HostTimes)>,
    idle: bool,
}

#[derive(Clone, Copy)]
struct HostTimes {
    /// Host busy and total time, seconds.
    busy: f64,
    total: f64,
    /// This process's CPU time, seconds.
    ours: f64,
}

impl HostIdle {
    const WINDOW: Duration = Duration::from_millis(200);
    const OTHERS_MAX: f64 = 0.10;

    /// The process's verdict; "not idle" while another thread is reading it.
    fn poll_shared(now: Instant) -> bool {
        static HOST: Mutex<HostIdle> = Mutex::new(HostIdle {
            last: None,
            idle: false,
        });
        HOST.try_lock().is_ok_and(|mut h| h.poll(now))
    }

    fn poll(&mut self, now: Instant) -> bool {
        if self
            .last
            .is_some_and(|(at, _)| now.duration_since(at) < Self::WINDOW)
        {
            return self.idle;
        }
        let times = HostTimes::read();
        self.idle = match (self.last, times) {
            (Some((_, a)), Some(b)) => {
                let total = b.total - a.total;
                let others = (b.busy - a.busy) - (b.ours - a.ours);
                total > 0.0 && others < Self::OTHERS_MAX * total
            }
            _ => false,
        };
        self.last = times.map(|t| (now, t));
        self.idle
    }
}

impl HostTimes {
    #[cfg(target_os = "linux")]
    fn read() -> Option<HostTimes> {
        // SAFETY: sysconf reads a constant.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
        if hz <= 0 {
            return None;
        }
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let line = stat.lines().find(|l| l.starts_with("cpu "))?;
        let f: Vec<u64> = line
            .split_whitespace()
            .skip(1)
            .map(str::parse)
            .collect::<Result<_, _>>()
            .ok()?;
        // user nice system idle iowait irq softirq steal (guest times are inside user/nice).
        let counted = f.get(..8.min(f.len()))?;
        let total: u64 = counted.iter().sum();
        let idle = f.get(3)? + f.get(4).copied().unwrap_or(0);
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: writes the timespec we own.
        if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) } != 0 {
            return None;
        }
        let hz = hz as f64;
        Some(HostTimes {
            busy: (total - idle) as f64 / hz,
            total: total as f64 / hz,
            ours: ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9,
        })
    }

    #[cfg(not(target_os = "linux"))]
    fn read() -> Option<HostTimes> {
        None
    }
}
