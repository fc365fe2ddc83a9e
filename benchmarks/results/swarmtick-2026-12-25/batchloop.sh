#!/bin/bash
# apply SCHED_BATCH once to every new swarm-robot process until killed
declare -A done
while true; do for p in $(pgrep -f swarm-robot); do [ -n "${done[$p]}" ] && continue; chrt -a -b -p 0 $p >/dev/null 2>&1; done[$p]=1; done; sleep 0.2; done
