#!/usr/bin/env bash
# Reproduces every figure of BENCHMARKS.md on this machine: builds the release binaries, runs
# each benchmark REPEAT times (runs interleaved, so drifting load hits every benchmark alike)
# into OUT/run<i>/*.json, measures the MPE2/VMAS peers (scripts/bench_peers.py, installed in a
# local virtualenv; skipped peers are listed as such), records the machine, and renders the
# median tables and plots with scripts/plot_bench.
#
# Knobs (environment): OUT (default benchmarks/results), REPEAT (3), PLOTS (benchmarks),
# IPC_ROUNDS (100000; N > 16 uses IPC_ROUNDS_LARGE, 10000), PAYLOAD_MESSAGES (2000),
# SWARM_ITERATIONS (100), SIM_STEPS (100000), PEERS (1; 0 skips the Python peers),
# SKIP_BUILD (0; 1 uses the binaries already in target/release), WAITS / WAIT_ROUNDS (20000) /
# WAIT_REPEAT (3) for the wait-strategy search at N = 4.
# QUICK=1 runs everything with tiny counts (a minute; for checking the pipeline, not figures).
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${OUT:-benchmarks/results}
PLOTS=${PLOTS:-benchmarks}
REPEAT=${REPEAT:-3}
IPC_ROUNDS=${IPC_ROUNDS:-100000}
IPC_ROUNDS_LARGE=${IPC_ROUNDS_LARGE:-10000}
PAYLOAD_MESSAGES=${PAYLOAD_MESSAGES:-2000}
SWARM_ITERATIONS=${SWARM_ITERATIONS:-100}
SIM_STEPS=${SIM_STEPS:-100000}
PEERS=${PEERS:-1}
PEER_ARGS=()
if [[ "${QUICK:-0}" == 1 ]]; then
  REPEAT=1 IPC_ROUNDS=200 IPC_ROUNDS_LARGE=50 PAYLOAD_MESSAGES=50 SWARM_ITERATIONS=5 SIM_STEPS=5000
  PEER_ARGS=(--repeats 1 --mpe-steps 200 --vmas-steps 10 --vmas-envs 1,16)
fi

[[ "${SKIP_BUILD:-0}" == 1 ]] || cargo build --release --bins
SWARM=target/release/swarm
mkdir -p "$OUT"

# What the tables' "machine" line is backed by.
{
  echo "# date";   date -u +%Y-%m-%dT%H:%M:%SZ
  echo "# nproc";  nproc
  echo "# uname";  uname -srvm
  echo "# lscpu";  lscpu
  echo "# rustc";  rustc --version
  echo "# commit"; git rev-parse HEAD 2>/dev/null || true
} > "$OUT/machine.txt"

# Runs a benchmark into a file atomically (a failed run leaves no half-written JSON).
into() {
  local file=$1; shift
  echo "+ $* > $file" >&2
  "$@" > "$file.tmp"
  mv "$file.tmp" "$file"
}

for i in $(seq 1 "$REPEAT"); do
  d="$OUT/run$i"
  mkdir -p "$d"
  echo "== run $i of $REPEAT (load: $(cut -d' ' -f1-3 /proc/loadavg))" >&2
  into "$d/ipc.json" "$SWARM" bench ipc --hunters 1,4,16,64 \
    --rounds "$IPC_ROUNDS" --rounds-large "$IPC_ROUNDS_LARGE" --json
  into "$d/payload.json" "$SWARM" bench payload --messages "$PAYLOAD_MESSAGES" --json
  into "$d/swarm.json" "$SWARM" bench swarm --hunters 4,16,64 \
    --iterations "$SWARM_ITERATIONS" --json
  into "$d/sim.json" "$SWARM" bench sim --steps "$SIM_STEPS" --repeats 3 --json
  if [[ "$PEERS" == 1 ]]; then
    into "$d/peers.json" python3 scripts/bench_peers.py ${PEER_ARGS[@]+"${PEER_ARGS[@]}"}
  fi
done

# The wait-strategy search: iceoryx2 with each strategy against UDS at N = 4 and 64, WAIT_REPEAT times.
WAITS=${WAITS:-spin block spin-then-block:10 spin-then-block:20 spin-then-block:50 spin-then-block:100 spin-then-block:200 spin-then-block:500}
WAIT_ROUNDS=${WAIT_ROUNDS:-20000}
WAIT_ROUNDS_LARGE=${WAIT_ROUNDS_LARGE:-2000}
WAIT_REPEAT=${WAIT_REPEAT:-3}
[[ "${QUICK:-0}" == 1 ]] && WAIT_ROUNDS=100 WAIT_ROUNDS_LARGE=20 WAIT_REPEAT=1
mkdir -p "$OUT/waits"
for i in $(seq 1 "$WAIT_REPEAT"); do
  for w in $WAITS; do
    into "$OUT/waits/${w//:/-}-$i.json" "$SWARM" bench ipc --hunters 4,64 --transports iceoryx2,uds \
      --rounds "$WAIT_ROUNDS" --rounds-large "$WAIT_ROUNDS_LARGE" --iceoryx2-wait "$w" --json
  done
done

scripts/plot_bench "$OUT" "$PLOTS"
echo "tables: $PLOTS/tables.md; plots: $PLOTS/latency_vs_hunters.png, $PLOTS/latency_vs_payload.png" >&2
