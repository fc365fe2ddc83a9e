"""``VecHunt``: many hunts stepped at once in Rust, numpy arrays in and out.

``VecHunt(n_envs, seed=0, threads=1, **config_keys)`` holds ``n_envs`` hunts of one config
(the keywords of ``hunt_v0.parallel_env``). ``step(actions)`` takes velocities of shape
``(n_envs, n_agents, 2)`` and returns ``(obs, rewards, terminated, truncated)`` of shapes
``(n_envs, n_agents, obs_dim)``, ``(n_envs,)`` (the team reward), ``(n_envs,)``, ``(n_envs,)``;
there is no Python loop over envs, and with ``threads > 1`` the envs are split over threads
with the GIL released. The calling thread steps envs itself and never waits for a share no
other thread has started, so on free cores two threads pay from a few envs up (4-hunter hunts:
about 1.2× one thread at 4 envs, 1.5-1.8× at 8 to 64), and on a busy host they cost about what
one thread does; between steps a step thread spins briefly, only while the host has no other
work, then sleeps (BENCHMARKS.md, "VecHunt's threads at 16 envs"). The results are the same
for every thread count. Env i's first episode is ``hunt_v0`` reset with ``seed + i`` (or with
``seeds[i]`` after ``reset(seeds=...)``); an env whose hunt ends is reset at once (episode e
of env i: its first seed + e·n_envs), so the step that ends an episode returns the next
episode's first observation.
"""

import json

import numpy as np
from gymnasium import spaces

from . import _core
from ._config import config_path, episode_seed, overrides


class VecHunt:
    """``n_envs`` hunts stepped together (see the module doc)."""

    def __init__(self, n_envs, seed=0, threads=1, config=None, reward_progress=1.0,
                 reward_capture=10.0, reward_contact=0.05, **config_keys):
        self._core = _core.VecHuntCore(overrides(config_keys), int(n_envs),
                                       config=config_path(config), seed=episode_seed(seed),
                                       threads=int(threads),
                                       reward_progress=float(reward_progress),
                                       reward_capture=float(reward_capture),
                                       reward_contact=float(reward_contact))
        self.n_envs = self._core.n_envs
        self.n_agents = self._core.n_agents
        self.obs_dim = self._core.obs_dim
        probe = _core.HuntCore(overrides(config_keys), config=config_path(config), seed=0)
        low, high = probe.obs_bounds()
        self.max_speed = probe.max_speed
        self.single_observation_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self.single_action_space = spaces.Box(low=-self.max_speed, high=self.max_speed,
                                              shape=(2,), dtype=np.float32)
        self._seed = episode_seed(seed)

    def reset(self, seed=None, seeds=None):
        """Restart every env: env i from ``seed + i``, or from ``seeds[i]`` when a sequence of
        ``n_envs`` seeds is given (repeats allowed: common random numbers); the observations."""
        if seeds is not None:
            seeds = [episode_seed(s) for s in seeds]
            return self._core.reset_each(np.asarray(seeds, dtype=np.uint64))
        if seed is not None:
            self._seed = episode_seed(seed)
        return self._core.reset(self._seed)

    def step(self, actions):
        """One tick of every env; ``(obs, rewards, terminated, truncated)``."""
        return self._core.step(np.ascontiguousarray(actions, dtype=np.float32))

    def hfc_actions(self):
        """Every env's HFC velocities now, ``(n_envs, n_agents, 2)`` (advances the brains)."""
        return self._core.hfc_actions()

    def summaries(self):
        """Each env's current hunt so far, as ``swarm sim --json`` reports it."""
        return json.loads(self._core.summaries_json())
