#!/usr/bin/env python3
"""Environment steps per second of the peers, measured like `swarm bench sim`.

MPE2 (PettingZoo) `simple_tag_v3` and VMAS `simple_tag`, sized like the hfc-swarm benchmark
environment: 4 chasers (adversaries), 1 prey, 4 obstacles, continuous actions, random actions,
fixed episodes of --episode-steps steps (MPE `max_cycles`, VMAS `max_steps`), reset counted in
the time. One env step = every agent acts once (for MPE's AEC API: one full cycle of
agent steps). Every number is the median of --repeats runs.

Installs the peers in a local virtualenv (default target/bench-peers-venv, gitignored), then
re-runs itself inside it. A peer that cannot be installed or imported is listed as skipped
with the reason; the script still exits 0. VMAS needs PyTorch: the wheel on the package
index is the CUDA build (~3 GB with its nvidia wheels) but runs on the CPU here; its thread
count is set per measurement (torch.set_num_threads).

Prints one JSON object: {"peers": [{"name", "envs", "threads", "env_steps_per_s", "runs",
"steps", "version"} | {"name", "envs", "threads", "skipped"}], "episode_steps": ...}.

Usage: python3 scripts/bench_peers.py [--venv DIR] [--no-install] [--repeats 3]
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
VMAS_PIN = ["vmas==1.5.2"]

CHASERS, PREY, OBSTACLES = 4, 1, 4


def log(msg):
    print(f"bench_peers: {msg}", file=sys.stderr, flush=True)


def ensure_venv(venv, install):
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
    return py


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
        start = time.perf_counter()
        for _ in range(args.mpe_steps):
            if not env.agents:
                env.reset()
            actions = {a: rng.random(shapes[a], dtype=np.float32) for a in env.agents}
            env.step(actions)
        return args.mpe_steps, time.perf_counter() - start

    def aec_once():
        env = simple_tag_v3.env(**kw)
        env.reset(seed=0)
        n_agents = len(env.possible_agents)
        shapes = {a: env.action_space(a).shape for a in env.possible_agents}
        agent_steps = 0
        start = time.perf_counter()
        while agent_steps < args.mpe_steps * n_agents:
            if not env.agents:
                env.reset()
            a = env.agent_selection
            _, _, term, trunc, _ = env.last()
            act = None if (term or trunc) else rng.random(shapes[a], dtype=np.float32)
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
                start = time.perf_counter()
                for _ in range(args.vmas_steps):
                    actions = [torch.rand((envs, 2), generator=gen) * 2 - 1 for _ in env.agents]
                    _, _, dones, _ = env.step(actions)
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
    args = p.parse_args()

    if not args.inside:
        py = ensure_venv(os.path.abspath(args.venv), not args.no_install)
        if py is None:
            print(json.dumps({"peers": [
                {"name": n, "envs": 1, "threads": 1, "skipped": "no virtualenv"}
                for n in ("mpe2 simple_tag_v3 (parallel)", "vmas simple_tag")]}))
            return 0
        forwarded = [a for a in sys.argv[1:]]
        return subprocess.run([py, os.path.abspath(__file__), "--inside", *forwarded]).returncode

    peers = bench_mpe(args) + bench_vmas(args)
    print(json.dumps({"peers": peers, "episode_steps": args.episode_steps,
                      "chasers": CHASERS, "prey": PREY, "obstacles": OBSTACLES,
                      "python": sys.version.split()[0]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
