#!/usr/bin/env bash
# Soak test (not run in CI): 64 hunters for DURATION seconds (default 600) with a random robot
# SIGKILLed every second (its pid read from ps; the swarm's ports are counted every 30 s).
# Reports the world's worst tick stall, deadline misses, the RSS of every
# process at the start and at the end (in all, the growth of each process alive at both
# readings, and a restarted robot's against the robots at the start), and the swarm's shared-memory file count over time.
# The world grows with the team (100 m² per hunter, as `swarm bench swarm`), and the kills
# start once every robot has answered a tick (at N = 256 the start takes about a minute).
#
#   scripts/soak.sh [DURATION_S] [HUNTERS]      (RATE=HZ paces the ticks; default unpaced)
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=${1:-600}
HUNTERS=${2:-64}
cargo build --release --quiet --bins
BIN=target/release
ID="soak-$$"
CFG=$(mktemp -d)
trap 'rm -rf "$CFG"' EXIT
# A hunt that does not end early: a capture radius nobody reaches, enough iterations.
printf '[capture]\nradius = 0.001\n[world]\nmax_iterations = 100000\narea_per_hunter = 100.0\n' > "$CFG/soak.toml"

rss_table() { # one JSON object: pid -> [kind, id, VmRSS kB] for every process of the swarm
  "$BIN/swarm-ctl" --swarm-id "$ID" status --json | python3 -c '
import json, sys
out = {}
for p in json.load(sys.stdin)["processes"]:
    if not p["pid"]:
        continue
    try:
        kb = next(int(l.split()[1]) for l in open("/proc/%d/status" % p["pid"]) if l.startswith("VmRSS"))
    except (OSError, StopIteration):
        continue
    out[p["pid"]] = [p["kind"], p["id"], kb]
print(json.dumps(out))'
}
# iceoryx2's default config names its files by hash, not by swarm: the swarm's share is read
# from its own topics (ports attached: nodes and publishers summed over the topics), and the
# machine's /dev/shm file count is printed beside it (other programs add to that one).
shm_count() {
  "$BIN/swarm-ctl" --swarm-id "$ID" list --json 2>/dev/null | python3 -c '
import json,sys
t=json.load(sys.stdin)["topics"]
print(sum(x["nodes"] + x["publishers"] for x in t))' 2>/dev/null || echo 0
}
dev_shm() { ls /dev/shm | wc -l; }
DEV0=$(dev_shm)

PACE=()
[[ -n "${RATE:-}" ]] && PACE=(--rate "$RATE")
"$BIN/swarm-launch" --swarm-id "$ID" --hunters "$HUNTERS" --seed 1 --config "$CFG/soak.toml" "${PACE[@]}" --json --quiet > "$CFG/result.json" &
LAUNCH=$!
# Up: every robot has a process and has answered a tick.
up() {
  "$BIN/swarm-ctl" --swarm-id "$ID" status --json 2>/dev/null | python3 -c "
import json,sys
ps=[p for p in json.load(sys.stdin)['processes'] if p['kind']=='robot']
sys.exit(0 if len(ps)==$HUNTERS and all(p['pid'] and p['last_tick'] and p['last_tick']>0 for p in ps) else 1)" 2>/dev/null
}
STARTED=$SECONDS
until up; do
  (( SECONDS - STARTED < 900 )) || { echo "soak: the swarm did not come up in 900 s" >&2; exit 1; }
  sleep 2
done
echo "up after $((SECONDS - STARTED)) s" >&2
sleep 5
rss_table > "$CFG/rss0.json"; SHM0=$(shm_count)
echo "start: rss $(python3 -c 'import json,sys; print(sum(v[2] for v in json.load(open(sys.argv[1])).values()))' "$CFG/rss0.json") kB, swarm ports ${SHM0}" >&2
KILLS=0; SHM_MAX=$SHM0; LAST_COUNT=$SECONDS
victim_pid() { # the pid of robot $1 of this swarm, if it runs
  ps -eo pid=,args= | awk -v id="$ID" -v v="$1" \
    '$2 == "swarm-robot" && index($0, "--swarm-id " id " ") && $NF == v { print $1; exit }'
}
END=$((SECONDS + DURATION))
while (( SECONDS < END )); do
  victim=$((RANDOM % HUNTERS))
  # The victim's pid from ps (its command line names the swarm and the slot): asking the
  # launcher or listing the topics every second costs the swarm a core at N = 256.
  pid=$(victim_pid "$victim")
  if [[ -n "$pid" ]]; then kill -9 "$pid" 2>/dev/null && KILLS=$((KILLS + 1)); fi
  if (( SECONDS - LAST_COUNT >= 30 )); then
    LAST_COUNT=$SECONDS
    c=$(shm_count); (( c > SHM_MAX )) && SHM_MAX=$c
  fi
  sleep 1
done
rss_table > "$CFG/rss1.json"; SHM1=$(shm_count); DEV1=$(dev_shm)
"$BIN/swarm-ctl" --swarm-id "$ID" stop > /dev/null
wait "$LAUNCH" || true
LEFT=$(shm_count); DEV2=$(dev_shm)
python3 - "$CFG/result.json" <<PY
import json, sys
r = json.load(open(sys.argv[1]))
rss0 = json.load(open("$CFG/rss0.json")); rss1 = json.load(open("$CFG/rss1.json"))
def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else None
# A process alive at both readings (same pid) shows a leak as its own growth; a restarted
# robot is a fresh process, compared with the robots at the start.
same = {pid: (rss0[pid], rss1[pid]) for pid in rss0 if pid in rss1}
def growth(kind):
    xs = [(b[2] - a[2]) / a[2] for a, b in same.values() if a[0] == kind and a[2]]
    return None if not xs else {"processes": len(xs), "median_pct": round(100 * median(xs), 2),
                                "max_pct": round(100 * max(xs), 2)}
robots0 = [v[2] for v in rss0.values() if v[0] == "robot"]
fresh = [v[2] for pid, v in rss1.items() if v[0] == "robot" and pid not in rss0]
print(json.dumps({
  "duration_s": $DURATION, "hunters": $HUNTERS, "rate_hz": "${RATE:-unpaced}", "kills": $KILLS,
  "every_kill_restarted": sum(r["restarts"]) >= $KILLS and not r["given_up"],
  "deadline_ms": 50, "tick_p99_within_deadline": r["tick_latency_us"]["p99"] <= 50_000,
  "ticks": r["ticks"], "ticks_per_s": r["ticks_per_s"],
  "worst_tick_us": r["tick_latency_us"]["max"], "tick_p99_us": r["tick_latency_us"]["p99"],
  "deadline_misses": r["deadline_misses"], "restarts": sum(r["restarts"]),
  "given_up": r["given_up"], "dropped_stale": r["dropped_stale"],
  "rss_start_kb": sum(v[2] for v in rss0.values()), "rss_end_kb": sum(v[2] for v in rss1.values()),
  "rss_growth_same_process": {k: growth(k) for k in sorted({v[0] for v in rss0.values()})},
  "robot_rss_median_kb_start": median(robots0), "restarted_robot_rss_median_kb_end": median(fresh),
  "restarted_robots_at_end": len(fresh),
  "swarm_ports_start": $SHM0, "swarm_ports_max": $SHM_MAX, "swarm_ports_end_running": $SHM1,
  "swarm_ports_after_stop": $LEFT,
  "dev_shm_files_before": $DEV0, "dev_shm_files_end_running": $DEV1, "dev_shm_files_after_stop": $DEV2,
  "recovery_ms_median": sorted(r["recovery_ms"])[len(r["recovery_ms"])//2] if r["recovery_ms"] else None,
}, indent=1))
PY
