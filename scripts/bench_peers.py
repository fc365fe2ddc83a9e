#!/usr/bin/env python3
"""Environment steps per second of the peers, measured like `swarm bench sim`, and of hfc-swarm
from Python (the `hfc_swarm` package of ./python) in the same run.

MPE2 (PettingZoo) `simple_tag_v3` and VMAS `simple_tag`, sized like the hfc-swarm benchmark
environment: 4 chasers (adversaries), 1 prey, 4 obstacles, continuous actions, random actions
(drawn before the clock starts, for every env alike: drawing them per step costs a single env
about as much as its step), fixed episodes of --episode-steps steps (MPE `max_cycles`, VMAS `max_steps`), reset counted in
the time. One env step = every agent acts once (for MPE's AEC API: one full cycle of
agent steps). Every number is the median of --repeats runs.

Installs the peers in a local virtualenv (default target/bench-peers-venv, gitignored), then
re-runs itself inside it. A peer that cannot be installed or imported is listed as skipped
with the reason; the script still exits 0. VMAS needs PyTorch: the wheel on the package
index is the CUDA build (~3 GB with its nvidia wheels) but runs on the CPU here; its thread
count is set per measurement (torch.set_num_threads).

hfc_swarm (default on, --no-hfc to skip): `hunt_v0.parallel_env()` (one env, the PettingZoo
parallel API, random velocity actions, the default hunt: 4 hunters, episodes end on capture or
at world.max_iterations, reset counted) and `VecHunt` at each of --hfc-envs (1 and 2 threads,
one step = every env steps once), installed into the same venv with `pip install ./python`
(maturin from the venv, cargo's target dir = the workspace's target/, release).

Prints one JSON object: {"peers": [{"name", "envs", "threads", "env_steps_per_s", "runs",
"steps", "version"} | {"name", "envs", "threads", "skipped"}], "episode_steps": ...}.

Usage: python3 scripts/bench_peers.py [--venv DIR] [--no-install] [--repeats 3] [--no-hfc]
       [--hfc-steps 30000] [--hfc-vec-steps 200000] [--hfc-envs 1,256] [--only mpe,vmas,hfc]
       [--mpe-steps 3000] [--vmas-steps 100] [--vmas-envs 1,16,256] [--episode-steps 100]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

MPE_PIN = ["mpe2==1.1.1", "pettingzoo==1.27.0"]
HFC_BUILD_PIN = ["maturin==1.16.0"]
REPO = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
VMAS_PIN = ["vmas==1.5.2"]

CHASERS, PREY, OBSTACLES = 4, 1, 4


def log(msg):
    print(f"bench_peers: {msg}", file=sys.stderr, flush=True)


def install_hfc(py):
    """pip install ./python into the venv (maturin from the venv, the workspace's target dir)."""
    r = subprocess.run([py, "-m", "pip", "install", "--quiet", *HFC_BUILD_PIN],
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        log(f"cannot install maturin (hfc_swarm will be skipped): {r.stderr.strip()[-300:]}")
        return
    env = dict(os.environ, CARGO_TARGET_DIR=os.path.join(REPO, "target"))
    env["PATH"] = os.path.dirname(py) + os.pathsep + env.get("PATH", "")
    start = time.perf_counter()
    r = subprocess.run([py, "-m", "pip", "install", "--quiet", "--no-build-isolation",
                        "--force-reinstall", "--no-deps", os.path.join(REPO, "python")],
                       env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        log(f"cannot install hfc_swarm (it will be skipped): {r.stderr.strip()[-600:]}")
    else:
        log(f"pip install ./python: {time.perf_counter() - start:.1f} s")


def ensure_venv(venv, install, hfc=True):
    """Create the venv and install the peers (each optional). Returns its python, or None."""
    py = os.path.join(venv, "bin", "python")
    if not os.path.exists(py):
        if not install:
            return None
        log(f"creating {venv}")
        r = subprocess.run([sys.executable, "-m", "venv", venv])
        if r.returncode != 0:
            return None
    if install:
        for name, pins in (("mpe2", MPE_PIN), ("vmas", VMAS_PIN)):
            r = subprocess.run(
                [py, "-m", "pip", "install", "--quiet", *pins],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            if r.returncode != 0:
                log(f"cannot install {name} (it will be skipped): {r.stderr.strip()[-300:]}")
        if hfc:
            install_hfc(py)
    return py


def action_pool(rng, agents, shapes, low, high, size=1000):
    """`size` random joint actions (float32, uniform in [low, high)), drawn before the clock
    starts: the timed loops measure the env's step, not the drawing of actions (which costs a
    single env about as much as its step), and every env gets the same treatment."""
    import numpy as np

    return [{a: (rng.random(shapes[a], dtype=np.float32) * (high - low) + low).astype(np.float32)
             for a in agents} for _ in range(size)]


def timed_runs(repeats, run_once):
    rates = []
    for _ in range(repeats):
        steps, secs = run_once()
        rates.append(steps / secs)
    return rates


def bench_mpe(args):
    """MPE2 simple_tag_v3, parallel_env and AEC env, one env, one thread (pure Python)."""
    rows = []
    try:
        import numpy as np
        import mpe2
        from mpe2 import simple_tag_v3
    except Exception as e:  # noqa: BLE001 - any import failure means: skip
        for api in ("parallel", "aec"):
            rows.append({"name": f"mpe2 simple_tag_v3 ({api})", "envs": 1, "threads": 1,
                         "skipped": f"import failed: {e}"})
        return rows
    version = getattr(mpe2, "__version__", "1.1.1")
    kw = dict(num_good=PREY, num_adversaries=CHASERS, num_obstacles=OBSTACLES,
              max_cycles=args.episode_steps, continuous_actions=True)
    rng = np.random.default_rng(0)

    def parallel_once():
        env = simple_tag_v3.parallel_env(**kw)
        env.reset(seed=0)
        shapes = {a: env.action_space(a).shape for a in env.possible_agents}
        pool = action_pool(rng, env.possible_agents, shapes, 0.0, 1.0)
        start = time.perf_counter()
        for k in range(args.mpe_steps):
            if not env.agents:
                env.reset()
            env.step(pool[k % len(pool)])
        return args.mpe_steps, time.perf_counter() - start

    def aec_once():
        env = simple_tag_v3.env(**kw)
        env.reset(seed=0)
        n_agents = len(env.possible_agents)
        shapes = {a: env.action_space(a).shape for a in env.possible_agents}
        pool = action_pool(rng, env.possible_agents, shapes, 0.0, 1.0)
        agent_steps = 0
        start = time.perf_counter()
        while agent_steps < args.mpe_steps * n_agents:
            if not env.agents:
                env.reset()
            a = env.agent_selection
            _, _, term, trunc, _ = env.last()
            act = None if (term or trunc) else pool[agent_steps % len(pool)][a]
            env.step(act)
            agent_steps += 1
        return agent_steps / n_agents, time.perf_counter() - start

    for api, once in (("parallel", parallel_once), ("aec", aec_once)):
        try:
            rates = timed_runs(args.repeats, once)
            rows.append({"name": f"mpe2 simple_tag_v3 ({api})", "envs": 1, "threads": 1,
                         "env_steps_per_s": statistics.median(rates), "runs": rates,
                         "steps": args.mpe_steps, "version": version})
            log(f"mpe2 {api}: {statistics.median(rates):.0f} env steps/s")
        except Exception as e:  # noqa: BLE001
            rows.append({"name": f"mpe2 simple_tag_v3 ({api})", "envs": 1, "threads": 1,
                         "skipped": f"failed: {e}"})
    return rows


def bench_vmas(args):
    """VMAS simple_tag on the CPU, vectorized over --vmas-envs, 1 and 2 torch threads."""
    rows = []
    envs_list = [int(x) for x in args.vmas_envs.split(",") if x.strip()]
    try:
        import torch
        import vmas
    except Exception as e:  # noqa: BLE001
        for envs in envs_list:
            rows.append({"name": "vmas simple_tag", "envs": envs, "threads": 2,
                         "skipped": f"import failed: {e}"})
        return rows
    version = getattr(vmas, "__version__", "1.5.2")
    for threads in (1, 2):
        torch.set_num_threads(threads)
        for envs in envs_list:
            def once():
                env = vmas.make_env(scenario="simple_tag", num_envs=envs, device="cpu",
                                    continuous_actions=True, max_steps=args.episode_steps,
                                    seed=0, num_good_agents=PREY, num_adversaries=CHASERS,
                                    num_landmarks=OBSTACLES)
                env.reset()
                gen = torch.Generator().manual_seed(0)
                pool = [[torch.rand((envs, 2), generator=gen) * 2 - 1 for _ in env.agents]
                        for _ in range(min(args.vmas_steps, 100))]
                start = time.perf_counter()
                for k in range(args.vmas_steps):
                    _, _, dones, _ = env.step(pool[k % len(pool)])
                    if bool(dones.all()):
                        env.reset()
                return args.vmas_steps * envs, time.perf_counter() - start
            try:
                rates = timed_runs(args.repeats, once)
                rows.append({"name": "vmas simple_tag", "envs": envs, "threads": threads,
                             "env_steps_per_s": statistics.median(rates), "runs": rates,
                             "steps": args.vmas_steps * envs, "version": version,
                             "torch": torch.__version__})
                log(f"vmas envs {envs} threads {threads}: "
                    f"{statistics.median(rates):.0f} env steps/s")
            except Exception as e:  # noqa: BLE001
                rows.append({"name": "vmas simple_tag", "envs": envs, "threads": threads,
                             "skipped": f"failed: {e}"})
    return rows


def bench_hfc(args):
    """hfc_swarm from Python: hunt_v0 (PettingZoo parallel API, one env) and VecHunt."""
    rows = []
    envs_list = [int(x) for x in args.hfc_envs.split(",") if x.strip()]
    try:
        import numpy as np
        import hfc_swarm
    except Exception as e:  # noqa: BLE001
        rows.append({"name": "hfc_swarm hunt_v0 (parallel)", "envs": 1, "threads": 1,
                     "skipped": f"import failed: {e}"})
        return rows
    rng = np.random.default_rng(0)

    def parallel_once():
        env = hfc_swarm.hunt_v0.parallel_env()
        env.reset(seed=0)
        agents = env.possible_agents
        pool = action_pool(rng, agents, {a: (2,) for a in agents}, -4.0, 4.0)
        start = time.perf_counter()
        for k in range(args.hfc_steps):
            if not env.agents:
                env.reset()
            env.step(pool[k % len(pool)])
        return args.hfc_steps, time.perf_counter() - start

    try:
        rates = timed_runs(args.repeats, parallel_once)
        rows.append({"name": "hfc_swarm hunt_v0 (parallel)", "envs": 1, "threads": 1,
                     "env_steps_per_s": statistics.median(rates), "runs": rates,
                     "steps": args.hfc_steps, "version": "0.1.0"})
        log(f"hfc_swarm hunt_v0 parallel: {statistics.median(rates):.0f} env steps/s")
    except Exception as e:  # noqa: BLE001
        rows.append({"name": "hfc_swarm hunt_v0 (parallel)", "envs": 1, "threads": 1,
                     "skipped": f"failed: {e}"})
    for threads in (1, 2):
        for envs in envs_list:
            steps = max(args.hfc_vec_steps // envs, 20)

            def once():
                vec = hfc_swarm.VecHunt(envs, seed=0, threads=threads)
                vec.reset()
                acts = rng.random((steps, envs, vec.n_agents, 2), dtype=np.float32) * 8 - 4
                start = time.perf_counter()
                for k in range(steps):
                    vec.step(acts[k])
                return steps * envs, time.perf_counter() - start
            try:
                rates = timed_runs(args.repeats, once)
                rows.append({"name": "hfc_swarm VecHunt", "envs": envs, "threads": threads,
                             "env_steps_per_s": statistics.median(rates), "runs": rates,
                             "steps": steps * envs, "version": "0.1.0"})
                log(f"hfc_swarm VecHunt envs {envs} threads {threads}: "
                    f"{statistics.median(rates):.0f} env steps/s")
            except Exception as e:  # noqa: BLE001
                rows.append({"name": "hfc_swarm VecHunt", "envs": envs, "threads": threads,
                             "skipped": f"failed: {e}"})
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    p.add_argument("--venv", default=os.path.join(here, "..", "target", "bench-peers-venv"))
    p.add_argument("--no-install", action="store_true", help="use the venv as it is")
    p.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--mpe-steps", type=int, default=3000)
    p.add_argument("--vmas-steps", type=int, default=100)
    p.add_argument("--vmas-envs", default="1,16,256")
    p.add_argument("--episode-steps", type=int, default=100)
    p.add_argument("--no-hfc", action="store_true", help="skip hfc_swarm")
    p.add_argument("--hfc-steps", type=int, default=30000)
    p.add_argument("--hfc-vec-steps", type=int, default=200000,
                   help="env steps per VecHunt run (divided over its envs)")
    p.add_argument("--hfc-envs", default="1,256")
    p.add_argument("--only", default="", help="comma list of mpe,vmas,hfc (default all)")
    args = p.parse_args()

    if not args.inside:
        py = ensure_venv(os.path.abspath(args.venv), not args.no_install, not args.no_hfc)
        if py is None:
            print(json.dumps({"peers": [
                {"name": n, "envs": 1, "threads": 1, "skipped": "no virtualenv"}
                for n in ("mpe2 simple_tag_v3 (parallel)", "vmas simple_tag")]}))
            return 0
        forwarded = [a for a in sys.argv[1:]]
        return subprocess.run([py, os.path.abspath(__file__), "--inside", *forwarded]).returncode

    only = set(x for x in args.only.split(",") if x) or {"mpe", "vmas", "hfc"}
    if args.no_hfc:
        only.discard("hfc")
    peers = []
    if "mpe" in only:
        peers += bench_mpe(args)
    if "vmas" in only:
        peers += bench_vmas(args)
    if "hfc" in only:
        peers += bench_hfc(args)
    print(json.dumps({"peers": peers, "episode_steps": args.episode_steps,
                      "chasers": CHASERS, "prey": PREY, "obstacles": OBSTACLES,
                      "python": sys.version.split()[0]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
