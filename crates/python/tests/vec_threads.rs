//! `VecHunt` on several threads: the same outputs as on one, every chunk of the step pool run
//! exactly once (tests), and how many env steps per second 1 and 2 threads give, and what
//! waking a parked thread costs (ignored benchmarks, BENCHMARKS.md "VecHunt's threads at 16
//! envs"):
//!
//! ```sh
//! cargo test --release -p hfc-python --test vec_threads -- --ignored --nocapture
//! ```
//!
//! The first benchmark steps `HFC_VEC_ENVS` (default 16) hunts of the default config for
//! `HFC_VEC_STEPS` (default 2000) vectorised steps per run, `HFC_VEC_REPEATS` (default 5)
//! rounds, each round running every thread count once (so a change in the machine's load falls
//! on all of them alike), and prints the median env steps/s and process CPU µs per env step.
//! Actions are a fixed pattern of full-speed headings (no policy, no RNG), the same for every
//! thread count. The second (`a_parked_thread_s_wake_up`) publishes `HFC_WAKE_ROUNDS`
//! (default 5000) jobs to a thread parked (or spinning for `HFC_WAKE_SPIN_US`, default 0)
//! between them, `HFC_WAKE_GAP_US` (default 100) µs apart, and prints what the publishing call
//! costs, how long after it the thread runs, and how often it ran on the publisher's own core.

use hfc_core::config::Config;
use hfc_python::hunt::RewardWeights;
use hfc_python::vector::VecHunt;
use hfc_python::vector::pool::StepPool;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The actions of vectorised step `step`: every hunter at full speed along one of 16 headings,
/// turning every 10 steps.
fn actions(v: &VecHunt, step: u64, max_speed: f32, out: &mut Vec<f32>) {
    out.clear();
    let (e, n) = (v.n_envs(), v.n_agents());
    for env in 0..e {
        for agent in 0..n {
            let k = (env as u64 * 7 + agent as u64 * 13 + step / 10) % 16;
            let a = k as f32 * std::f32::consts::TAU / 16.0;
            out.extend_from_slice(&[a.cos() * max_speed, a.sin() * max_speed]);
        }
    }
}

fn run(v: &mut VecHunt, steps: u64, max_speed: f32) {
    let mut a = Vec::new();
    for s in 0..steps {
        actions(v, s, max_speed, &mut a);
        v.step(&a).expect("step");
    }
}

fn env_var(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// CPU time of the whole process (every thread), seconds.
fn process_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own.
    unsafe {
        libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts);
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[test]
fn outputs_do_not_depend_on_the_thread_count() {
    let cfg = Config::default();
    let max_speed = cfg.world.max_speed;
    // 7 envs: one-env chunks; 37 envs on 2 threads: chunks of 3 and a last one of 1; 400
    // steps pass auto-resets.
    for (envs, counts) in [(7, &[1, 2, 3][..]), (37, &[1, 2][..])] {
        let mut outs = Vec::new();
        for &threads in counts {
            outs.push(outputs(&cfg, envs, threads, max_speed));
        }
        assert!(outs[0].1.iter().any(|&r| r != 0), "the hunts moved");
        for (k, o) in outs.iter().enumerate().skip(1) {
            assert_eq!(&outs[0], o, "{envs} envs: {} threads against 1", counts[k]);
        }
    }
}

type Outputs = (Vec<u32>, Vec<u32>, Vec<bool>, Vec<bool>);

/// The last observations, every step's rewards, the last flags.
fn outputs(cfg: &Config, envs: usize, threads: usize, max_speed: f32) -> Outputs {
    let mut v = VecHunt::new(cfg, RewardWeights::default(), envs, 11, threads).expect("vec");
    let mut a = Vec::new();
    let mut rewards = Vec::new();
    for s in 0..400 {
        actions(&v, s, max_speed, &mut a);
        v.step(&a).expect("step");
        rewards.extend_from_slice(&v.out.rewards);
    }
    let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
    (
        bits(&v.out.obs),
        bits(&rewards),
        v.out.terminated.clone(),
        v.out.truncated.clone(),
    )
}

#[test]
fn the_step_pool_runs_every_chunk_once_and_reports_a_panic() {
    for workers in [1, 2, 3] {
        let mut pool = StepPool::new(workers).expect("pool");
        for job in 0..3000usize {
            let n = job % 40;
            let runs: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
            assert!(pool.run(n, &|i| {
                runs[i].fetch_add(1, Ordering::Relaxed);
            }));
            assert!(
                runs.iter().all(|r| r.load(Ordering::Relaxed) == 1),
                "{workers} workers, job {job}: a chunk ran other than once"
            );
        }
        let ran = AtomicUsize::new(0);
        let ok = pool.run(16, &|i| {
            ran.fetch_add(1, Ordering::Relaxed);
            assert!(i != 5, "chunk 5 panics");
        });
        assert!(!ok, "the panic is reported");
        assert_eq!(
            ran.load(Ordering::Relaxed),
            16,
            "the other chunks still ran"
        );
        assert!(pool.run(4, &|_| {}), "the pool works after a panic");
    }
}

#[test]
#[ignore = "benchmark: run with --ignored --nocapture"]
fn env_steps_per_second_at_1_and_2_threads() {
    let envs = env_var("HFC_VEC_ENVS", 16) as usize;
    let steps = env_var("HFC_VEC_STEPS", 2000);
    let repeats = env_var("HFC_VEC_REPEATS", 5) as usize;
    let cfg = Config::default();
    let max_speed = cfg.world.max_speed;
    let counts = [1usize, 2];
    let mut rates = vec![Vec::new(); counts.len()];
    let mut cpus = vec![Vec::new(); counts.len()];
    for _ in 0..repeats {
        for (k, &threads) in counts.iter().enumerate() {
            let mut v =
                VecHunt::new(&cfg, RewardWeights::default(), envs, 0, threads).expect("vec");
            let (c0, t0) = (process_cpu_s(), Instant::now());
            run(&mut v, steps, max_speed);
            let (secs, cpu) = (t0.elapsed().as_secs_f64(), process_cpu_s() - c0);
            let taken = (steps * envs as u64) as f64;
            rates[k].push(taken / secs);
            cpus[k].push(cpu * 1e6 / taken);
        }
    }
    let base = median(&mut rates[0].clone());
    println!("envs {envs}, {steps} steps per run, {repeats} rounds (medians)");
    println!("threads  env steps/s  ÷ 1 thread  cpu µs/env step  runs");
    for (k, &threads) in counts.iter().enumerate() {
        let rate = median(&mut rates[k].clone());
        println!(
            "{threads:>7}  {rate:>11.0}  {:>10.2}  {:>15.2}  {:?}",
            rate / base,
            median(&mut cpus[k]),
            rates[k].iter().map(|r| r.round()).collect::<Vec<_>>()
        );
    }
}

/// The core the calling thread runs on.
fn cpu() -> i32 {
    // SAFETY: no arguments, no memory.
    unsafe { libc::sched_getcpu() }
}

fn quantile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p) as usize]
}

#[test]
#[ignore = "benchmark: run with --ignored --nocapture"]
fn a_parked_thread_s_wake_up() {
    let rounds = env_var("HFC_WAKE_ROUNDS", 5000);
    let spin = Duration::from_micros(env_var("HFC_WAKE_SPIN_US", 0));
    let gap = Duration::from_micros(env_var("HFC_WAKE_GAP_US", 100));
    let epoch = Instant::now();
    let job = Arc::new(AtomicU64::new(0));
    let parked = Arc::new(AtomicBool::new(false));
    // When the thread saw the job (ns after epoch) and on which core.
    let seen = Arc::new((AtomicU64::new(0), AtomicU64::new(0)));
    let (j, p, s) = (job.clone(), parked.clone(), seen.clone());
    let thread = std::thread::spawn(move || {
        let mut last = 0;
        loop {
            let since = Instant::now();
            loop {
                let now = j.load(Ordering::SeqCst);
                if now != last {
                    last = now;
                    break;
                }
                if since.elapsed() < spin {
                    std::hint::spin_loop();
                    continue;
                }
                p.store(true, Ordering::SeqCst);
                if j.load(Ordering::SeqCst) == last {
                    std::thread::park();
                }
                p.store(false, Ordering::SeqCst);
            }
            if last == u64::MAX {
                return;
            }
            s.1.store(cpu() as u64, Ordering::SeqCst);
            s.0.store(epoch.elapsed().as_nanos() as u64, Ordering::SeqCst);
        }
    });
    let (mut cost, mut latency, mut same) = (Vec::new(), Vec::new(), 0u64);
    for round in 1..=rounds {
        let t = Instant::now();
        while t.elapsed() < gap {
            std::hint::spin_loop();
        }
        seen.0.store(0, Ordering::SeqCst);
        let published = epoch.elapsed().as_nanos() as u64;
        job.store(round, Ordering::SeqCst);
        if parked.load(Ordering::SeqCst) {
            thread.thread().unpark();
        }
        cost.push((epoch.elapsed().as_nanos() as u64 - published) as f64 / 1e3);
        let at = loop {
            match seen.0.load(Ordering::SeqCst) {
                0 => std::hint::spin_loop(),
                at => break at,
            }
        };
        latency.push(at.saturating_sub(published) as f64 / 1e3);
        same += u64::from(seen.1.load(Ordering::SeqCst) == cpu() as u64);
    }
    job.store(u64::MAX, Ordering::SeqCst);
    thread.thread().unpark();
    thread.join().expect("join");
    println!(
        "spin {} µs, gap {} µs, {rounds} rounds: publish µs p50 {:.2} p90 {:.2}; \
         thread runs after µs p10 {:.1} p50 {:.1} p90 {:.1} p99 {:.1}; on the publisher's core {same}",
        spin.as_micros(),
        gap.as_micros(),
        quantile(&mut cost, 0.5),
        quantile(&mut cost, 0.9),
        quantile(&mut latency, 0.1),
        quantile(&mut latency, 0.5),
        quantile(&mut latency, 0.9),
        quantile(&mut latency, 0.99),
    );
}
