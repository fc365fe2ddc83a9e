#!/bin/bash
# One quiet window: main's and this branch's `swarm bench bridge`, alternating, 3 each.
# $1: window name; $2: the branch binaries' directory; the rest: the branch's variants.
w=$1; new=$2; shift 2
out=/tmp/split2-res
for i in 1 2 3; do
  if [ $((i % 2)) = 1 ]; then order="base new"; else order="new base"; fi
  for who in $order; do
    echo "$w-$who$i start $(date +%T) $(cat /proc/loadavg)" >> $out/$w-times.txt
    if [ $who = base ]; then
      /tmp/split2-base/swarm bench bridge --runs 3 --seed 0 --json --variant default > $out/$w-base$i.json 2> $out/$w-base$i.err
    else
      $new/swarm bench bridge --runs 3 --seed 0 --json "$@" > $out/$w-new$i.json 2> $out/$w-new$i.err
    fi
    echo "$w-$who$i end $(date +%T) rc=$?" >> $out/$w-times.txt
  done
done
