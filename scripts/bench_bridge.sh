#!/usr/bin/env bash
# Tick round trip of a 4-hunter swarm split over two hosts (network namespaces joined by a veth
# pair, each process with private /dev/shm and /tmp, so everything between the hosts crosses
# swarm-bridge over Zenoh TCP) against the same hunt on one host over iceoryx2 alone.
#
# The round trip is the world's own measure (`tick_latency_us`: publish tick t -> every live
# robot's state for t in), from `swarm-launch --json`. Split: world + robots 0-1 on host A,
# robots 2-3 on host B. Needs root, iproute2 and util-linux; builds with --features bridge
# unless SKIP_BUILD=1.
#
#   scripts/bench_bridge.sh            # REPEAT=5 runs of each, seeds 0..REPEAT-1
#   REPEAT=9 SEED0=100 scripts/bench_bridge.sh
# Prints one line per run and the medians; writes target/bench-bridge.json.
set -euo pipefail
cd "$(dirname "$0")/.."
REPEAT=${REPEAT:-5}
SEED0=${SEED0:-0}
if [ "${SKIP_BUILD:-0}" != 1 ]; then
  cargo build --release --features bridge --bins >&2
fi
BIN="$PWD/target/release"
[ "$(id -u)" = 0 ] || { echo "bench_bridge: needs root (network namespaces)" >&2; exit 2; }
command -v ip >/dev/null || { echo "bench_bridge: needs iproute2 (ip)" >&2; exit 2; }

A=hfcbA$$; B=hfcbB$$; VA=vba$$; VB=vbb$$
cleanup() { ip netns del "$A" 2>/dev/null || true; ip netns del "$B" 2>/dev/null || true; }
trap cleanup EXIT
ip netns add "$A"; ip netns add "$B"
ip link add "$VA" netns "$A" type veth peer name "$VB" netns "$B"
ip -n "$A" addr add 10.231.1.1/30 dev "$VA"; ip -n "$B" addr add 10.231.1.2/30 dev "$VB"
for x in "$A:$VA" "$B:$VB"; do ip -n "${x%%:*}" link set lo up; ip -n "${x%%:*}" link set "${x##*:}" up; done

# on_host NS CMD...: CMD in NS with private tmpfs /dev/shm and /tmp (the repo stays visible).
on_host() {
  local ns=$1; shift
  ip netns exec "$ns" unshare --mount --propagation private sh -c '
    set -e; keep="$1"; shift
    mount -t tmpfs hfc-shm /dev/shm
    case "$keep" in /tmp/*) mkdir -p /dev/shm/.k && mount --bind "$keep" /dev/shm/.k ;; esac
    mount -t tmpfs hfc-tmp /tmp
    case "$keep" in /tmp/*) mkdir -p "$keep" && mount --move /dev/shm/.k "$keep" ;; esac
    exec "$@"' sh "$PWD" "$@"
}

p50() { python3 -c 'import json,sys; print(json.load(sys.stdin)["tick_latency_us"]["p50"])'; }
single=(); split=()
for r in $(seq 0 $((REPEAT - 1))); do
  seed=$((SEED0 + r))
  s=$("$BIN/swarm-launch" --hunters 4 --seed "$seed" --swarm-id "bb1-$$-$r" --json --quiet | p50)
  id="bb2-$$-$r"
  on_host "$B" "$BIN/swarm-launch" --role robots --hunters 4 --seed "$seed" --robot-ids 2-3 \
    --swarm-id "$id" --zenoh-connect tcp/10.231.1.1:7447 --quiet >/dev/null &
  rpid=$!
  b=$(on_host "$A" "$BIN/swarm-launch" --role world --hunters 4 --seed "$seed" --robot-ids 0-1 \
    --swarm-id "$id" --zenoh-listen tcp/10.231.1.1:7447 --json --quiet | p50)
  wait "$rpid"
  echo "run $r seed $seed: single-host p50 ${s} us, split over two hosts p50 ${b} us"
  single+=("$s"); split+=("$b")
done
python3 - "${single[*]}" "${split[*]}" <<'PY'
import json, statistics, sys
single = [float(x) for x in sys.argv[1].split()]
split = [float(x) for x in sys.argv[2].split()]
ms, mb = statistics.median(single), statistics.median(split)
out = {"runs": len(single), "single_host_p50_us": single, "split_p50_us": split,
       "median_single_host_us": ms, "median_split_us": mb, "ratio": mb / ms}
print(f"median of {len(single)} runs: single host {ms:.1f} us, split {mb:.1f} us, ratio {mb/ms:.1f}x")
json.dump(out, open("target/bench-bridge.json", "w"), indent=1)
PY
