//! What recording costs the hunt: ticks per second of the same in-process hunts without a
//! recorder and with one (scene on and off), interleaved hunt by hunt in one invocation so the
//! machine's load affects all alike; medians over the repeats, and the recording's size per
//! 1000 ticks.
//!
//! "Hunt thread" time stops at the hunt's last tick (what the hunt itself is slowed by);
//! "end to end" also waits for the writer thread to drain, write the footer and rename. The
//! inline variant encodes on the hunt's thread, as the world process of a swarm does (full
//! chunks are compressed and written on a thread of their own), so its extra hunt-thread CPU
//! per tick is what the hunt's own thread spends on a tick; the extra process CPU per tick
//! (all threads, up to the finished file) is the whole cost of recording a tick.

use crate::sim::median;
use hfc_core::config::Config;
use hfc_core::sim::Hunt;
use hfc_record::{RecordError, RecordOptions, Recorder, decisions_of};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// One configuration's medians.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OverheadRow {
    pub name: String,
    /// Ticks per second on the hunt's thread (median over repeats).
    pub hunt_ticks_per_s: f64,
    /// Ticks per second of the hunt thread's own CPU time (median): what the hunt's work costs
    /// regardless of what else runs on the machine.
    pub hunt_cpu_ticks_per_s: f64,
    /// Hunt-thread CPU ticks/s relative to the baseline's (median of the per-repeat ratios).
    pub cpu_ratio_vs_baseline: f64,
    /// Ticks per second including the recording's finish (median over repeats).
    pub end_to_end_ticks_per_s: f64,
    /// Hunt-thread ticks/s relative to the baseline (1.0 = no slowdown; median of the
    /// per-repeat ratios).
    pub ratio_vs_baseline: f64,
    /// Hunt-thread CPU time per tick above the baseline's, µs (median of the per-repeat
    /// differences): for the inline variant, what the hunt's thread spends recording a tick.
    pub extra_cpu_us_per_tick: f64,
    /// Process CPU time (every thread, up to the finished file) per tick above the
    /// baseline's, µs (median of the per-repeat differences): the whole cost of a tick.
    pub extra_process_cpu_us_per_tick: f64,
    /// Recording size per 1000 ticks, bytes (0 for the baseline).
    pub bytes_per_1000_ticks: f64,
}

/// The whole measurement, as `swarm bench-record --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OverheadReport {
    pub hunts: u64,
    pub ticks_per_hunt: u64,
    pub repeats: usize,
    pub rows: Vec<OverheadRow>,
}

/// CPU time of the calling thread, seconds.
fn thread_cpu_s() -> f64 {
    cpu_clock_s(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// CPU time of the whole process (every thread), seconds.
fn process_cpu_s() -> f64 {
    cpu_clock_s(libc::CLOCK_PROCESS_CPUTIME_ID)
}

fn cpu_clock_s(clock: libc::clockid_t) -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we own.
    unsafe {
        libc::clock_gettime(clock, &mut ts);
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Measure `hunts` hunts of `cfg` (seeds 0..hunts), `repeats` times each way; recordings go
/// to `dir` and are removed.
pub fn measure(
    cfg: &Config,
    hunts: u64,
    repeats: usize,
    dir: &Path,
) -> Result<OverheadReport, RecordError> {
    let variants: [(&str, Option<RecordOptions>); 4] = [
        ("no recording (baseline)", None),
        ("--record (with /scene)", Some(RecordOptions::default())),
        (
            "--record without /scene",
            Some(RecordOptions {
                scene: false,
                ..RecordOptions::default()
            }),
        ),
        (
            "--record inline (as a world)",
            Some(RecordOptions {
                inline: true,
                ..RecordOptions::default()
            }),
        ),
    ];
    let mut hunt_rate = vec![Vec::new(); variants.len()];
    let mut cpu_rate = vec![Vec::new(); variants.len()];
    let mut total_rate = vec![Vec::new(); variants.len()];
    let mut process_rate = vec![Vec::new(); variants.len()];
    let mut bytes = vec![0u64; variants.len()];
    let mut ticks_total = 0u64;
    for _ in 0..repeats.max(1) {
        // Interleaved hunt by hunt (seed s of every variant, then seed s + 1, …), so that a
        // slow second of a shared machine falls on all variants alike.
        let mut ticks = vec![0u64; variants.len()];
        let mut hunt_s = vec![0.0; variants.len()];
        let mut cpu_s = vec![0.0; variants.len()];
        let mut total_s = vec![0.0; variants.len()];
        let mut process_s = vec![0.0; variants.len()];
        let mut size = vec![0u64; variants.len()];
        for seed in 0..hunts {
            // The order rotates from seed to seed, so no variant always runs first or last.
            for k in 0..variants.len() {
                let v = (k + seed as usize) % variants.len();
                let opts = &variants[v].1;
                let path = dir.join(format!("bench-{v}-{seed}.mcap"));
                let start = Instant::now();
                let cpu0 = thread_cpu_s();
                let process0 = process_cpu_s();
                let mut hunt = Hunt::new(cfg, seed)?;
                match opts {
                    None => {
                        while hunt.step() {}
                        hunt_s[v] += start.elapsed().as_secs_f64();
                        cpu_s[v] += thread_cpu_s() - cpu0;
                    }
                    Some(o) => {
                        let mut rec = Recorder::create(&path, hunt.world(), *o)?;
                        while hunt.step_observed(&mut |t| {
                            rec.tick(t.world, t.tick, decisions_of(t.tick, t.commands));
                            // Writes now when inline (a no-op with a writer thread).
                            rec.pump();
                        }) {}
                        hunt_s[v] += start.elapsed().as_secs_f64();
                        cpu_s[v] += thread_cpu_s() - cpu0;
                        let stats = rec.finish(hunt.world())?;
                        size[v] += stats.bytes;
                        let _ = std::fs::remove_file(&path);
                    }
                }
                total_s[v] += start.elapsed().as_secs_f64();
                process_s[v] += process_cpu_s() - process0;
                ticks[v] += hunt.world().observe().tick;
            }
        }
        ticks_total = ticks[0];
        for v in 0..variants.len() {
            hunt_rate[v].push(ticks[v] as f64 / hunt_s[v].max(1e-9));
            cpu_rate[v].push(ticks[v] as f64 / cpu_s[v].max(1e-9));
            total_rate[v].push(ticks[v] as f64 / total_s[v].max(1e-9));
            process_rate[v].push(ticks[v] as f64 / process_s[v].max(1e-9));
            bytes[v] = size[v];
        }
    }
    // Ratios are per repeat (variant and baseline measured side by side), then the median.
    let ratio = |rates: &[Vec<f64>], v: usize| {
        let r: Vec<f64> = rates[v]
            .iter()
            .zip(&rates[0])
            .map(|(x, b)| if *b > 0.0 { x / b } else { 0.0 })
            .collect();
        median(&r)
    };
    let extra_us = |rates: &[Vec<f64>], v: usize| {
        let d: Vec<f64> = rates[v]
            .iter()
            .zip(&rates[0])
            .map(|(x, b)| (1.0 / x.max(1e-9) - 1.0 / b.max(1e-9)) * 1e6)
            .collect();
        median(&d)
    };
    let rows = variants
        .iter()
        .enumerate()
        .map(|(v, (name, _))| OverheadRow {
            name: name.to_string(),
            hunt_ticks_per_s: median(&hunt_rate[v]),
            hunt_cpu_ticks_per_s: median(&cpu_rate[v]),
            cpu_ratio_vs_baseline: ratio(&cpu_rate, v),
            end_to_end_ticks_per_s: median(&total_rate[v]),
            ratio_vs_baseline: ratio(&hunt_rate, v),
            extra_cpu_us_per_tick: extra_us(&cpu_rate, v),
            extra_process_cpu_us_per_tick: extra_us(&process_rate, v),
            bytes_per_1000_ticks: bytes[v] as f64 * 1000.0 / ticks_total.max(1) as f64,
        })
        .collect();
    Ok(OverheadReport {
        hunts,
        ticks_per_hunt: ticks_total / hunts.max(1),
        repeats,
        rows,
    })
}

/// The report as a table for people.
pub fn table(r: &OverheadReport) -> String {
    let mut out = format!(
        "{} hunts × {} ticks, median of {} repeats (interleaved hunt by hunt; ratios per repeat)\n{:<29} {:>14} {:>8} {:>14} {:>8} {:>10} {:>10} {:>16} {:>12}\n",
        r.hunts,
        r.ticks_per_hunt,
        r.repeats,
        "",
        "hunt ticks/s",
        "ratio",
        "hunt CPU t/s",
        "ratio",
        "+CPU µs/t",
        "+proc µs/t",
        "end-to-end t/s",
        "B/1000 ticks"
    );
    for row in &r.rows {
        out += &format!(
            "{:<29} {:>14.0} {:>8.3} {:>14.0} {:>8.3} {:>10.2} {:>10.2} {:>16.0} {:>12.0}\n",
            row.name,
            row.hunt_ticks_per_s,
            row.ratio_vs_baseline,
            row.hunt_cpu_ticks_per_s,
            row.cpu_ratio_vs_baseline,
            row.extra_cpu_us_per_tick,
            row.extra_process_cpu_us_per_tick,
            row.end_to_end_ticks_per_s,
            row.bytes_per_1000_ticks
        );
    }
    out
}
