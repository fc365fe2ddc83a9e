import sys, time
import numpy as np
import hfc_swarm
envs = int(sys.argv[1]); steps = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
rates = {1: [], 2: []}
for r in range(5):
    for t in (1, 2):
        v = hfc_swarm.VecHunt(envs, seed=0, threads=t)
        v.reset()
        rng = np.random.default_rng(0)
        acts = rng.uniform(-v.max_speed, v.max_speed, size=(steps, envs, v.n_agents, 2)).astype(np.float32)
        t0 = time.perf_counter()
        for s in range(steps):
            v.step(acts[s])
        rates[t].append(envs * steps / (time.perf_counter() - t0))
m = {t: float(np.median(x)) for t, x in rates.items()}
print(f"python VecHunt envs {envs}: 1 thread {m[1]:.0f}, 2 threads {m[2]:.0f} env steps/s, 2/1 {m[2]/m[1]:.2f}; runs {[round(x) for x in rates[2]]} / {[round(x) for x in rates[1]]}")
