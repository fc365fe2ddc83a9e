#!/bin/bash
# one window: base and new alternating at 16, 32, 64 envs
W=$1
B=${B:?the test binary of main}
N=${N:?the test binary of this branch}
echo "window $W load $(cut -d' ' -f1-3 /proc/loadavg) $(date +%T)"
for e in 16 32 64; do
  for b in base new; do
    if [ $b = base ]; then X=$B; else X=$N; fi
    echo "== $b envs $e load $(cut -d' ' -f1 /proc/loadavg)"
    HFC_VEC_ENVS=$e $X env_steps --ignored --nocapture 2>&1 | grep -A3 '^envs'
  done
done
