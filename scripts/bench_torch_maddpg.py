#!/usr/bin/env python3
"""One full MADDPG update in PyTorch, sized like the Rust benchmark, for a side-by-side number.

Mirrors `hfc_swarm::maddpg::bench_update`: N agents (default 4) observing OBS values each
(default 24), 2-D tanh actions, actors 64-64, centralized critics 128-128 on all observations
and actions, batch 1024, Adam lr 1e-2 (weight decay 0), global gradient-norm clip 0.5 per
network, gamma 0.95, tau 0.01, actor regulariser 1e-3 on the pre-tanh action. One update =
for every agent: critic step on y = r + gamma (1 - done) Q'(x', mu'(o')), actor step on
-Q(x, a_1..mu_i(o_i)..a_N), then soft updates of all targets (Lowe et al. 2017, Algorithm 1).

Prints one JSON object with the median milliseconds per update. CPU only. The PyTorch wheel
from the package index is the CUDA build (~3 GB with its nvidia wheels) but runs on the CPU
here. When torch is not installed the script says so and exits 0; with --install it first
creates the virtual environment target/torch-venv (beside the Cargo target directory, never
the system's Python), installs torch there from the package index (the default wheel, about
3 GB with its CUDA libraries) and runs itself with that environment's Python.

Usage: python3 scripts/bench_torch_maddpg.py [--install] [--threads 1] [--iters 15]
       [--minibatch per_agent|shared]
"""

import argparse
import json
import os
import subprocess
import sys
import time

VENV = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target", "torch-venv")


def install_and_reexec() -> int:
    """Creates VENV with torch in it (once) and runs this script again with its Python."""
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.run([sys.executable, "-m", "venv", VENV], check=True)
    have = subprocess.run([py, "-c", "import torch"], capture_output=True).returncode == 0
    if not have:
        subprocess.run([py, "-m", "pip", "install", "--progress-bar", "off", "torch"], check=True)
    args = [a for a in sys.argv[1:] if a != "--install"]
    return subprocess.run([py, os.path.abspath(__file__), *args]).returncode


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agents", type=int, default=4)
    p.add_argument("--obs", type=int, default=24)
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--actor-hidden", type=int, nargs="+", default=[64, 64])
    p.add_argument("--critic-hidden", type=int, nargs="+", default=[128, 128])
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads (0 = torch default)")
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--iters", type=int, default=15)
    p.add_argument("--minibatch", choices=["per_agent", "shared"], default="per_agent")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--install", action="store_true",
                   help="install torch into target/torch-venv first and run with it")
    args = p.parse_args()
    if args.install and os.path.realpath(sys.prefix) != os.path.realpath(VENV):
        return install_and_reexec()

    try:
        import torch
        from torch import nn
    except ImportError:
        print("torch not installed, skipping")
        return 0

    if args.threads > 0:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    n, d, bs = args.agents, args.obs, args.batch
    act_dim, gamma, tau, clip, reg, lr = 2, 0.95, 0.01, 0.5, 1e-3, 1e-2

    def mlp(sizes):
        layers = []
        for k in range(len(sizes) - 1):
            lin = nn.Linear(sizes[k], sizes[k + 1])
            nn.init.xavier_uniform_(lin.weight)
            nn.init.zeros_(lin.bias)
            layers.append(lin)
            if k + 2 < len(sizes):
                layers.append(nn.ReLU())
        return nn.Sequential(*layers)

    def copy(net):
        import copy as cp

        t = cp.deepcopy(net)
        for q in t.parameters():
            q.requires_grad_(False)
        return t

    critic_in = n * d + n * act_dim
    actors = [mlp([d, *args.actor_hidden, act_dim]) for _ in range(n)]
    critics = [mlp([critic_in, *args.critic_hidden, 1]) for _ in range(n)]
    t_actors = [copy(a) for a in actors]
    t_critics = [copy(c) for c in critics]
    a_opts = [torch.optim.Adam(a.parameters(), lr=lr) for a in actors]
    c_opts = [torch.optim.Adam(c.parameters(), lr=lr) for c in critics]

    rows = 4 * bs
    g = torch.Generator().manual_seed(args.seed + 1)
    buf_x = torch.rand(rows, n * d, generator=g) * 2 - 1
    buf_a = torch.rand(rows, n * act_dim, generator=g) * 2 - 1
    buf_r = torch.rand(rows, n, generator=g) * 2 - 1
    buf_xn = torch.rand(rows, n * d, generator=g) * 2 - 1
    buf_done = (torch.arange(rows) % 25 == 24).float().unsqueeze(1).expand(rows, n).contiguous()

    def sample():
        idx = torch.randint(0, rows, (bs,), generator=g)
        return buf_x[idx], buf_a[idx], buf_r[idx], buf_xn[idx], buf_done[idx]

    def update():
        shared = sample() if args.minibatch == "shared" else None
        shared_next = None
        for i in range(n):
            x, a, r, xn, done = shared if shared is not None else sample()
            with torch.no_grad():
                if shared_next is None or shared is None:
                    next_a = torch.cat(
                        [torch.tanh(t_actors[j](xn[:, j * d:(j + 1) * d])) for j in range(n)], 1
                    )
                    if shared is not None:
                        shared_next = next_a
                else:
                    next_a = shared_next
                q_next = t_critics[i](torch.cat([xn, next_a], 1))
                # The (1 - done) mask: no bootstrap across an episode end.
                y = r[:, i:i + 1] + gamma * (1 - done[:, i:i + 1]) * q_next
            q = critics[i](torch.cat([x, a], 1))
            c_loss = ((q - y) ** 2).mean()
            c_opts[i].zero_grad(set_to_none=True)
            c_loss.backward()
            nn.utils.clip_grad_norm_(critics[i].parameters(), clip)
            c_opts[i].step()

            pre = actors[i](x[:, i * d:(i + 1) * d])
            a_mix = torch.cat([a[:, :i * act_dim], torch.tanh(pre), a[:, (i + 1) * act_dim:]], 1)
            for q_p in critics[i].parameters():
                q_p.requires_grad_(False)
            a_loss = -critics[i](torch.cat([x, a_mix], 1)).mean() + reg * (pre ** 2).mean()
            a_opts[i].zero_grad(set_to_none=True)
            a_loss.backward()
            for q_p in critics[i].parameters():
                q_p.requires_grad_(True)
            nn.utils.clip_grad_norm_(actors[i].parameters(), clip)
            a_opts[i].step()
        with torch.no_grad():
            for net, tgt in list(zip(actors, t_actors)) + list(zip(critics, t_critics)):
                for p_, t_ in zip(net.parameters(), tgt.parameters()):
                    t_.lerp_(p_, tau)

    for _ in range(args.warmup):
        update()
    samples, cpu = [], []
    for _ in range(args.iters):
        t0, c0 = time.perf_counter(), time.process_time()
        update()
        samples.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    samples.sort()
    cpu.sort()
    k = len(samples)
    median = samples[k // 2] if k % 2 else 0.5 * (samples[k // 2 - 1] + samples[k // 2])
    print(
        json.dumps(
            {
                "impl": "pytorch",
                "torch_version": torch.__version__,
                "cuda_build": torch.version.cuda is not None,
                "device": "cpu",
                "threads": torch.get_num_threads(),
                "agents": n,
                "obs_dim": d,
                "batch": bs,
                "actor_hidden": args.actor_hidden,
                "critic_hidden": args.critic_hidden,
                "minibatch": args.minibatch,
                "iters": args.iters,
                "median_ms": round(median, 3),
                "min_ms": round(samples[0], 3),
                "max_ms": round(samples[-1], 3),
                # CPU time of the whole process (every thread) per update, median.
                "median_process_cpu_ms": round(cpu[k // 2], 3),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
