#!/bin/bash
# ab.sh OUTDIR TAG ORDER... : one quiet window, one invocation of each binary named in ORDER (base|new|other paths via NAME=PATH)
OUT=$1; TAG=$2; shift 2
mkdir -p $OUT
declare -A BIN=([base]=/tmp/swarmtick-base/swarm [new]=/tmp/swarmtick-new/swarm)
/tmp/swarmtick/window.sh bash -c "
for who in $*; do
  case \$who in base) B=/tmp/swarmtick-base/swarm;; new) B=/tmp/swarmtick-new/swarm;; *) B=/tmp/swarmtick-\$who/swarm;; esac
  echo \"\$who start \$(date +%T) load \$(cut -d' ' -f1 /proc/loadavg)\" >> $OUT/loads.txt
  \$B bench swarm --hunters 4,16,64 --iterations 100 --json > $OUT/$TAG-\$who.json 2> $OUT/$TAG-\$who.err
  echo \"\$who end \$(date +%T) load \$(cut -d' ' -f1 /proc/loadavg) rc \$?\" >> $OUT/loads.txt
done"
