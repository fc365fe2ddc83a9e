#!/usr/bin/env bash
# The figures of RELIABILITY.md (not run in CI): each fault injected into a real 4-hunter
# swarm (seed 0, 50 ticks/s) REPEAT times, one JSON line per run with the launcher's figures.
#
#   scripts/reliability.sh            # REPEAT=3
set -euo pipefail
cd "$(dirname "$0")/.."
REPEAT=${REPEAT:-3}
cargo build --release --quiet --bins
BIN=target/release
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
printf '[swarm]\nhealth_timeout_ms = 500\n' > "$TMP/health.toml"
printf '[swarm]\nmax_restarts = 3\nrestart_window_s = 20.0\nbackoff_initial_ms = 10\nbackoff_max_ms = 40\n' > "$TMP/storm.toml"
printf '[swarm]\ngrace_ms = 300\n' > "$TMP/grace.toml"

pick() { # keys of the launcher's JSON
  python3 -c '
import json, sys
v = json.loads(sys.stdin.read())
keys = sys.argv[1].split(",")
print(json.dumps({k: v.get(k) for k in keys}))' "$1"
}

run() { # name, env, extra args...
  local name=$1 envs=$2; shift 2
  for i in $(seq 1 "$REPEAT"); do
    local id="rel-$name-$$-$i"
    local out
    out=$(env $envs "$BIN/swarm-launch" --swarm-id "$id" --seed 0 --rate 50 --json --quiet "$@" 2>/dev/null || true)
    local left; left=$(ls /dev/shm | grep -c "^hfc\.$id\." || true)
    echo "{\"fault\": \"$name\", \"run\": $i, \"shm_left\": $left, \"result\": $(echo "$out" | pick captured,capture_iteration,trajectory_hash,restarts,world_restarts,given_up,recovery_ms,sequence_gaps,deadline_misses,drops,finished)}"
  done
}

run none ""
run robot-crash "HFC_FAULT_ROBOT=1:0:crash-after=40"
run robot-hang-health-timeout "HFC_FAULT_ROBOT=1:0:hang-after=15" --config "$TMP/health.toml"
run world-crash-mid-snapshot "HFC_FAULT_WORLD=0:crash-in-snapshot=6"
run restart-storm "HFC_FAULT_ROBOT=2:*:crash-after=0" --config "$TMP/storm.toml"
run nan-robot "HFC_FAULT_ROBOT=1:0:nan-after=20"

# Ctrl-C with a robot that ignores SIGTERM: time from SIGINT to the launcher's exit.
for i in $(seq 1 "$REPEAT"); do
  id="rel-sigterm-$$-$i"
  HFC_FAULT_ROBOT='1:*:ignore-sigterm' "$BIN/swarm-launch" --swarm-id "$id" --seed 0 --rate 50 \
    --json --quiet --config "$TMP/grace.toml" > /dev/null 2>&1 &
  pid=$!
  sleep 1.5
  t0=$(date +%s%N)
  kill -INT "$pid"
  code=0; wait "$pid" || code=$?
  t1=$(date +%s%N)
  left=$(ls /dev/shm | grep -c "^hfc\.$id\." || true)
  echo "{\"fault\": \"ctrl-c-ignore-sigterm\", \"run\": $i, \"exit\": $code, \"stop_ms\": $(( (t1 - t0) / 1000000 )), \"shm_left\": $left}"
done
