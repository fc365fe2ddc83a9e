#!/usr/bin/env bash
# Online-training throughput: `swarm-launch --train` with 4 hunters, unpaced, on a hunt that
# never captures (4000 iterations = 40000 ticks), REPEAT runs per learner setting; prints each
# run's joint transitions/s and updates/s from the trainer's status and the median of the runs.
#
#   scripts/bench_trainer.sh            # REPEAT=3, both settings
#   SKIP_BUILD=1 REPEAT=1 scripts/bench_trainer.sh
#
# Settings: "default" is [train.learner] as shipped (batch 1024, learning_starts 25600, one
# update per 100 joint transitions, actor 64-64, critic 64-64); "compute-bound" updates after
# every joint transition from 1024 on, so updates/s is what one trainer thread can do while the
# swarm runs beside it (joints it cannot take in time are dropped as incomplete and counted).
set -euo pipefail
cd "$(dirname "$0")/.."
REPEAT="${REPEAT:-3}"
[ -n "${SKIP_BUILD:-}" ] || cargo build --release
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT

cat >"$OUT/default.toml" <<'EOF'
[world]
max_iterations = 4000
[capture]
radius = 0.01
EOF
cat >"$OUT/compute-bound.toml" <<'EOF'
[world]
max_iterations = 4000
[capture]
radius = 0.01
[train.learner]
learning_starts = 1024
update_every = 1
EOF

for setting in default compute-bound; do
  for r in $(seq 1 "$REPEAT"); do
    target/release/swarm-launch --swarm-id "bench-trainer-$$-$setting-$r" \
      --config "$OUT/$setting.toml" --train --train-dir "$OUT/$setting-$r" \
      --json --quiet >"$OUT/$setting-$r.json"
  done
  python3 - "$OUT" "$setting" "$REPEAT" <<'EOF'
import json, statistics, sys
out, setting, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
rows = []
for r in range(1, n + 1):
    v = json.load(open(f"{out}/{setting}-{r}.json"))
    t = v["trainer"]
    rows.append((t["joints_per_s"], t["updates_per_s_learning"], t["updates_this_run"],
                 t["join"]["dropped_incomplete"], v["ticks_per_s"], t["lost_parts"]))
    print(f"{setting} run {r}: {t['joints_per_s']:.0f} joints/s, "
          f"{t['updates_per_s_learning']:.2f} updates/s (after learning_starts), "
          f"{t['updates_this_run']} updates, {t['join']['dropped_incomplete']} ticks dropped, "
          f"{t['lost_parts']} transitions lost in transit, "
          f"swarm {v['ticks_per_s']:.0f} ticks/s")
med = lambda k: statistics.median(x[k] for x in rows)
print(f"{setting} median: {med(0):.0f} joints/s, {med(1):.2f} updates/s, "
      f"{med(3):.0f} dropped, {med(5):.0f} lost, swarm {med(4):.0f} ticks/s")
EOF
done
