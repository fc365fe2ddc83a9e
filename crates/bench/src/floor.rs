//! `swarm bench floor`: the least a lock-step tick can cost on this host with one OS process
//! per robot, against the in-process loop's tick on the same hunt.
//!
//! N bare child processes do the tick clock's round trip ([`hfc_runtime::ipc::TickClock`],
//! the same code the swarm's world and robots use) and nothing else: the world raises the
//! tick word (one futex broadcast), every robot wakes and raises the answer word, and the
//! robot that completes the count wakes the world. No message is sent, no iceoryx2 port is
//! touched, nothing is checked, so any transport that runs one process per robot pays at
//! least this per tick (a wake-up and two switches per robot). Each wait strategy is
//! measured twice: with no work, and with the in-process loop's own work stood in for by a
//! busy wait of the same length (each robot its share `robots_total / N`, the world its step
//! `world_step`, both timed in-process on the identical hunt in the same invocation). The
//! second is the best tick a swarm doing exactly the in-process loop's computation could
//! reach here, so its ratio to the in-process tick says whether a target ratio is reachable
//! at all. With [`FloorOptions::with_decisions`] a third row replaces the busy wait by each
//! robot's real decisions ([`Replay`]): the child records the first ticks of the identical
//! hunt in-process and, every round, runs its own `Robot::act` on the next of them, so the
//! work is the swarm's robot code with the caches a process of its own gives it, but no
//! message, check or conversion.
//!
//! Invariants: the children are reaped before [`run`] returns, also on error, and each exits
//! by itself after its rounds or when a tick does not come within [`CHILD_IDLE`]; the
//! world's clock file is removed at the end. Nothing about speed is asserted.

use super::child::{Children, Spawner};
use super::{BenchError, ChildSpec, MachineInfo, Percentiles};
use hfc_core::robot::Robot;
use hfc_core::sim::Hunt;
use hfc_core::world::{OracleTarget, World, WorldTick};
use hfc_runtime::ipc::{SwarmScope, TickClock, WaitOutcome, WaitStrategy, Wake, wait_loop_on};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// A child that sees no tick for this long gives up (the parent died or failed).
pub const CHILD_IDLE: Duration = Duration::from_secs(20);

/// How long the parent waits for every child to start and answer once.
const HANDSHAKE: Duration = Duration::from_secs(60);

/// A round that takes longer than this is a failure (a child died).
const ROUND_TIMEOUT: Duration = Duration::from_secs(5);

/// Settings of `swarm bench floor`.
#[derive(Debug, Clone)]
pub struct FloorOptions {
    /// Swarm sizes, each `1..=MAX_ROBOTS`.
    pub hunters: Vec<usize>,
    /// Measured rounds per size and strategy.
    pub rounds: usize,
    /// Rounds run first and not measured.
    pub warmup: usize,
    /// The strategies of the world and every robot (resolved per size, as the swarm does).
    pub waits: Vec<WaitStrategy>,
    /// Also measure with the in-process loop's work as a busy wait.
    pub with_work: bool,
    /// Also measure with each robot's real decisions ([`Replay`]; every child first runs
    /// up to [`REPLAY_TICKS`] ticks of the hunt in-process, which at large N takes long).
    pub with_decisions: bool,
    /// The in-process hunt: iterations (10 ticks each), seed, area per hunter, runs.
    pub iterations: u32,
    pub seed: u64,
    pub area_per_hunter: Option<f32>,
    pub sim_repeats: usize,
    /// This invocation's swarm id (the clock file is named by it).
    pub swarm_id: String,
}

impl FloorOptions {
    /// Defaults for `hunters`.
    pub fn new(hunters: Vec<usize>) -> FloorOptions {
        FloorOptions {
            hunters,
            rounds: 2_000,
            warmup: 200,
            waits: vec![
                WaitStrategy::Block,
                WaitStrategy::SpinThenBlock {
                    spin: Duration::from_micros(50),
                },
                WaitStrategy::Spin,
            ],
            with_work: true,
            with_decisions: false,
            iterations: 100,
            seed: 0,
            area_per_hunter: Some(100.0),
            sim_repeats: 5,
            swarm_id: super::unique_swarm_id("floor"),
        }
    }
}

/// Most ticks a replaying child records; its robot starts again from the hunt's first tick
/// after them.
pub const REPLAY_TICKS: usize = 256;

/// The hunt a child replays its robot's decisions on: the in-process hunt of the
/// measurement (`swarm bench swarm`'s bench config at this size).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    pub hunters: usize,
    pub iterations: u32,
    pub seed: u64,
    pub area_per_hunter: Option<f32>,
}

/// One strategy at one size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorRow {
    /// The strategy as given and as resolved for N + 1 processes.
    pub wait: String,
    /// What each robot did per round: `none`, `busy` (a busy wait of its in-process share)
    /// or `decisions` (its real decisions, [`Replay`]).
    #[serde(default)]
    pub work: String,
    /// Each robot's busy wait per round, µs (0: the bare round trip).
    pub robot_work_us: f64,
    /// The world's busy wait between rounds, µs.
    pub world_work_us: f64,
    /// Round trip: tick raised → last answer seen by the world.
    pub round_trip: Percentiles,
    /// Mean wall time of a whole round (round trip and the world's work), µs.
    pub round_mean_us: f64,
    /// `round_mean_us` ÷ the in-process tick.
    pub vs_in_process: f64,
    /// (round trip p50 + the world's work) ÷ the in-process tick: a typical round, without
    /// the rounds a busy host preempted.
    #[serde(default)]
    pub p50_vs_in_process: f64,
    /// Times the world slept on the answer word per round (0 when it caught every answer
    /// spinning).
    pub world_blocks_per_round: f64,
}

/// One swarm size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorResult {
    pub hunters: usize,
    /// The in-process loop's tick, µs (median of the runs).
    pub in_process_tick_us: f64,
    /// Its robots' work per tick, all robots, µs (median of timed runs).
    pub in_process_robots_us: f64,
    /// Its world's work per tick (observe, step), µs.
    pub in_process_world_us: f64,
    pub rows: Vec<FloorRow>,
}

/// The result of `swarm bench floor`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FloorReport {
    pub machine: MachineInfo,
    pub rounds: usize,
    pub results: Vec<FloorResult>,
}

/// Measures every size and strategy.
pub fn run(
    opts: &FloorOptions,
    spawner: Spawner<'_>,
    on_result: &mut dyn FnMut(&FloorResult),
) -> Result<FloorReport, BenchError> {
    if opts.hunters.is_empty() || opts.waits.is_empty() || opts.rounds == 0 {
        return Err(BenchError::BadInput(
            "--hunters and --waits must not be empty, --rounds at least 1".into(),
        ));
    }
    super::swarm::check_team_sizes(&opts.hunters)?;
    let machine = MachineInfo::current();
    let scope = SwarmScope::new(&opts.swarm_id)?;
    let mut results = Vec::new();
    let outcome = (|| {
        for &n in &opts.hunters {
            let r = measure_size(opts, &scope, spawner, n)?;
            on_result(&r);
            results.push(r);
        }
        Ok::<_, BenchError>(())
    })();
    TickClock::remove(&scope);
    outcome?;
    Ok(FloorReport {
        machine,
        rounds: opts.rounds,
        results,
    })
}

fn measure_size(
    opts: &FloorOptions,
    scope: &SwarmScope,
    spawner: Spawner<'_>,
    n: usize,
) -> Result<FloorResult, BenchError> {
    let cfg = super::swarm::bench_config(n, opts.iterations, opts.area_per_hunter)?;
    let mut runs = Vec::with_capacity(opts.sim_repeats.max(1));
    for _ in 0..opts.sim_repeats.max(1) {
        let hunt = Hunt::new(&cfg, opts.seed)?;
        let start = Instant::now();
        let summary = hunt.run();
        runs.push(start.elapsed().as_secs_f64() * 1e6 / summary.ticks.max(1) as f64);
    }
    let in_process_tick_us = super::sim::median(&runs);
    // The work's parts from timed runs, medians: one preempted run on a shared host would
    // otherwise set the busy waits.
    let (mut robots, mut worlds) = (Vec::new(), Vec::new());
    for _ in 0..opts.sim_repeats.max(1) {
        let timed = super::swarm::timed_hunt(&cfg, opts.seed)?;
        let ticks = timed.ticks.max(1) as f64;
        robots.push(timed.robots_total_us / ticks);
        worlds.push(timed.world_step_us / ticks);
    }
    let (robots_us, world_us) = (super::sim::median(&robots), super::sim::median(&worlds));
    let mut rows = Vec::new();
    let replay = Replay {
        hunters: n,
        iterations: opts.iterations,
        seed: opts.seed,
        area_per_hunter: opts.area_per_hunter,
    };
    for &wait in &opts.waits {
        let mut works = vec![(Work::None, 0.0, 0.0)];
        if opts.with_work {
            works.push((Work::Busy, robots_us / n as f64, world_us));
        }
        if opts.with_decisions {
            works.push((Work::Decisions(&replay), 0.0, world_us));
        }
        for (work, robot_work_us, world_work_us) in works {
            let mut row = rounds(
                opts,
                scope,
                spawner,
                n,
                wait,
                work,
                robot_work_us,
                world_work_us,
            )?;
            row.vs_in_process = row.round_mean_us / in_process_tick_us.max(1e-9);
            row.p50_vs_in_process =
                (row.round_trip.p50_us + world_work_us) / in_process_tick_us.max(1e-9);
            rows.push(row);
        }
    }
    Ok(FloorResult {
        hunters: n,
        in_process_tick_us,
        in_process_robots_us: robots_us,
        in_process_world_us: world_us,
        rows,
    })
}

/// What a robot does between a tick and its answer.
#[derive(Debug, Clone, Copy)]
enum Work<'a> {
    None,
    Busy,
    Decisions(&'a Replay),
}

impl Work<'_> {
    fn name(self) -> &'static str {
        match self {
            Work::None => "none",
            Work::Busy => "busy",
            Work::Decisions(_) => "decisions",
        }
    }
}

/// Busy-waits `d` (stands in for computation; a preemption inside it counts as work).
fn busy(d: Duration) {
    if d.is_zero() {
        return;
    }
    let until = Instant::now() + d;
    while Instant::now() < until {
        std::hint::spin_loop();
    }
}

#[allow(clippy::too_many_arguments)] // one measurement's settings
fn rounds(
    opts: &FloorOptions,
    scope: &SwarmScope,
    spawner: Spawner<'_>,
    n: usize,
    wait: WaitStrategy,
    work: Work<'_>,
    robot_work_us: f64,
    world_work_us: f64,
) -> Result<FloorRow, BenchError> {
    let resolved = wait.resolve(n + 1);
    let clock = TickClock::create(scope)?;
    let total = opts.warmup + opts.rounds;
    let mut children = Children::new(Duration::from_secs(10));
    let base = clock.answers().mark();
    for id in 0..n {
        children.spawn(
            spawner,
            &ChildSpec::ClockRobot {
                swarm_id: opts.swarm_id.clone(),
                robot_id: id as u32,
                wait: resolved.to_string(),
                rounds: total as u64,
                work_ns: (robot_work_us * 1e3) as u64,
                replay: match work {
                    Work::Decisions(r) => Some(r.clone()),
                    _ => None,
                },
            },
        )?;
    }
    // Every child has mapped the clock and read the tick word once it answered.
    let start = Instant::now();
    while clock.answers().mark().wrapping_sub(base) < n as u32 {
        if start.elapsed() > HANDSHAKE {
            return Err(BenchError::Child(format!(
                "{} of {n} clock robots started within {HANDSHAKE:?}",
                clock.answers().mark().wrapping_sub(base)
            )));
        }
        children.check_running()?;
        std::thread::sleep(Duration::from_millis(2));
    }
    let world_work = Duration::from_nanos((world_work_us * 1e3) as u64);
    let mut samples = Vec::with_capacity(opts.rounds);
    let mut blocks = 0u64;
    let mut measured_from = Instant::now();
    let answers = clock.answers();
    for r in 0..total {
        if r == opts.warmup {
            measured_from = Instant::now();
            blocks = hfc_runtime::ipc::blocking_waits();
        }
        busy(world_work);
        let before = answers.mark();
        let t0 = Instant::now();
        clock.ticked(before, n);
        let outcome = wait_loop_on(
            Wake::Clock(answers),
            "floor answers",
            t0 + ROUND_TIMEOUT,
            resolved,
            || Ok(answers.mark().wrapping_sub(before) >= n as u32),
        )?;
        if outcome == WaitOutcome::DeadlineReached {
            children.check_running()?;
            return Err(BenchError::Child(format!(
                "round {r} at N = {n}: {} of {n} answers within {ROUND_TIMEOUT:?}",
                answers.mark().wrapping_sub(before)
            )));
        }
        if r >= opts.warmup {
            samples.push(t0.elapsed().as_nanos() as u64);
        }
    }
    let elapsed = measured_from.elapsed();
    blocks = hfc_runtime::ipc::blocking_waits() - blocks;
    let unclean = children.reap();
    if unclean > 0 {
        return Err(BenchError::Child(format!(
            "{unclean} clock robots did not exit cleanly"
        )));
    }
    Ok(FloorRow {
        wait: if wait == resolved {
            wait.to_string()
        } else {
            format!("{wait}: {resolved}")
        },
        work: work.name().to_string(),
        robot_work_us,
        world_work_us,
        round_trip: Percentiles::of_ns(&mut samples),
        round_mean_us: elapsed.as_secs_f64() * 1e6 / opts.rounds as f64,
        vs_in_process: 0.0,
        p50_vs_in_process: 0.0,
        world_blocks_per_round: blocks as f64 / opts.rounds as f64,
    })
}

/// A robot's decisions on recorded ticks: its own `Robot`, fed the in-process hunt's ticks
/// in order (the commands it computes are the in-process robot's, up to [`REPLAY_TICKS`]).
struct Replayer {
    cfg: hfc_core::config::Config,
    seed: u64,
    id: usize,
    world: World,
    /// The recorded ticks and the target as an oracle saw it at each.
    ticks: Vec<(WorldTick, OracleTarget)>,
    robot: Robot,
    next: usize,
}

impl Replayer {
    fn new(replay: &Replay, id: usize) -> Result<Replayer, BenchError> {
        let cfg =
            super::swarm::bench_config(replay.hunters, replay.iterations, replay.area_per_hunter)?;
        let sim_err = |e| BenchError::Sim(hfc_core::sim::SimError::World(e));
        let mut world = World::new(&cfg, replay.seed).map_err(sim_err)?;
        let mut robots: Vec<Robot> = (0..cfg.hunters)
            .map(|i| Robot::new(&cfg, replay.seed, i, 0))
            .collect();
        let mut ticks = Vec::new();
        let mut commands = Vec::with_capacity(cfg.hunters);
        while !world.is_done() && ticks.len() < REPLAY_TICKS {
            let tick = world.observe();
            let oracle = world.oracle_target();
            commands.clear();
            for r in robots.iter_mut() {
                let o = r.wants_oracle().then_some(oracle);
                commands.push(Some(r.act(&tick, world.map(), o).velocity));
            }
            world.step(&commands);
            ticks.push((tick, oracle));
        }
        if ticks.is_empty() {
            return Err(BenchError::Child("the replayed hunt has no tick".into()));
        }
        // The map is the world's (obstacles do not move), so the finished world serves.
        let robot = Robot::new(&cfg, replay.seed, id, 0);
        Ok(Replayer {
            seed: replay.seed,
            id,
            world,
            ticks,
            robot,
            next: 0,
            cfg,
        })
    }

    /// The robot's decision on the next recorded tick (from the first again after the last):
    /// the velocity it commands.
    fn decide(&mut self) -> glam::Vec2 {
        if self.next == self.ticks.len() {
            self.next = 0;
            self.robot = Robot::new(&self.cfg, self.seed, self.id, 0);
        }
        let (tick, oracle) = &self.ticks[self.next];
        let oracle = self.robot.wants_oracle().then_some(*oracle);
        let cmd = self.robot.act(tick, self.world.map(), oracle);
        self.next += 1;
        cmd.velocity
    }
}

/// A child: robot `robot_id` of the floor round trip. Answers once when ready, then once per
/// tick for `rounds` ticks, each after `work_ns` of busy waiting or, with `replay`, after its
/// real decision on the next recorded tick.
pub(crate) fn run_robot(
    swarm_id: &str,
    robot_id: u32,
    wait: WaitStrategy,
    rounds: u64,
    work_ns: u64,
    replay: Option<&Replay>,
) -> Result<(), BenchError> {
    let mut replayer = replay
        .map(|r| Replayer::new(r, robot_id as usize))
        .transpose()?;
    let scope = SwarmScope::new(swarm_id)?;
    let start = Instant::now();
    let clock = loop {
        if let Some(c) = TickClock::open(&scope) {
            break c;
        }
        if start.elapsed() > CHILD_IDLE {
            return Err(BenchError::Child(format!(
                "clock robot {robot_id}: no clock at {}",
                TickClock::path_of(&scope).display()
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    clock.count_for(robot_id as usize, std::process::id());
    let tick = clock.tick();
    let mut seen = tick.mark();
    clock.answered();
    let work = Duration::from_nanos(work_ns);
    for r in 0..rounds {
        let outcome = wait_loop_on(
            Wake::Clock(tick),
            "floor tick",
            Instant::now() + CHILD_IDLE,
            wait,
            || Ok(tick.mark() != seen),
        )?;
        if outcome == WaitOutcome::DeadlineReached {
            return Err(BenchError::Child(format!(
                "clock robot {robot_id}: no tick {r} within {CHILD_IDLE:?}"
            )));
        }
        // The world raises the word once per round and not again before every answer is in.
        seen = tick.mark();
        match &mut replayer {
            Some(r) => {
                std::hint::black_box(r.decide());
            }
            None => busy(work),
        }
        clock.answered();
    }
    Ok(())
}

/// The results as an aligned text table.
pub fn table(results: &[FloorResult]) -> String {
    let mut out = format!(
        "{:>4} {:>11} {:>10} {:>9}  {:<28} {:<9} {:>9} {:>9}  {:>9} {:>9} {:>9}  {:>9} {:>9} {:>7}\n",
        "N",
        "in-proc µs",
        "robots µs",
        "world µs",
        "wait",
        "work",
        "robot wk",
        "world wk",
        "rt p50",
        "rt p99",
        "round µs",
        "÷ in-proc",
        "p50 ÷",
        "blocks"
    );
    for r in results {
        for row in &r.rows {
            out.push_str(&format!(
                "{:>4} {:>11.1} {:>10.1} {:>9.1}  {:<28} {:<9} {:>9.2} {:>9.1}  {:>9.1} {:>9.1} {:>9.1}  {:>8.2}× {:>8.2}× {:>7.2}\n",
                r.hunters,
                r.in_process_tick_us,
                r.in_process_robots_us,
                r.in_process_world_us,
                row.wait,
                row.work,
                row.robot_work_us,
                row.world_work_us,
                row.round_trip.p50_us,
                row.round_trip.p99_us,
                row.round_mean_us,
                row.vs_in_process,
                row.p50_vs_in_process,
                row.world_blocks_per_round,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Re-executes this test binary as a clock robot (see `child_entry`).
    fn test_spawner(spec: &ChildSpec) -> std::io::Result<std::process::Child> {
        let json = serde_json::to_string(spec).map_err(std::io::Error::other)?;
        std::process::Command::new(std::env::current_exe()?)
            .args([
                "--exact",
                "floor::tests::child_entry",
                "--ignored",
                "--test-threads=1",
                "--quiet",
            ])
            .env(CHILD_SPEC_ENV, json)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .spawn()
    }

    const CHILD_SPEC_ENV: &str = "HFC_FLOOR_TEST_CHILD";

    /// The child side when re-executed by `test_spawner`; does nothing in a normal test run.
    #[test]
    #[ignore = "a child of floor_rounds_complete, not a test of its own"]
    fn child_entry() {
        if let Ok(spec) = std::env::var(CHILD_SPEC_ENV) {
            super::super::run_child(&spec).expect("clock robot");
        }
    }

    #[test]
    fn floor_rounds_complete_and_leave_no_clock() {
        let mut opts = FloorOptions::new(vec![1, 3]);
        opts.rounds = 50;
        opts.warmup = 5;
        opts.iterations = 1;
        opts.sim_repeats = 1;
        opts.waits = vec![WaitStrategy::Block, WaitStrategy::Spin];
        opts.with_decisions = true;
        let scope = SwarmScope::new(&opts.swarm_id).unwrap();
        let report = run(&opts, &test_spawner, &mut |_| {}).expect("floor");
        assert_eq!(report.results.len(), 2);
        for r in &report.results {
            assert!(r.in_process_tick_us > 0.0 && r.in_process_robots_us > 0.0);
            // Two strategies, each bare, with the work as a busy wait and with decisions.
            assert_eq!(r.rows.len(), 6, "{r:?}");
            let works: Vec<&str> = r.rows.iter().map(|w| w.work.as_str()).collect();
            assert_eq!(works, ["none", "busy", "decisions"].repeat(2));
            for row in &r.rows {
                assert!(row.round_trip.p50_us > 0.0, "{row:?}");
                assert!(row.round_mean_us > 0.0, "{row:?}");
                assert!(row.vs_in_process.is_finite() && row.vs_in_process > 0.0);
            }
            assert_eq!(r.rows[0].robot_work_us, 0.0);
            assert!(r.rows[1].robot_work_us > 0.0);
        }
        assert!(
            !TickClock::path_of(&scope).exists(),
            "the clock file is left"
        );
    }

    #[test]
    fn a_replayed_robot_decides_as_in_process_and_starts_again_after_the_last_tick() {
        let replay = Replay {
            hunters: 3,
            iterations: 1,
            seed: 5,
            area_per_hunter: Some(100.0),
        };
        let mut a = Replayer::new(&replay, 1).unwrap();
        let cfg = super::super::swarm::bench_config(3, 1, Some(100.0)).unwrap();
        let mut world = World::new(&cfg, 5).unwrap();
        let mut robots: Vec<Robot> = (0..3).map(|i| Robot::new(&cfg, 5, i, 0)).collect();
        let mut in_process = Vec::new();
        while !world.is_done() {
            let tick = world.observe();
            let cmds: Vec<_> = robots
                .iter_mut()
                .map(|r| Some(r.act(&tick, world.map(), None).velocity))
                .collect();
            in_process.push(cmds[1].unwrap());
            world.step(&cmds);
        }
        assert_eq!(a.ticks.len(), in_process.len().min(REPLAY_TICKS));
        let replayed: Vec<_> = (0..a.ticks.len()).map(|_| a.decide()).collect();
        assert_eq!(replayed, in_process[..replayed.len()]);
        assert_eq!(a.decide(), replayed[0], "from the first tick again");
    }

    #[test]
    fn bad_sizes_are_refused() {
        let spawner = |_: &ChildSpec| -> std::io::Result<std::process::Child> {
            Err(std::io::Error::other("never started"))
        };
        for bad in [vec![], vec![0], vec![shm_layout::MAX_ROBOTS + 1]] {
            let e = run(&FloorOptions::new(bad), &spawner, &mut |_| {}).unwrap_err();
            assert!(e.is_bad_input(), "{e}");
        }
    }
}
