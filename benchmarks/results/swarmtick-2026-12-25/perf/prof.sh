#!/bin/bash
# prof.sh BIN N ITER OUT : profile one swarm bench run system-wide for 4 s
BIN=$1; N=$2; I=$3; OUT=$4
$BIN bench swarm --hunters $N --iterations $I --swarm-repeats 1 --sim-repeats 1 --json > $OUT.json 2>$OUT.err &
BP=$!
# wait for the world process
for i in $(seq 1 600); do pgrep -f swarm-world >/dev/null && break; sleep 0.1; done
# let the robots start
for i in $(seq 1 600); do [ $(pgrep -f swarm-robot | wc -l) -ge $N ] && break; sleep 0.1; done
sleep 2
perf record -a -e cpu-clock -F 1999 -g -o $OUT.data -- sleep 4 2>$OUT.perf.err
wait $BP
echo "rc $?"
