#!/usr/bin/env python3
"""table.py DIR : per binary, per N: swarm ticks/s of each invocation, median, slowdown median, p50 median"""
import json,glob,sys,statistics as st,collections,os
d=sys.argv[1]
res=collections.defaultdict(lambda: collections.defaultdict(list))
for f in sorted(glob.glob(d+'/*.json')):
    who=os.path.basename(f)[:-5].split('-',1)[1]
    try: j=json.load(open(f))
    except Exception as e: print('bad',f,e); continue
    for r in j['results']:
        res[who][r['hunters']].append((r['swarm_ticks_per_s'],r['slowdown'],r['swarm_tick_round_trip']['p50_us'],r['same_trajectory'],r['deadline_misses'],r['swarm_breakdown']['world_step_us'],r['sim_ticks_per_s'],os.path.basename(f)))
for who in res:
    for n in sorted(res[who]):
        v=res[who][n]
        print(f"{who:8s} N={n:3d} ticks/s {[round(x[0]) for x in v]} med {st.median([x[0] for x in v]):7.0f}  slowdown med {st.median([x[1] for x in v]):.2f} {[round(x[1],2) for x in v]}  p50 {st.median([x[2] for x in v]):.0f}  sim med {st.median([x[6] for x in v]):.0f} same {all(x[3] for x in v)} misses {sum(x[4] for x in v)}")
