//! `swarm bench ipc|payload|swarm|floor|bridge|sim|learner|report`: latency and throughput against the
//! alternatives, measured in one invocation on one machine (see `BENCHMARKS.md`). The machine
//! line and progress come first (progress on stderr), then the table, or with `--json` one
//! JSON object instead. The hidden `bench child` is the far side of a benchmark, started by
//! the benchmark itself from this executable.
//!
//! Exit codes: 0 measured; 2 for a bad flag (a list, a swarm id, a strategy), a bad config, or
//! a report directory without results; 1 when a transport, a child or the swarm fails.

use crate::failure::{CliError, ToolError};
use crate::output::json_or_table;
use hfc_bench::{self as bench, BenchError};
use hfc_core::config::StrategyKind;
use hfc_runtime::ipc::WaitStrategy;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    benchmark: Benchmark,
}

#[derive(clap::Subcommand)]
enum Benchmark {
    /// World → N robot processes → world rounds over iceoryx2, iceoryx2 busy-poll, Unix
    /// sockets and TCP loopback: round-trip and one-way latency percentiles, rounds/s.
    Ipc(IpcArgs),
    /// One-way latency against payload size, 64 B … 4 MiB: iceoryx2 zero-copy slices vs sockets.
    Payload(PayloadArgs),
    /// The real lock-step swarm (swarm-launch) against the in-process loop on the same hunt:
    /// ticks/s and a per-tick breakdown.
    Swarm(SwarmArgs),
    /// The least a tick costs with one process per robot: N bare processes doing the tick
    /// clock's round trip (no messages), bare and with the in-process loop's work as a busy
    /// wait, against the in-process loop's tick.
    Floor(FloorArgs),
    /// Tick round trip of a 4-hunter swarm split over two hosts (network namespaces, each
    /// process with private /dev/shm and /tmp, everything between them over swarm-bridge)
    /// against the same hunt on one host. Needs root.
    Bridge(BridgeArgs),
    /// Zenoh's own put() → callback between the bridge benchmark's two namespace hosts, with
    /// the bridge's Zenoh settings: a ping-pong idle and beside single-host hunts. Needs root.
    BridgeFloor(BridgeFloorArgs),
    /// In-process environment steps per second (4 hunters, 1 target, 4 obstacles), one
    /// environment on one core and vectorized over every core.
    Sim(SimArgs),
    /// One full MADDPG update (every agent's critic and actor step and the soft updates) at
    /// the size of `scripts/bench_torch_maddpg.py`: milliseconds per update. candle's thread
    /// count is `RAYON_NUM_THREADS` (read when candle first multiplies).
    Learner(LearnerArgs),
    /// Merge the JSON of several runs (DIR/run*/*.json) into median tables and plots.
    Report(ReportArgs),
    /// (internal) The far side of a benchmark, started by the benchmark itself.
    #[command(hide = true)]
    Child(ChildArgs),
    /// (internal) One side of `bridge-floor`'s ping-pong, started by the benchmark itself.
    #[command(hide = true)]
    ZenohPeer(ZenohPeerArgs),
}

#[derive(clap::Args)]
struct IpcArgs {
    /// Swarm sizes N, comma-separated, each 1..=64 (the answers are tracked in a 64-bit mask).
    #[arg(long, default_value = "1,4,16,64")]
    hunters: String,
    /// Transports, comma-separated: iceoryx2, iceoryx2-poll, uds, tcp.
    #[arg(long, default_value = "iceoryx2,iceoryx2-poll,uds,tcp")]
    transports: String,
    /// Measured rounds per transport and N.
    #[arg(long, default_value_t = bench::ipc::DEFAULT_ROUNDS)]
    rounds: usize,
    /// Measured rounds for N above 16 (at most --rounds).
    #[arg(long, default_value_t = bench::ipc::DEFAULT_ROUNDS_LARGE)]
    rounds_large: usize,
    /// Unmeasured rounds first [default: a tenth of the rounds, 10..=2000].
    #[arg(long)]
    warmup: Option<usize>,
    /// iceoryx2 swarm id of the benchmark's services [default: a fresh one].
    #[arg(long)]
    swarm_id: Option<String>,
    /// Wait strategy of the iceoryx2 transport: auto (a spin while every process has a core,
    /// else a spin only while the host has no other work), spin, block, spin-then-block:<µs>,
    /// or spin-while-idle:<µs>
    /// [default: the swarm's].
    #[arg(long)]
    iceoryx2_wait: Option<WaitStrategy>,
    /// The world's own wait strategy on the iceoryx2 transports [default: the robots'].
    #[arg(long)]
    world_wait: Option<WaitStrategy>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct PayloadArgs {
    /// Payload sizes in bytes, comma-separated [default: 64, 256, … 4 MiB in steps of 4].
    #[arg(long)]
    sizes: Option<String>,
    /// Measured messages per size and transport.
    #[arg(long, default_value_t = bench::payload::DEFAULT_MESSAGES)]
    messages: usize,
    /// Transports, comma-separated: iceoryx2, iceoryx2-poll, uds, tcp.
    #[arg(long, default_value = "iceoryx2,uds")]
    transports: String,
    /// iceoryx2 swarm id of the benchmark's services [default: a fresh one].
    #[arg(long)]
    swarm_id: Option<String>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct SwarmArgs {
    /// Swarm sizes N, comma-separated, each 1..=1024.
    #[arg(long, default_value = "4,16,64")]
    hunters: String,
    /// HFC iterations per hunt (10 ticks each; capture is switched off).
    #[arg(long, default_value_t = 100)]
    iterations: u32,
    /// The hunt's seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Multi-process runs per N (median reported).
    #[arg(long, default_value_t = 3)]
    swarm_repeats: usize,
    /// In-process runs per N (median reported).
    #[arg(long, default_value_t = 5)]
    sim_repeats: usize,
    /// How the processes wait: auto (a spin while every process has a core, else a spin only
    /// while the host has no other work), spin, block, spin-then-block:<µs>, or
    /// spin-while-idle:<µs>.
    #[arg(long, default_value_t = WaitStrategy::default())]
    wait: WaitStrategy,
    /// The world's area per hunter in m² (world and obstacle count grow with N at the
    /// default world's density, 100); 0 keeps the default 20 × 20 m world for every N.
    #[arg(long, default_value_t = 100.0)]
    area_per_hunter: f32,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct FloorArgs {
    /// Swarm sizes N, comma-separated, each 1..=1024.
    #[arg(long, default_value = "4,16,64")]
    hunters: String,
    /// Measured rounds per N and strategy.
    #[arg(long, default_value_t = 2000)]
    rounds: usize,
    /// Unmeasured rounds first.
    #[arg(long, default_value_t = 200)]
    warmup: usize,
    /// Wait strategies of the world and the robots, comma-separated (auto, spin, block,
    /// spin-then-block:<µs>).
    #[arg(long, default_value = "block,spin-then-block:50,spin")]
    waits: String,
    /// Only the bare round trip, not also with the in-process work as a busy wait.
    #[arg(long)]
    no_work: bool,
    /// Also a row with each robot's real decisions on the hunt's first ticks instead of the
    /// busy wait (every child first runs up to 256 ticks of the hunt in-process: slow at
    /// large N).
    #[arg(long)]
    decisions: bool,
    /// HFC iterations of the in-process hunt (10 ticks each; capture off).
    #[arg(long, default_value_t = 100)]
    iterations: u32,
    /// In-process runs per N (median reported).
    #[arg(long, default_value_t = 5)]
    sim_repeats: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct BridgeArgs {
    /// Seeds, each run single-host and split (medians reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// The first seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A split run per seed with this environment for both hosts, `NAME:VAR=VALUE …`, e.g.
    /// `lowlat:HFC_BRIDGE_ZENOH=transport/unicast/lowlatency=true` (repeatable; default: one
    /// run with the build's defaults). Variants run back to back after each seed's
    /// single-host run; the first is the one the run's `split` reports.
    #[arg(long = "variant", value_name = "NAME:ENV")]
    variants: Vec<bench::bridge::Variant>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct BridgeFloorArgs {
    /// Rounds; each runs every variant idle and beside hunts (medians reported).
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Timed messages per ping-pong.
    #[arg(long, default_value_t = 2000)]
    pings: usize,
    /// Bytes per message (136: a 4-hunter world tick).
    #[arg(long, default_value_t = 136)]
    size: usize,
    /// Pause between an answer and the next message, µs.
    #[arg(long, default_value_t = 200)]
    gap_us: u64,
    /// Only idle, not also beside hunts.
    #[arg(long)]
    idle_only: bool,
    /// A ping-pong per round with this environment for both peers, `NAME:VAR=VALUE …`
    /// (repeatable; default: the build's defaults), as for `bench bridge`.
    #[arg(long = "variant", value_name = "NAME:ENV")]
    variants: Vec<bench::bridge::Variant>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ZenohPeerArgs {
    /// `ping` (listens, times) or `pong` (connects, answers).
    role: String,
    #[arg(long)]
    listen: Vec<String>,
    #[arg(long)]
    connect: Vec<String>,
    #[arg(long, default_value_t = 136)]
    size: usize,
    #[arg(long, default_value_t = 2000)]
    pings: usize,
    #[arg(long, default_value_t = 200)]
    gap_us: u64,
}

#[derive(clap::Args)]
struct SimArgs {
    /// Env steps per measurement.
    #[arg(long, default_value_t = 200_000)]
    steps: u64,
    /// Environment counts of the vectorized runs, comma-separated.
    #[arg(long, default_value = "2,16,256")]
    envs: String,
    /// Threads of the vectorized runs, comma-separated (each measured, alternately)
    /// [default: the number of cores].
    #[arg(long)]
    threads: Option<String>,
    /// Steps per episode before a reset.
    #[arg(long, default_value_t = 100)]
    episode_steps: u32,
    /// Runs per measurement (median reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Action sources, comma-separated strategies (hfc, random, ...).
    #[arg(long, default_value = "hfc,random")]
    strategies: String,
    /// Instead of env steps: the in-process hunt of `bench swarm` at these team sizes
    /// (comma-separated), the world grown at a fixed density; µs per robot-tick against the
    /// first size, and the hunt's build time.
    #[arg(long, value_name = "N,…")]
    scale: Option<String>,
    /// With --scale: HFC iterations per hunt (10 ticks each).
    #[arg(long, default_value_t = 100)]
    iterations: u32,
    /// With --scale: m² of world per hunter.
    #[arg(long, default_value_t = 100.0)]
    area_per_hunter: f32,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ReportArgs {
    /// Directory holding run1/, run2/, ... with ipc.json, payload.json, swarm.json,
    /// sim.json, peers.json.
    #[arg(long, value_name = "DIR")]
    dir: PathBuf,
    /// Where tables.md and the PNG plots go [default: DIR].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct LearnerArgs {
    /// Agents.
    #[arg(long, default_value_t = 4)]
    agents: usize,
    /// Observation values per agent.
    #[arg(long, default_value_t = 24)]
    obs: usize,
    /// Minibatch rows.
    #[arg(long, default_value_t = 1024)]
    batch: usize,
    /// Untimed updates first.
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Timed updates.
    #[arg(long, default_value_t = 15)]
    iters: usize,
    /// One minibatch per agent (`per_agent`, the default learner's) or one shared (`shared`).
    #[arg(long, default_value = "per_agent")]
    minibatch: String,
    /// Print one JSON object instead of the line.
    #[arg(long)]
    json: bool,
}

/// What `swarm bench learner` measured.
#[derive(serde::Serialize)]
struct LearnerReport {
    agents: usize,
    obs: usize,
    batch: usize,
    actor_hidden: Vec<usize>,
    critic_hidden: Vec<usize>,
    minibatch: String,
    /// `RAYON_NUM_THREADS` as set (candle's matmul threads), `null` when unset.
    rayon_num_threads: Option<String>,
    allocator_tuned: bool,
    median_ms: f64,
    min_ms: f64,
    max_ms: f64,
    median_thread_cpu_ms: f64,
    samples_ms: Vec<f64>,
}

#[derive(clap::Args)]
struct ChildArgs {
    /// The child's JSON spec.
    spec: String,
}

pub fn run(args: Args) -> Result<(), CliError> {
    match args.benchmark {
        Benchmark::Ipc(a) => ipc(a),
        Benchmark::Payload(a) => payload(a),
        Benchmark::Swarm(a) => swarm(a),
        Benchmark::Floor(a) => floor(a),
        Benchmark::Bridge(a) => bridge(a),
        Benchmark::BridgeFloor(a) => bridge_floor(a),
        Benchmark::ZenohPeer(a) => zenoh_peer(a),
        Benchmark::Sim(a) => sim(a),
        Benchmark::Learner(a) => learner(a),
        Benchmark::Report(a) => report(a),
        Benchmark::Child(a) => Ok(bench::run_child(&a.spec)?),
    }
}

/// Starts the far side of a benchmark: this executable, as `swarm bench child SPEC`.
fn spawner() -> Result<impl Fn(&bench::ChildSpec) -> std::io::Result<std::process::Child>, CliError>
{
    let exe = std::env::current_exe().map_err(ToolError::Io)?;
    Ok(bench::self_spawner(
        exe,
        vec!["bench".into(), "child".into()],
    ))
}

/// A benchmark's own swarm id, checked as the swarm's would be.
fn checked_swarm_id(id: String) -> Result<String, CliError> {
    hfc_runtime::ipc::node_name_prefix(&id).map_err(|e| BenchError::BadInput(e.to_string()))?;
    Ok(id)
}

fn ipc(a: IpcArgs) -> Result<(), CliError> {
    let spawner = spawner()?;
    let mut opts = bench::ipc::IpcBenchOptions::new(bench::parse_list("--hunters", &a.hunters)?);
    opts.transports = bench::parse_list("--transports", &a.transports)?;
    opts.rounds = a.rounds;
    opts.rounds_large = a.rounds_large;
    opts.warmup = a.warmup;
    if let Some(w) = a.iceoryx2_wait {
        opts.iceoryx2_wait = w;
    }
    opts.world_wait = a.world_wait;
    if let Some(id) = a.swarm_id {
        opts.swarm_id = checked_swarm_id(id)?;
    }
    if !a.json {
        println!("{}", bench::MachineInfo::current());
        println!(
            "{} rounds per transport and N (N > {}: {}), warm-up first; robots answer at once",
            opts.rounds,
            bench::ipc::LARGE_SWARM,
            opts.rounds_for(u32::MAX)
        );
        eprint!("{}", bench::ipc::table_header());
    }
    // Progress on stderr, as each measurement ends; the final table has the ratios.
    let report = bench::ipc::run(&opts, &spawner, &mut |r| {
        if !a.json {
            eprint!("{}", bench::ipc::table_row(r));
        }
    })?;
    json_or_table(a.json, &report, || bench::ipc::table(&report.results))
}

/// `swarm bench learner`: the update `scripts/bench_torch_maddpg.py` times in PyTorch (actors
/// 64-64, critics 128-128, the default learner otherwise), with the allocator tuned as in
/// `swarm train`.
fn learner(a: LearnerArgs) -> Result<(), CliError> {
    let minibatch = match a.minibatch.as_str() {
        "per_agent" => hfc_learn::Minibatch::PerAgent,
        "shared" => hfc_learn::Minibatch::Shared,
        other => {
            return Err(BenchError::BadInput(format!(
                "--minibatch {other}: expected per_agent or shared"
            ))
            .into());
        }
    };
    let allocator_tuned = hfc_learn::tune_allocator_for_training();
    let cfg = hfc_learn::MaddpgConfig {
        batch_size: a.batch,
        actor_hidden: vec![64, 64],
        critic_hidden: vec![128, 128],
        minibatch,
        ..hfc_learn::MaddpgConfig::default()
    };
    let t = bench::learner::bench_update(&cfg, a.agents, a.obs, a.warmup, a.iters.max(1))
        .map_err(|e| BenchError::BadInput(format!("the learner refused the sizes: {e}")))?;
    let report = LearnerReport {
        agents: a.agents,
        obs: a.obs,
        batch: a.batch,
        actor_hidden: cfg.actor_hidden.clone(),
        critic_hidden: cfg.critic_hidden.clone(),
        minibatch: a.minibatch,
        rayon_num_threads: std::env::var("RAYON_NUM_THREADS").ok(),
        allocator_tuned,
        median_ms: t.median_ms,
        min_ms: t.min_ms,
        max_ms: t.max_ms,
        median_thread_cpu_ms: t.median_thread_cpu_ms,
        samples_ms: t.samples_ms,
    };
    json_or_table(a.json, &report, || {
        format!(
            "update of {} agents, obs {}, batch {}, actors 64-64, critics 128-128, {} \
             (RAYON_NUM_THREADS {}): median {:.2} ms, min {:.2}, max {:.2}; thread CPU {:.2} ms\n",
            report.agents,
            report.obs,
            report.batch,
            report.minibatch,
            report.rayon_num_threads.as_deref().unwrap_or("unset"),
            report.median_ms,
            report.min_ms,
            report.max_ms,
            report.median_thread_cpu_ms
        )
    })
}

fn payload(a: PayloadArgs) -> Result<(), CliError> {
    let spawner = spawner()?;
    let mut opts = bench::payload::PayloadBenchOptions::default();
    if let Some(s) = a.sizes {
        opts.sizes = bench::parse_list("--sizes", &s)?;
    }
    opts.messages = a.messages;
    opts.transports = bench::parse_list("--transports", &a.transports)?;
    if let Some(id) = a.swarm_id {
        opts.swarm_id = checked_swarm_id(id)?;
    }
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    let report = bench::payload::run(&opts, &spawner, &mut |_| {})?;
    json_or_table(a.json, &report, || bench::payload::table(&report.results))
}

fn swarm(a: SwarmArgs) -> Result<(), CliError> {
    let mut opts =
        bench::swarm::SwarmBenchOptions::new(bench::parse_list("--hunters", &a.hunters)?);
    opts.iterations = a.iterations;
    opts.seed = a.seed;
    opts.swarm_repeats = a.swarm_repeats;
    opts.sim_repeats = a.sim_repeats;
    opts.wait = a.wait;
    opts.area_per_hunter = (a.area_per_hunter > 0.0).then_some(a.area_per_hunter);
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    let report = bench::swarm::run(&opts, &mut |_| {})?;
    json_or_table(a.json, &report, || bench::swarm::table(&report.results))
}

fn floor(a: FloorArgs) -> Result<(), CliError> {
    let spawner = spawner()?;
    let mut opts = bench::floor::FloorOptions::new(bench::parse_list("--hunters", &a.hunters)?);
    opts.rounds = a.rounds;
    opts.warmup = a.warmup;
    opts.waits = bench::parse_list("--waits", &a.waits)?;
    opts.with_work = !a.no_work;
    opts.with_decisions = a.decisions;
    opts.iterations = a.iterations;
    opts.sim_repeats = a.sim_repeats;
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    let report = bench::floor::run(&opts, &spawner, &mut |r| {
        if !a.json {
            eprint!("{}", bench::floor::table(std::slice::from_ref(r)));
        }
    })?;
    json_or_table(a.json, &report, || bench::floor::table(&report.results))
}

fn bridge(a: BridgeArgs) -> Result<(), CliError> {
    let mut opts = bench::bridge::BridgeBenchOptions {
        runs: a.runs,
        seed: a.seed,
        ..Default::default()
    };
    if !a.variants.is_empty() {
        opts.variants = a.variants;
    }
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    // Progress on stderr in both modes: a seed takes seconds per variant.
    let report = bench::bridge::run(&opts, &mut |r| {
        eprint!("{}", bench::bridge::row(r));
        for v in &r.variants {
            for line in &v.stderr_when_differs {
                eprintln!("  {} seed {}: {line}", v.variant, r.seed);
            }
        }
    })?;
    json_or_table(a.json, &report, || bench::bridge::summary(&report))
}

fn bridge_floor(a: BridgeFloorArgs) -> Result<(), CliError> {
    let mut opts = bench::bridge_floor::FloorOptions {
        rounds: a.rounds,
        pings: a.pings,
        size: a.size,
        gap: std::time::Duration::from_micros(a.gap_us),
        beside_hunts: !a.idle_only,
        ..Default::default()
    };
    if !a.variants.is_empty() {
        opts.variants = a.variants;
    }
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    let report = bench::bridge_floor::run(&opts, &mut |r| {
        eprint!("{}", bench::bridge_floor::row(r));
    })?;
    json_or_table(a.json, &report, || bench::bridge_floor::summary(&report))
}

fn zenoh_peer(a: ZenohPeerArgs) -> Result<(), CliError> {
    use hfc_bridge::probe::{ProbeOptions, run_ping, run_pong};
    // The bridge's Zenoh threads, so the probe measures the bridge's Zenoh.
    // SAFETY: this process runs only the probe; no thread has been started yet.
    unsafe { hfc_bridge::role::default_zenoh_runtime() };
    let zenoh_overrides = hfc_bridge::role::zenoh_overrides(
        &std::env::var(hfc_bridge::role::ZENOH_ENV).unwrap_or_default(),
    )
    .map_err(BenchError::BadInput)?;
    let opts = ProbeOptions {
        listen: a.listen,
        connect: a.connect,
        zenoh_overrides,
        size: a.size,
        pings: a.pings,
        warmup: a.pings / 10 + 1,
        gap: std::time::Duration::from_micros(a.gap_us),
    };
    let failed = |e: hfc_bridge::BridgeError| BenchError::Child(format!("zenoh peer: {e}"));
    match a.role.as_str() {
        "ping" => {
            let report = run_ping(&opts).map_err(failed)?;
            json_or_table(true, &report, String::new)
        }
        "pong" => {
            let stop = std::sync::atomic::AtomicBool::new(false);
            run_pong(&opts, &stop).map_err(failed)?;
            Ok(())
        }
        other => Err(BenchError::BadInput(format!("{other:?} is neither ping nor pong")).into()),
    }
}

fn sim(a: SimArgs) -> Result<(), CliError> {
    if let Some(sizes) = &a.scale {
        return scale(&a, sizes);
    }
    let mut opts = bench::sim::SimBenchOptions {
        steps: a.steps,
        envs: bench::parse_list("--envs", &a.envs)?,
        episode_steps: a.episode_steps,
        repeats: a.repeats,
        ..Default::default()
    };
    if let Some(t) = &a.threads {
        opts.threads = bench::parse_list("--threads", t)?;
    }
    opts.strategies = a
        .strategies
        .split(',')
        .map(|s| {
            <StrategyKind as clap::ValueEnum>::from_str(s.trim(), false)
                .map_err(|_| BenchError::BadInput(format!("--strategies: unknown strategy {s:?}")))
        })
        .collect::<Result<_, _>>()?;
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    let report = bench::sim::run(&opts, &mut |_| {})?;
    json_or_table(a.json, &report, || bench::sim::table(&report.results))
}

/// `bench sim --scale`: the in-process cost per robot-tick against the team's size.
fn scale(a: &SimArgs, sizes: &str) -> Result<(), CliError> {
    let opts = bench::scale::ScaleOptions {
        hunters: bench::parse_list("--scale", sizes)?,
        iterations: a.iterations,
        area_per_hunter: a.area_per_hunter,
        repeats: a.repeats,
        ..Default::default()
    };
    if !a.json {
        println!("{}", bench::MachineInfo::current());
    }
    let rounds = opts.repeats;
    let report = bench::scale::run(&opts, &mut |r| eprintln!("round {r} of {rounds} done"))?;
    json_or_table(a.json, &report, || bench::scale::table(&report.results))
}

fn report(a: ReportArgs) -> Result<(), CliError> {
    let out = a.out.unwrap_or_else(|| a.dir.clone());
    for path in bench::report::write_report(&a.dir, &out)? {
        println!("{}", path.display());
    }
    Ok(())
}
