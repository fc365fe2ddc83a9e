#!/bin/bash
# flap.sh BIN N ITER: during a swarm run, the share of 5 ms samples in which the clock's host_idle word is 1
B=$1; N=${2:-4}; I=${3:-30000}
$B bench swarm --hunters $N --iterations $I --swarm-repeats 1 --sim-repeats 1 --json > /tmp/swarmtick/flap.json &
BP=$!
for i in $(seq 1 600); do [ $(pgrep -f swarm-robot | wc -l) -ge $N ] && break; sleep 0.05; done
python3 - <<'PY'
import time,glob,struct
t0=time.time(); first=None; samples=[]
while time.time()-t0 < 4:
    fs=[f for f in glob.glob('/dev/shm/hfc_*.clock')]
    v=None
    for f in fs:
        try:
            b=open(f,'rb').read(32); w=struct.unpack('8I',b)
            if w[0]==0x6866636b: v=w[6]
        except Exception: pass
    if v is not None:
        if first is None: first=time.time()-t0
        samples.append(v)
    time.sleep(0.005)
if samples:
    print(f'first clock seen at {first:.2f} s; samples {len(samples)}; idle share {sum(samples)/len(samples):.3f}; first 40: {"".join(map(str,samples[:40]))}')
PY
wait $BP
python3 -c "import json;d=json.load(open('/tmp/swarmtick/flap.json'))['results'][0];print(round(d['swarm_ticks_per_s']),d['swarm_tick_round_trip'])"
