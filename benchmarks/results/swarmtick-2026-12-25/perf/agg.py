#!/usr/bin/env python3
"""agg.py DATA TICKS_PER_S [--comm REGEX] [--depth K] : aggregate a perf -a -g profile.
Prints samples by process kind, then for the chosen kind: self symbols and inclusive frames."""
import subprocess, sys, re, collections, argparse
ap = argparse.ArgumentParser()
ap.add_argument('data'); ap.add_argument('tps', type=float)
ap.add_argument('--comm', default=None); ap.add_argument('--top', type=int, default=40)
ap.add_argument('--secs', type=float, default=4.0); ap.add_argument('--hz', type=float, default=1999)
ap.add_argument('--incl', action='store_true')
a = ap.parse_args()
out = subprocess.run(['perf','script','-i',a.data,'-F','comm,tid,ip,sym'], capture_output=True, text=True).stdout
samples = []
cur = None
for line in out.split('\n'):
    if not line.strip():
        if cur: samples.append(cur); cur = None
        continue
    if not line.startswith((' ', '\t')):
        m = re.match(r'^(.*?)\s+(\d+)\s*$', line)
        cur = (m.group(1).strip(), int(m.group(2)), []) if m else (line.strip(), 0, [])
    else:
        parts = line.strip().split(None, 1)
        sym = parts[1] if len(parts) > 1 else parts[0]
        sym = re.sub(r'\+0x[0-9a-f]+$', '', sym)
        if cur: cur[2].append(sym)
if cur: samples.append(cur)
def kind(comm, tid):
    if comm.startswith('swarm-robot'): return 'robot'
    if comm.startswith('swarm-world'): return 'world'
    if comm.startswith('swarm-launch'): return 'launch'
    if comm == 'swapper': return 'idle'
    return comm
us = lambda n: n / a.hz / (a.secs * a.tps) * 1e6
kc = collections.Counter(); tids = collections.defaultdict(set)
for c, t, st in samples:
    k = kind(c, t); kc[k] += 1; tids[k].add(t)
print(f'total {len(samples)} samples; µs CPU per tick at {a.tps} ticks/s')
for k, n in kc.most_common(15):
    print(f'  {k:20s} {n:6d}  {us(n):9.1f} µs/tick  ({len(tids[k])} threads; {us(n)/max(1,len(tids[k])):.1f} each)')
# world threads
wt = collections.Counter((c, t) for c, t, st in samples if kind(c, t) in ('world',))
print('world threads:', wt.most_common(5))
if a.comm:
    sel = [s for s in samples if re.search(a.comm, s[0])]
    n = len(sel); print(f'\n== {a.comm}: {n} samples, {us(n):.1f} µs/tick')
    selfc = collections.Counter(st[0] if st else '?' for _, _, st in sel)
    print('-- self --')
    for s, k in selfc.most_common(a.top): print(f'  {100*k/n:5.1f}% {us(k):8.2f}  {s[:150]}')
    if a.incl:
        inc = collections.Counter()
        for _, _, st in sel:
            for s in set(st): inc[s] += 1
        print('-- inclusive --')
        for s, k in inc.most_common(a.top*2): print(f'  {100*k/n:5.1f}% {us(k):8.2f}  {s[:150]}')
