#!/usr/bin/env python3
"""Train hunters on hfc_swarm's hunt with evolution strategies, in plain numpy.

One small policy network is shared by every hunter (parameter sharing): it maps a hunter's
observation (its fitness, the other hunters' relative positions and fitness differences, its
range rays) to a velocity. It is trained with OpenAI-style evolution strategies (Salimans et
al. 2017): each generation perturbs the weights in ±σ·ε pairs, plays every perturbation on the
same hunts (common random numbers) in one ``VecHunt`` stepped in Rust, and moves the weights
along the rank-weighted perturbations. The score is the env's team reward (progress toward the
target + capture bonus − contacts) summed over the first ``--ticks`` ticks of each hunt.

Before and after training it prints, on held-out hunts: the mean team return, the capture
rate within the horizon, and for reference the same numbers for a random policy and for HFC
(the configured strategy + planner, ``VecHunt.hfc_actions()``).

    pip install ./python
    python examples/python/train_hunt.py --generations 60
"""

import argparse
import time

import numpy as np

import hfc_swarm


def features(obs, n_agents, width, max_speed, ray_range):
    """Per-hunter inputs from raw observations (..., obs_dim): relative, scaled to ~[-1, 1]."""
    own_xy, own_phi = obs[..., 0:2], obs[..., 4:5]
    parts = [obs[..., 2:4] / max_speed, own_phi / width, obs[..., 5:6]]
    for j in range(n_agents - 1):
        peer = obs[..., 6 + 5 * j: 11 + 5 * j]
        parts += [(peer[..., 0:2] - own_xy) / width,             # where the peer is
                  (peer[..., 4:5] - own_phi) * (4.0 / width),    # how much closer it is
                  peer[..., 2:4] / max_speed]
    parts.append(obs[..., 6 + 5 * (n_agents - 1):] / ray_range)   # range rays
    return np.concatenate(parts, axis=-1)


class Policy:
    """A 2-layer tanh network, weights as one flat vector (what ES perturbs)."""

    def __init__(self, n_in, hidden):
        self.shapes = [(n_in, hidden), (hidden,), (hidden, 2), (2,)]
        self.size = sum(int(np.prod(s)) for s in self.shapes)

    def unflatten(self, theta):
        out, k = [], 0
        for s in self.shapes:
            n = int(np.prod(s))
            out.append(theta[..., k:k + n].reshape(theta.shape[:-1] + s))
            k += n
        return out

    def act(self, thetas, x, max_speed):
        """thetas (P, size), x (P, B, n_in) → velocities (P, B, 2)."""
        w1, b1, w2, b2 = self.unflatten(thetas)
        h = np.tanh(np.einsum("pbi,pih->pbh", x, w1) + b1[:, None, :])
        return np.tanh(np.einsum("pbh,pho->pbo", h, w2) + b2[:, None, :]) * max_speed


def rollout(vec, seeds, act_fn, ticks):
    """Team return and capture of each env over its first episode's first `ticks` ticks."""
    obs = vec.reset(seeds=seeds)
    ret = np.zeros(vec.n_envs)
    alive = np.ones(vec.n_envs, dtype=bool)
    captured = np.zeros(vec.n_envs, dtype=bool)
    for _ in range(ticks):
        obs, rew, term, trunc = vec.step(act_fn(obs))
        ret += rew * alive
        captured |= term & alive
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return ret, captured


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--generations", type=int, default=60)
    p.add_argument("--pairs", type=int, default=16, help="antithetic perturbation pairs")
    p.add_argument("--hunts", type=int, default=8, help="hunts per perturbation per generation")
    p.add_argument("--ticks", type=int, default=300, help="horizon per hunt (ticks)")
    p.add_argument("--sigma", type=float, default=0.1)
    p.add_argument("--lr", type=float, default=0.05)
    p.add_argument("--hidden", type=int, default=16)
    p.add_argument("--eval-hunts", type=int, default=128)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    probe = hfc_swarm.hunt_v0.parallel_env()
    cfg = probe.config
    n, width = len(probe.possible_agents), cfg["world"]["width"]
    ms, rr = cfg["world"]["max_speed"], cfg["train"]["observation"]["ray_range"]
    feat = lambda o: features(o, n, width, ms, rr)  # noqa: E731
    n_in = feat(np.zeros((1, probe.observation_space("hunter_0").shape[0]), np.float32)).shape[-1]
    policy = Policy(n_in, args.hidden)
    rng = np.random.default_rng(args.seed)
    theta = rng.normal(0, 0.1, policy.size)

    pop = 2 * args.pairs
    train_vec = hfc_swarm.VecHunt(pop * args.hunts, threads=args.threads)
    eval_vec = hfc_swarm.VecHunt(args.eval_hunts, threads=args.threads)
    eval_seeds = [10_000_000 + i for i in range(args.eval_hunts)]  # never trained on

    def policy_fn(thetas, per):
        def act(obs):  # obs (P·per, n, d) → (P·per, n, 2)
            x = feat(obs).reshape(len(thetas), per * n, -1)
            return policy.act(thetas, x, ms).reshape(len(thetas) * per, n, 2).astype(np.float32)
        return act

    def evaluate(name, act_fn):
        ret, cap = rollout(eval_vec, eval_seeds, act_fn, args.ticks)
        print(f"{name:>14}: mean team return {ret.mean():7.3f} ± {ret.std() / np.sqrt(len(ret)):.3f}"
              f"   capture rate {cap.mean():.3f}   ({args.eval_hunts} held-out hunts, "
              f"{args.ticks} ticks)", flush=True)
        return ret.mean(), cap.mean()

    evaluate("random", lambda o: rng.uniform(-ms, ms, o.shape[:2] + (2,)).astype(np.float32))
    evaluate("HFC", lambda o: eval_vec.hfc_actions())
    before = evaluate("policy before", policy_fn(theta[None], args.eval_hunts))

    start = time.perf_counter()
    steps = 0
    for g in range(args.generations):
        eps = rng.normal(0, 1, (args.pairs, policy.size))
        thetas = theta + args.sigma * np.concatenate([eps, -eps])
        seeds = list(rng.integers(0, 2**62, args.hunts)) * pop    # same hunts for all
        ret, _ = rollout(train_vec, seeds, policy_fn(thetas, args.hunts), args.ticks)
        steps += pop * args.hunts * args.ticks
        score = ret.reshape(pop, args.hunts).mean(axis=1)
        ranks = np.argsort(np.argsort(score)) / (pop - 1) - 0.5       # centred ranks
        grad = (ranks[:args.pairs] - ranks[args.pairs:]) @ eps / (args.pairs * args.sigma)
        theta += args.lr * grad
        if g % 10 == 0 or g == args.generations - 1:
            print(f"generation {g:3d}: population mean return {score.mean():7.3f}, "
                  f"best {score.max():7.3f}  ({time.perf_counter() - start:.0f} s)", flush=True)
    secs = time.perf_counter() - start
    print(f"trained {args.generations} generations, {steps} env steps (≤), in {secs:.0f} s")
    after = evaluate("policy after", policy_fn(theta[None], args.eval_hunts))
    print(f"mean team return {before[0]:.3f} → {after[0]:.3f}, capture rate {before[1]:.3f} → "
          f"{after[1]:.3f}")


if __name__ == "__main__":
    main()
