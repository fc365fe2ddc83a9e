"""The MADDPG planning task of ``swarm train`` as a PettingZoo ``ParallelEnv``.

Each robot (``robot_0`` …) drives from its pose to its own desired position Dp within one HFC
iteration (``world.ticks_per_iteration`` ticks) without touching obstacles, walls or other
robots. Start situations come from the trainer's scenario pool: the iteration starts of
``train.hunts`` real hunts with the configured strategy, each robot's Dp replaced with
probability ``train.random_dp_fraction`` by a random reachable point. The pool is built once
per process for each config and ``pool_seed``; ``reset(seed=k)`` plays draw k of it (the
trainer's ``ScenarioPool::episode_rng(pool_seed, k)``).

Observation: layout v1 of ``crates/core/src/maddpg/task.rs`` (``OBS_LAYOUT_VERSION``): Dp's
direction and clipped distance (3), own velocity / max_speed (2), ``rays`` range readings /
ray_range, and ``[present, dx, dy, vx, vy]`` of the nearest ``neighbours`` robots, all in
[−1, 1]. Action: the actor's output in [−1, 1]², turned into a velocity as ``swarm train``
does (× max_speed, no overshoot of Dp, contact-free slide; with
``train_observation_safety_filter=True`` also clear of the other robots one tick ahead at
their observed velocities). Reward per robot: the
task's (``train.reward``: progress toward Dp − contact penalty − time penalty + arrival
bonus). Episodes are truncated when the iteration's ticks are used up, never terminated.

``env.policy_actions(observations)`` runs the configured policy (default: the shipped one in
``policies/planner-lateral.safetensors``) on the observations. The policy must have been
trained on this observation and action mode; the safety filter and the command bounds
(``max_turn``, ``turn_back``, ``lateral_radius``) are the env's own settings (default off, as
in ``swarm train``'s default config). The shipped policy uses the safety filter and a lateral
bound of 1 m: pass ``train_observation_safety_filter=True,
train_observation_lateral_radius=1.0`` and the env moves the robots exactly as that policy's
planner does in ``swarm eval planner`` and in a hunt.
"""

import functools
import json
import secrets

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _core
from ._config import config_path, episode_seed, overrides


def parallel_env(**kwargs):
    """The planning task as a PettingZoo ``ParallelEnv`` (see the module doc)."""
    return PlanEnv(**kwargs)


def env(**kwargs):
    """The AEC form of the planning task."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(PlanEnv(**kwargs))


raw_env = env


class PlanEnv(ParallelEnv):
    """The planning task, one agent per robot (see the module doc)."""

    metadata = {"name": "hfc_plan_v0", "render_modes": ["ansi"], "is_parallelizable": True}

    def __init__(self, render_mode=None, config=None, pool_seed=0, **config_keys):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} "
                             f"or None, got {render_mode!r}")
        self.render_mode = render_mode
        self._core = _core.PlanCore(overrides(config_keys), config=config_path(config),
                                    pool_seed=episode_seed(pool_seed), seed=0)
        n = self._core.n_agents
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents = []
        d = self._core.obs_dim
        obs_space = spaces.Box(low=-1.0, high=1.0, shape=(d,), dtype=np.float32)
        act_space = spaces.Box(low=-1.0, high=1.0, shape=(2,), dtype=np.float32)
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        self.pool_size = self._core.pool_size
        self._seed = None
        self._zeros = np.zeros((n, 2), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self.observation_spaces[agent]

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self.action_spaces[agent]

    def reset(self, seed=None, options=None):
        if seed is None:
            seed = secrets.randbits(63) if self._seed is None else (self._seed + 1) % 2**64
        self._seed = episode_seed(seed)
        self._core.reset(self._seed)
        self.agents = list(self.possible_agents)
        obs = self._core.observe()
        return {a: obs[i] for i, a in enumerate(self.agents)}, {a: {} for a in self.agents}

    def step(self, actions):
        act = self._zeros.copy()
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                act[i] = actions[a]
        obs, rewards, over = self._core.step(act)
        agents = self.agents
        observations = {a: obs[i] for i, a in enumerate(agents)}
        rew = {a: float(rewards[i]) for i, a in enumerate(agents)}
        terminations = {a: False for a in agents}
        truncations = {a: over for a in agents}
        if over:
            ep = self.episode()
            infos = {a: {"arrived_at": ep["arrived_at"][i], "contacts": ep["contacts"][i]}
                     for i, a in enumerate(agents)}
            self.agents = []
        else:
            infos = {a: {} for a in agents}
        return observations, rew, terminations, truncations, infos

    def policy_actions(self, observations):
        """The configured (default: shipped) MADDPG actor's actions for ``observations``."""
        obs = np.stack([np.asarray(observations[a], dtype=np.float32)
                        for a in self.possible_agents])
        act = self._core.policy_actions(obs)
        return {a: act[i] for i, a in enumerate(self.possible_agents)}

    def episode(self):
        """The episode so far: tick, arrived_at, contacts, returns, poses, dps."""
        return json.loads(self._core.episode_json())

    def render(self):
        if self.render_mode != "ansi":
            return None
        ep = self.episode()
        lines = [f"tick {ep['tick']}"]
        for i, (p, dp) in enumerate(zip(ep["poses"], ep["dps"])):
            d = float(np.hypot(p[0] - dp[0], p[1] - dp[1]))
            lines.append(f"robot_{i} at ({p[0]:.2f}, {p[1]:.2f}) Dp ({dp[0]:.2f}, {dp[1]:.2f}) "
                         f"{d:.2f} m to go, arrived {ep['arrived_at'][i]}")
        return "\n".join(lines)

    def close(self):
        pass
