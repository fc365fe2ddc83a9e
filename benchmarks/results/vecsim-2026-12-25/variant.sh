#!/bin/bash
V=${V:?the test binary built with CHUNKS_PER_THREAD = 1}
N=${N:?the test binary of this branch}
echo "variant window load $(cut -d' ' -f1-3 /proc/loadavg) $(date +%T)"
for r in 1 2; do
for e in 16 64; do
  for b in chunks1 chunks8; do
    if [ $b = chunks1 ]; then X=$V; else X=$N; fi
    echo "== $b envs $e"
    HFC_VEC_ENVS=$e $X env_steps --ignored --nocapture 2>&1 | grep -E '^      [12]'
  done
done
done
