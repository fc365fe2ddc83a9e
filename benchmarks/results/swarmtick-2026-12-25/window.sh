#!/bin/bash
# window.sh CMD... : wait until no other quiet window runs and no process niced 1..18 (other than ksmd/khugepaged) is alive, then run CMD in quiet.sh
while true; do
  busy=$(ps -eo ni=,comm= | awk '$1>0 && $1<19 && $2!="ksmd" && $2!="khugepaged"' | wc -l)
  if [ "$busy" = 0 ] && ! pgrep -f /tmp/ntable/quiet.sh >/dev/null; then break; fi
  sleep 5
done
echo "window start $(date +%T) load $(cut -d' ' -f1 /proc/loadavg)"
/tmp/ntable/quiet.sh "$@"
echo "window end $(date +%T) load $(cut -d' ' -f1 /proc/loadavg)"
