#!/usr/bin/env bash
# What `swarm-launch --record` costs the multi-process hunt: ticks per second of the same
# 4-hunter lock-step hunt (capture off, 300 iterations = 3000 ticks unless ITERATIONS says
# otherwise) without and with a
# recording, run back to back for each seed (the order alternating), so a slow minute of a
# shared machine falls on both. The rate is the world's own (`ticks_per_s` of
# `swarm-launch --json`, the hunt only, not the recording's finish). `swarm bench-record`
# measures the in-process hunt the same way.
#
#   scripts/bench_record_swarm.sh              # REPEAT=7 seeds 0..6
#   REPEAT=9 SKIP_BUILD=1 scripts/bench_record_swarm.sh
#   ITERATIONS=1000 scripts/bench_record_swarm.sh   # longer hunts (10 ticks per iteration)
#   LAUNCH_ARGS="--wait block" scripts/bench_record_swarm.sh   # extra swarm-launch options
# Prints one line per seed, then the medians and the median of the per-seed ratios; writes
# the same as JSON to target/bench-record-swarm.json.
set -euo pipefail
cd "$(dirname "$0")/.."
REPEAT=${REPEAT:-7}
ITERATIONS=${ITERATIONS:-300}
read -r -a launch_args <<< "${LAUNCH_ARGS:-}"
if [ "${SKIP_BUILD:-0}" != 1 ]; then
  cargo build --release --bins >&2
fi
BIN="$PWD/target/release"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '[world]\nmax_iterations = %d\n[capture]\nradius = 0.01\n' "$ITERATIONS" > "$work/cfg.toml"

rate() { python3 -c 'import json,sys; print(json.load(sys.stdin)["ticks_per_s"])'; }
run() { # run SEED ID [extra args]: prints ticks/s
  local seed=$1 id=$2; shift 2
  "$BIN/swarm-launch" --hunters 4 --seed "$seed" --config "$work/cfg.toml" \
    --swarm-id "$id" --json --quiet "${launch_args[@]}" "$@" | rate
}
plain=(); rec=()
for r in $(seq 0 $((REPEAT - 1))); do
  if [ $((r % 2)) = 0 ]; then
    p=$(run "$r" "brs-$$-$r-p")
    q=$(run "$r" "brs-$$-$r-r" --record "$work/run-$r.mcap")
  else
    q=$(run "$r" "brs-$$-$r-r" --record "$work/run-$r.mcap")
    p=$(run "$r" "brs-$$-$r-p")
  fi
  bytes=$(stat -c %s "$work/run-$r.mcap")
  rm -f "$work/run-$r.mcap"
  printf 'seed %d: %.0f ticks/s without, %.0f with --record (%d bytes)\n' "$r" "$p" "$q" "$bytes"
  plain+=("$p"); rec+=("$q")
done
python3 - "${plain[*]}" "${rec[*]}" "$(nproc)" "$(cut -d' ' -f1 /proc/loadavg)" "$ITERATIONS" <<'PY'
import json, statistics, sys
plain = [float(x) for x in sys.argv[1].split()]
rec = [float(x) for x in sys.argv[2].split()]
ratios = [r / p for p, r in zip(plain, rec)]
out = {
    "hunters": 4, "ticks_per_hunt": int(sys.argv[5]) * 10, "runs": len(plain),
    "cpus": int(sys.argv[3]), "load_at_end": float(sys.argv[4]),
    "without_ticks_per_s_median": statistics.median(plain),
    "with_record_ticks_per_s_median": statistics.median(rec),
    "ratio_median": statistics.median(ratios),
    "ratios": ratios,
}
print(f"median: {out['without_ticks_per_s_median']:.0f} ticks/s without, "
      f"{out['with_record_ticks_per_s_median']:.0f} with --record; "
      f"ratio (median of per-seed ratios) {out['ratio_median']:.3f}")
with open("target/bench-record-swarm.json", "w") as f:
    json.dump(out, f, indent=1)
PY
