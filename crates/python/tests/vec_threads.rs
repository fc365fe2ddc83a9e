//! `VecHunt` on several threads: the same outputs as on one (a test), and how many env steps
//! per second 1 and 2 threads give (an ignored benchmark, BENCHMARKS.md "In-process cost per
//! robot-tick, and the vectorised loop's threads"):
//!
//! ```sh
//! cargo test --release -p hfc-python --test vec_threads -- --ignored --nocapture
//! ```
//!
//! The benchmark steps `HFC_VEC_ENVS` (default 16) hunts of the default config for
//! `HFC_VEC_STEPS` (default 2000) vectorised steps per run, `HFC_VEC_REPEATS` (default 5)
//! rounds, each round running every thread count once (so a change in the machine's load falls
//! on all of them alike), and prints the median env steps/s and process CPU µs per env step.
//! Actions are a fixed pattern of full-speed headings (no policy, no RNG), the same for every
//! thread count.

use hfc_core::config::Config;
use hfc_python::hunt::RewardWeights;
use hfc_python::vector::VecHunt;
use std::time::Instant;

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
    let mut outs = Vec::new();
    // 7 envs: chunks of unequal length on 2 and 3 threads; 400 steps pass auto-resets.
    for threads in [1, 2, 3] {
        let mut v = VecHunt::new(&cfg, RewardWeights::default(), 7, 11, threads).expect("vec");
        let mut a = Vec::new();
        let mut rewards = Vec::new();
        for s in 0..400 {
            actions(&v, s, max_speed, &mut a);
            v.step(&a).expect("step");
            rewards.extend_from_slice(&v.out.rewards);
        }
        let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        outs.push((
            bits(&v.out.obs),
            bits(&rewards),
            v.out.terminated.clone(),
            v.out.truncated.clone(),
        ));
    }
    assert!(outs[0].1.iter().any(|&r| r != 0), "the hunts moved");
    assert_eq!(outs[0], outs[1], "2 threads against 1");
    assert_eq!(outs[0], outs[2], "3 threads against 1");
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
