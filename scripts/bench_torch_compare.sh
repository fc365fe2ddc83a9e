#!/usr/bin/env bash
# candle against PyTorch on one full MADDPG update (4 agents, observation 24, batch 1024,
# actors 64-64, critics 128-128, per-agent minibatches), side by side in the same minutes:
# ROUNDS rounds, each running, for every thread count in THREADS, `swarm bench learner`
# (candle, RAYON_NUM_THREADS=T) and `scripts/bench_torch_maddpg.py --threads T` (PyTorch in
# target/torch-venv) one after the other, alternating which goes first. Prints every run, the
# 1-minute load average before it, and per thread count the median of the runs' medians and
# the ratio PyTorch / candle, and the CPU time per update (candle: the calling thread's, which
# is all of it at one thread; PyTorch: the whole process's). Every JSON line goes to
# OUT/runs.jsonl.
#
#   scripts/bench_torch_compare.sh                 # ROUNDS=5, THREADS="1 2"
#   INSTALL=1 scripts/bench_torch_compare.sh       # install torch into target/torch-venv first
#   SKIP_BUILD=1 ROUNDS=3 OUT=/tmp/t scripts/bench_torch_compare.sh
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS="${ROUNDS:-5}"
THREADS="${THREADS:-1 2}"
ITERS="${ITERS:-15}"
OUT="${OUT:-target/bench-torch}"
PY=target/torch-venv/bin/python
[ -n "${SKIP_BUILD:-}" ] || cargo build --release -p hfc-cli
if [ -n "${INSTALL:-}" ] || [ ! -x "$PY" ]; then
  python3 scripts/bench_torch_maddpg.py --install --iters 1 --warmup 0 >/dev/null
fi
mkdir -p "$OUT"
: >"$OUT/runs.jsonl"
load() { cut -d' ' -f1 /proc/loadavg; }
candle() {
  local l; l=$(load)
  RAYON_NUM_THREADS="$1" target/release/swarm bench learner --iters "$ITERS" --json |
    python3 -c "import json,sys; v=json.load(sys.stdin); v.update(impl='candle', threads=$1, load1=$l); print(json.dumps(v))"
}
torch() {
  local l; l=$(load)
  "$PY" scripts/bench_torch_maddpg.py --threads "$1" --iters "$ITERS" |
    python3 -c "import json,sys; v=json.loads(sys.stdin.readline()); v.update(load1=$l); print(json.dumps(v))"
}
for r in $(seq 1 "$ROUNDS"); do
  for t in $THREADS; do
    if [ $((r % 2)) -eq 1 ]; then
      candle "$t" >>"$OUT/runs.jsonl"; torch "$t" >>"$OUT/runs.jsonl"
    else
      torch "$t" >>"$OUT/runs.jsonl"; candle "$t" >>"$OUT/runs.jsonl"
    fi
    tail -n 2 "$OUT/runs.jsonl" | python3 -c "
import json, sys
for l in sys.stdin:
    v = json.loads(l)
    cpu = v.get('median_thread_cpu_ms', v.get('median_process_cpu_ms', 0))
    print(f\"round $r  {v['impl']:>7} {v['threads']} thread(s): median {v['median_ms']:.1f} ms \"
          f\"(min {v['min_ms']:.1f}, max {v['max_ms']:.1f}), CPU {cpu:.1f} ms, load {v['load1']}\")"
  done
done
python3 - "$OUT/runs.jsonl" <<'EOF'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
print("| threads | candle median ms (runs) | PyTorch median ms (runs) | PyTorch / candle | "
      "CPU ms per update, candle / PyTorch | load |")
print("|---:|---:|---:|---:|---:|---|")
for t in sorted({r["threads"] for r in runs}):
    c = [r["median_ms"] for r in runs if r["impl"] == "candle" and r["threads"] == t]
    p = [r["median_ms"] for r in runs if r["impl"] == "pytorch" and r["threads"] == t]
    loads = [r["load1"] for r in runs if r["threads"] == t]
    if not c or not p:
        continue
    mc, mp = statistics.median(c), statistics.median(p)
    cc = statistics.median(r["median_thread_cpu_ms"] for r in runs
                           if r["impl"] == "candle" and r["threads"] == t)
    cp = statistics.median(r["median_process_cpu_ms"] for r in runs
                           if r["impl"] == "pytorch" and r["threads"] == t)
    print(f"| {t} | {mc:.1f} ({', '.join(f'{x:.0f}' for x in c)}) | {mp:.1f} "
          f"({', '.join(f'{x:.0f}' for x in p)}) | {mp / mc:.2f} | {cc:.1f} / {cp:.1f} | "
          f"{min(loads)}–{max(loads)} |")
EOF
