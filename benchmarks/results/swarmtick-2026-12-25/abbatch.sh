#!/bin/bash
OUT=$1; TAG=$2; shift 2
mkdir -p $OUT
/tmp/swarmtick/window.sh bash -c "
for who in $*; do
  B=/tmp/swarmtick-base/swarm
  echo \"\$who start \$(date +%T) load \$(cut -d' ' -f1 /proc/loadavg)\" >> $OUT/loads.txt
  if [ \$who = batch ]; then /tmp/swarmtick/batchloop.sh & BL=\$!; fi
  \$B bench swarm --hunters 4,16,64 --iterations 100 --json > $OUT/$TAG-\$who.json 2> $OUT/$TAG-\$who.err
  if [ \$who = batch ]; then kill \$BL; fi
  echo \"\$who end \$(date +%T) load \$(cut -d' ' -f1 /proc/loadavg)\" >> $OUT/loads.txt
done"
