#!/bin/bash
# ctx.sh BIN N ITER OUT [batch] : run one swarm bench; sample robots' ctx switches; optionally chrt -b robots
BIN=$1; N=$2; I=$3; OUT=$4; MODE=$5
$BIN bench swarm --hunters $N --iterations $I --swarm-repeats 1 --sim-repeats 1 --json > $OUT.json 2>$OUT.err &
BP=$!
for i in $(seq 1 600); do pgrep -f swarm-world >/dev/null && break; sleep 0.1; done
for i in $(seq 1 600); do [ $(pgrep -f swarm-robot | wc -l) -ge $N ] && break; sleep 0.1; done
sleep 2
snap() { for p in $(pgrep -f swarm-robot) $(pgrep -f swarm-world); do echo "$p $(grep -h ctxt /proc/$p/status 2>/dev/null | awk '{print $2}' | tr '\n' ' ')"; done; }
if [ "$MODE" = batch ]; then for p in $(pgrep -f swarm-robot); do chrt -b -p 0 $p; done; fi
snap > $OUT.ctx0; date +%s.%N > $OUT.t0
sleep 3
snap > $OUT.ctx1; date +%s.%N > $OUT.t1
wait $BP
python3 - $OUT <<'PY'
import sys,json
o=sys.argv[1]
a={l.split()[0]:list(map(int,l.split()[1:])) for l in open(o+'.ctx0') if len(l.split())==3}
b={l.split()[0]:list(map(int,l.split()[1:])) for l in open(o+'.ctx1') if len(l.split())==3}
dt=float(open(o+'.t1').read())-float(open(o+'.t0').read())
d=json.load(open(o+'.json'))['results'][0]
tps=d['swarm_ticks_per_s']; ticks=tps*dt
vol=sum(b[p][0]-a[p][0] for p in a if p in b); inv=sum(b[p][1]-a[p][1] for p in a if p in b)
print(f"{o}: {tps:.0f} ticks/s sim {d['sim_ticks_per_s']:.0f} slowdown {d['slowdown']:.2f} same {d['same_trajectory']} p50 {d['swarm_tick_round_trip']['p50_us']:.0f}; per tick: voluntary {vol/ticks:.1f} involuntary {inv/ticks:.1f} (procs {len(a)})")
PY
