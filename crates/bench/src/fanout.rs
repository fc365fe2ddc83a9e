//! Fan-out round-trip measurement: one world process publishes a tick, N robot processes
//! answer it, the world waits for all answers. This is the lock-step loop's transport cost,
//! measured per [`WaitStrategy`]; `swarm bench ipc` is meant to call [`bench_fanout`].
//!
//! The robot side runs in other processes: [`bench_fanout`] hands a spawner a spec string and
//! the spawned process calls [`run_echo_robot_from_spec`] with it (the tests re-execute the
//! test binary with the spec in [`BENCH_CHILD_ENV`]).

use std::process::Child;
use std::time::{Duration, Instant};

use shm_layout::header::SENDER_WORLD;
use shm_layout::{Header, RobotSlot, RobotState, Service, WorldTick};

use hfc_runtime::ipc::{
    Flow, IpcError, SlicePublisher, SwarmNode, SwarmScope, TopicSubscriber, WaitOutcome,
    WaitStrategy, monotonic_ns,
};

/// Environment variable through which a re-executed binary receives its echo-robot spec.
pub const BENCH_CHILD_ENV: &str = "HFC_IPC_BENCH_CHILD";

/// Settings of one fan-out measurement.
#[derive(Debug, Clone, Copy)]
pub struct FanoutBenchOptions {
    /// Robot processes, `1..=MAX_FANOUT_ROBOTS` (1024).
    pub robots: u32,
    /// Measured rounds.
    pub rounds: usize,
    /// Rounds run first and not measured.
    pub warmup_rounds: usize,
    /// Wait strategy of the world and of every robot.
    pub strategy: WaitStrategy,
    /// Busy computation each robot does per tick before answering (stands in for the
    /// strategy and planner).
    pub robot_work: Duration,
    /// Deadline of one round; a round past it counts as a timeout and is not measured.
    pub round_timeout: Duration,
}

impl Default for FanoutBenchOptions {
    fn default() -> Self {
        Self {
            robots: 4,
            rounds: 5_000,
            warmup_rounds: 200,
            strategy: WaitStrategy::default(),
            robot_work: Duration::ZERO,
            round_timeout: Duration::from_millis(500),
        }
    }
}

/// Percentiles of a set of durations, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencySummary {
    /// Number of samples.
    pub count: usize,
    /// Median.
    pub p50_us: f64,
    /// 90th percentile.
    pub p90_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Largest.
    pub max_us: f64,
    /// Mean.
    pub mean_us: f64,
}

impl LatencySummary {
    /// Summarises `samples` (any order). All zero if empty.
    pub fn from_samples(samples: &mut [Duration]) -> Self {
        samples.sort_unstable();
        let n = samples.len();
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        let pick = |p: f64| {
            if n == 0 {
                0.0
            } else {
                let rank = ((p * n as f64).ceil() as usize).clamp(1, n);
                us(samples[rank - 1])
            }
        };
        let mean = if n == 0 {
            0.0
        } else {
            samples.iter().map(|d| us(*d)).sum::<f64>() / n as f64
        };
        Self {
            count: n,
            p50_us: pick(0.50),
            p90_us: pick(0.90),
            p99_us: pick(0.99),
            p999_us: pick(0.999),
            max_us: samples.last().map_or(0.0, |d| us(*d)),
            mean_us: mean,
        }
    }
}

/// Result of [`bench_fanout`].
#[derive(Debug, Clone, Copy)]
pub struct FanoutReport {
    /// The settings measured.
    pub options: FanoutBenchOptions,
    /// Round time: from just before the world sends tick t until it holds every robot's
    /// state for t.
    pub round: LatencySummary,
    /// Rounds that passed `round_timeout`.
    pub timeouts: usize,
}

impl std::fmt::Display for FanoutReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.round;
        write!(
            f,
            "{:<22} robots {} work {:>4} µs  rounds {:>6}  p50 {:>8.1}  p90 {:>8.1}  p99 {:>8.1}  p99.9 {:>9.1}  max {:>9.1}  mean {:>8.1} µs  timeouts {}",
            self.options.strategy.to_string(),
            self.options.robots,
            self.options.robot_work.as_micros(),
            r.count,
            r.p50_us,
            r.p90_us,
            r.p99_us,
            r.p999_us,
            r.max_us,
            r.mean_us,
            self.timeouts
        )
    }
}

/// The spec of echo robot `robot_id` for a process that will call
/// [`run_echo_robot_from_spec`].
pub fn echo_robot_spec(scope: &SwarmScope, robot_id: u32, options: &FanoutBenchOptions) -> String {
    format!(
        "{}\t{}\t{}\t{}\t{}",
        scope.swarm_id(),
        scope.root_path().display(),
        robot_id,
        options.strategy,
        options.robot_work.as_nanos()
    )
}

/// Runs the echo robot a spec describes (see [`echo_robot_spec`]) until the world says done
/// or goes silent for 10 s; returns the number of ticks answered.
pub fn run_echo_robot_from_spec(spec: &str) -> Result<u64, IpcError> {
    let bad = || IpcError::Bench(format!("malformed echo robot spec {spec:?}"));
    let fields: Vec<&str> = spec.split('\t').collect();
    let [swarm_id, root, robot_id, strategy, work_ns] = fields[..] else {
        return Err(bad());
    };
    let scope = SwarmScope::with_root(swarm_id, std::path::Path::new(root))?;
    let robot_id: u32 = robot_id.parse().map_err(|_| bad())?;
    let strategy: WaitStrategy = strategy.parse()?;
    let work = Duration::from_nanos(work_ns.parse().map_err(|_| bad())?);
    run_echo_robot(&scope, robot_id, strategy, work, Duration::from_secs(10))
}

/// The robot side of the measurement: answers every world tick with a [`RobotState`] for
/// that tick (after `work` of busy computation) until a tick with `done = 1`, or until no
/// tick came for `idle_timeout`. Returns the number of ticks answered.
pub fn run_echo_robot(
    scope: &SwarmScope,
    robot_id: u32,
    strategy: WaitStrategy,
    work: Duration,
    idle_timeout: Duration,
) -> Result<u64, IpcError> {
    let node = SwarmNode::create(scope, &format!("bench-robot-{robot_id}"))?;
    let ticks = node.slice_subscriber::<RobotSlot, WorldTick>(Service::WorldTick)?;
    let states = node.publisher::<RobotState>(Service::RobotState)?;
    let mut answered = 0u64;
    loop {
        let Some((tick, _slots)) =
            ticks.receive_latest_until(Instant::now() + idle_timeout, strategy)?
        else {
            return Ok(answered);
        };
        if !work.is_zero() {
            let until = Instant::now() + work;
            while Instant::now() < until {
                std::hint::spin_loop();
            }
        }
        states.send(&RobotState {
            header: Header::new(robot_id, 0, answered, monotonic_ns()),
            tick: tick.tick,
            iteration: tick.iteration,
            ..RobotState::default()
        })?;
        answered += 1;
        if tick.done != 0 {
            return Ok(answered);
        }
    }
}

/// Most robots a fan-out measurement takes: as many as a swarm has slots
/// ([`shm_layout::MAX_ROBOTS`]); the answers are tracked in an [`Answers`] bitset.
pub const MAX_FANOUT_ROBOTS: usize = shm_layout::MAX_ROBOTS;

/// Which of N robots answered the current round: one bit per robot, any N.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Answers {
    words: Vec<u64>,
    robots: usize,
    count: usize,
}

impl Answers {
    /// No answer yet from any of `robots` robots.
    pub fn new(robots: usize) -> Answers {
        Answers {
            words: vec![0; robots.div_ceil(64)],
            robots,
            count: 0,
        }
    }

    /// Forgets every answer (the next round).
    pub fn clear(&mut self) {
        self.words.fill(0);
        self.count = 0;
    }

    /// Records robot `id`'s answer; `true` if it is its first this round (an id outside
    /// `0..robots` is ignored and gives `false`).
    pub fn mark(&mut self, id: usize) -> bool {
        if id >= self.robots {
            return false;
        }
        let (word, bit) = (id / 64, 1u64 << (id % 64));
        let first = self.words[word] & bit == 0;
        if first {
            self.words[word] |= bit;
            self.count += 1;
        }
        first
    }

    /// How many robots answered.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Every robot answered.
    pub fn all(&self) -> bool {
        self.count == self.robots
    }

    /// The robots that did not answer yet, as a list for error messages.
    pub fn missing(&self) -> Vec<usize> {
        (0..self.robots)
            .filter(|id| self.words[id / 64] & (1u64 << (id % 64)) == 0)
            .collect()
    }
}

/// Measures fan-out rounds between this process (the world) and `options.robots` robot
/// processes that `spawn` starts from an echo-robot spec (the caller decides how: re-exec
/// itself with the spec in [`BENCH_CHILD_ENV`], a `swarm bench ipc --echo` sub-command...).
/// The children are always reaped before this returns, killed if they do not finish.
pub fn bench_fanout(
    scope: &SwarmScope,
    options: &FanoutBenchOptions,
    mut spawn: impl FnMut(&str) -> std::io::Result<Child>,
) -> Result<FanoutReport, IpcError> {
    if options.robots == 0 || options.robots as usize > MAX_FANOUT_ROBOTS {
        return Err(IpcError::Bench(format!(
            "robots must be in 1..={MAX_FANOUT_ROBOTS}, not {}",
            options.robots
        )));
    }
    // `auto` becomes what the world and its robots would use on this host.
    let options = &FanoutBenchOptions {
        strategy: options.strategy.resolve(options.robots as usize + 1),
        ..*options
    };
    let node = SwarmNode::create(scope, "bench-world")?;
    let ticks = node.slice_publisher_sized::<RobotSlot, WorldTick>(
        Service::WorldTick,
        options.robots as usize,
    )?;
    let states = node.subscriber::<RobotState>(Service::RobotState)?;

    let mut children = Vec::new();
    let result = (|| {
        for robot_id in 0..options.robots {
            let child = spawn(&echo_robot_spec(scope, robot_id, options))
                .map_err(|e| IpcError::Bench(format!("cannot start echo robot {robot_id}: {e}")))?;
            children.push(child);
        }
        let mut world = BenchWorld {
            ticks: &ticks,
            slots: vec![RobotSlot::default(); options.robots as usize],
            states: &states,
            answers: Answers::new(options.robots as usize),
            robots: options.robots,
            tick: 0,
        };
        world.handshake(Duration::from_secs(20))?;

        let mut samples = Vec::with_capacity(options.rounds);
        let mut timeouts = 0;
        for round in 0..options.warmup_rounds + options.rounds {
            match world.round(options.round_timeout, options.strategy)? {
                Some(elapsed) if round >= options.warmup_rounds => samples.push(elapsed),
                Some(_) => {}
                None => timeouts += 1,
            }
        }
        world.finish()?;
        Ok(FanoutReport {
            options: *options,
            round: LatencySummary::from_samples(&mut samples),
            timeouts,
        })
    })();
    reap(&mut children, Duration::from_secs(10));
    result
}

struct BenchWorld<'a> {
    ticks: &'a SlicePublisher<RobotSlot, WorldTick>,
    /// The tick's slots (as many as robots; their content is not read).
    slots: Vec<RobotSlot>,
    states: &'a TopicSubscriber<RobotState>,
    answers: Answers,
    robots: u32,
    tick: u64,
}

impl BenchWorld<'_> {
    fn send_tick(&mut self, done: bool) -> Result<u64, IpcError> {
        self.tick += 1;
        let tick = self.tick;
        let info = WorldTick {
            header: Header::new(SENDER_WORLD, 0, tick, monotonic_ns()),
            tick,
            robot_count: self.robots,
            done: u8::from(done),
            ..WorldTick::default()
        };
        self.ticks.send(&info, &self.slots)?;
        Ok(tick)
    }

    /// Repeats ticks until every robot has answered one: connections are established (the
    /// first sample on a new connection is slow) before anything is timed.
    fn handshake(&mut self, timeout: Duration) -> Result<(), IpcError> {
        let give_up = Instant::now() + timeout;
        let mut seen = Answers::new(self.robots as usize);
        while !seen.all() {
            if Instant::now() >= give_up {
                return Err(IpcError::Bench(format!(
                    "echo robots did not all answer within {timeout:?} (silent: {:?})",
                    seen.missing()
                )));
            }
            self.send_tick(false)?;
            self.states.receive_until(
                Instant::now() + Duration::from_millis(10),
                WaitStrategy::Block,
                |s| {
                    seen.mark(s.header.robot_id as usize);
                    Flow::Continue
                },
            )?;
        }
        // Let stragglers of the handshake arrive, then forget them.
        self.states.receive_until(
            Instant::now() + Duration::from_millis(20),
            WaitStrategy::Block,
            |_| Flow::Continue,
        )?;
        Ok(())
    }

    /// One measured round; `None` if not every answer came before `timeout`.
    fn round(
        &mut self,
        timeout: Duration,
        strategy: WaitStrategy,
    ) -> Result<Option<Duration>, IpcError> {
        let start = Instant::now();
        let tick = self.send_tick(false)?;
        let answered = &mut self.answers;
        answered.clear();
        let outcome = self.states.receive_until(start + timeout, strategy, |s| {
            if s.tick == tick {
                answered.mark(s.header.robot_id as usize);
            }
            if answered.all() {
                Flow::Stop
            } else {
                Flow::Continue
            }
        })?;
        let elapsed = start.elapsed();
        Ok((outcome == WaitOutcome::Done).then_some(elapsed))
    }

    fn finish(&mut self) -> Result<(), IpcError> {
        let tick = self.send_tick(true)?;
        let answered = &mut self.answers;
        answered.clear();
        self.states.receive_until(
            Instant::now() + Duration::from_secs(2),
            WaitStrategy::Block,
            |s| {
                if s.tick == tick {
                    answered.mark(s.header.robot_id as usize);
                }
                if answered.all() {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            },
        )?;
        Ok(())
    }
}

/// Waits for every child to exit, killing those still running after `grace`; always reaps.
fn reap(children: &mut Vec<Child>, grace: Duration) {
    let until = Instant::now() + grace;
    for child in children.iter_mut() {
        loop {
            match child.try_wait() {
                Ok(Some(_)) => break,
                Ok(None) if Instant::now() < until => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
            }
        }
    }
    children.clear();
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use hfc_runtime::ipc::testing::TestSwarm;
    use std::process::{Command, Stdio};

    /// The child half of the fan-out tests: a no-op unless started by [`spawn_echo_child`].
    #[test]
    fn echo_robot_child() {
        if let Ok(spec) = std::env::var(BENCH_CHILD_ENV) {
            let answered = run_echo_robot_from_spec(&spec).expect("echo robot failed");
            assert!(answered > 0, "echo robot answered no tick");
        }
    }

    /// Re-executes this test binary as an echo robot.
    pub(crate) fn spawn_echo_child(spec: &str) -> std::io::Result<Child> {
        Command::new(std::env::current_exe()?)
            .args([
                "--exact",
                "fanout::tests::echo_robot_child",
                "--test-threads=1",
                "--quiet",
            ])
            .env(BENCH_CHILD_ENV, spec)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
    }

    #[test]
    fn fanout_rounds_complete_with_every_wait_strategy() {
        for strategy in [
            WaitStrategy::Spin,
            WaitStrategy::Block,
            WaitStrategy::SpinThenBlock {
                spin: Duration::from_micros(50),
            },
        ] {
            let swarm = TestSwarm::new("fanout-smoke");
            let options = FanoutBenchOptions {
                robots: 2,
                rounds: 50,
                warmup_rounds: 5,
                strategy,
                robot_work: Duration::ZERO,
                round_timeout: Duration::from_secs(2),
            };
            let report = bench_fanout(&swarm.scope, &options, spawn_echo_child)
                .unwrap_or_else(|e| panic!("{strategy}: {e}"));
            assert_eq!(report.round.count + report.timeouts, 50, "{report}");
            swarm.assert_empty();
        }
    }

    #[test]
    fn answers_track_any_number_of_robots() {
        for n in [1, 63, 64, 65, 256, MAX_FANOUT_ROBOTS] {
            let mut a = Answers::new(n);
            assert!(!a.all());
            for id in (0..n).rev() {
                assert!(a.mark(id), "{n}: first answer of {id}");
                assert!(!a.mark(id), "{n}: second answer of {id}");
            }
            assert!(!a.mark(n), "an id past the swarm is ignored");
            assert!(a.all() && a.count() == n && a.missing().is_empty());
            a.clear();
            assert_eq!(a.count(), 0);
            a.mark(n - 1);
            assert_eq!(a.missing().len(), n - 1);
        }
    }

    #[test]
    fn latency_summary_picks_nearest_rank_percentiles() {
        let mut samples: Vec<Duration> = (1..=100).map(Duration::from_micros).collect();
        let s = LatencySummary::from_samples(&mut samples);
        assert_eq!(s.count, 100);
        assert_eq!(s.p50_us, 50.0);
        assert_eq!(s.p99_us, 99.0);
        assert_eq!(s.max_us, 100.0);
        assert_eq!(LatencySummary::from_samples(&mut []).count, 0);
    }

    /// The measurement behind the default wait strategy. Run with
    /// `cargo test --release -p hfc-bench --lib fanout::tests::fanout_wait_strategies -- --ignored --nocapture`.
    /// Environment knobs: `HFC_BENCH_ROUNDS` (default 5000), `HFC_BENCH_WORK_US` (comma list,
    /// default `0,20`), `HFC_BENCH_ROBOTS` (default 4).
    #[test]
    #[ignore = "measurement, minutes long; run explicitly"]
    fn fanout_wait_strategies() {
        let env_num = |k: &str, d: usize| {
            std::env::var(k)
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(d)
        };
        let rounds = env_num("HFC_BENCH_ROUNDS", 5000);
        let robots = env_num("HFC_BENCH_ROBOTS", 4) as u32;
        let works: Vec<u64> = std::env::var("HFC_BENCH_WORK_US")
            .unwrap_or_else(|_| "0,20".to_string())
            .split(',')
            .filter_map(|w| w.trim().parse().ok())
            .collect();
        let strategies = match std::env::var("HFC_BENCH_STRATEGIES") {
            Ok(list) => list
                .split(',')
                .map(|s| s.trim().parse().expect("bad strategy"))
                .collect::<Vec<WaitStrategy>>(),
            Err(_) => vec![
                WaitStrategy::Spin,
                WaitStrategy::Block,
                WaitStrategy::SpinThenBlock {
                    spin: Duration::from_micros(20),
                },
                WaitStrategy::SpinThenBlock {
                    spin: Duration::from_micros(100),
                },
                WaitStrategy::SpinThenBlock {
                    spin: Duration::from_micros(500),
                },
            ],
        };
        for work in works {
            for strategy in &strategies {
                let swarm = TestSwarm::new("fanout-bench");
                let options = FanoutBenchOptions {
                    robots,
                    rounds,
                    warmup_rounds: 200,
                    strategy: *strategy,
                    robot_work: Duration::from_micros(work),
                    round_timeout: Duration::from_millis(500),
                };
                let report = bench_fanout(&swarm.scope, &options, spawn_echo_child).expect("bench");
                println!("{report}");
                swarm.assert_empty();
            }
        }
    }
}
