"""The hunt as a PettingZoo ``ParallelEnv``: each hunter is an agent (``hunter_0`` …).

Observation of a hunter (float32 ``Box``, ``6 + 5·(N−1) + rays`` values, physical units) —
what a robot process receives: ``[x, y, vx, vy, fitness, clock]`` (its pose in metres, its own
last velocity in m/s, its sensed fitness φ = −distance to the target + sensor noise, and
``tick_in_iteration / ticks_per_iteration``), then ``[x, y, vx, vy, fitness]`` of every other
hunter in slot order (their published states), then ``rays`` range readings (metres of free
space from the body's surface along ray k at angle 2πk/rays, clipped to ``ray_range``; the
config's ``train.observation.rays`` / ``ray_range``, 16 and 3 m by default). The target's
position is in no observation.

Action: a velocity ``Box(-max_speed, max_speed, (2,))`` in m/s; the world clamps its length to
``world.max_speed`` and stops the move at the first contact, as in ``swarm sim``.

Team reward (every hunter gets the same, per tick): ``reward_progress`` × the decrease of the
hunters' mean distance to the target over the tick (against the target's position during the
tick, so the target's own moves are not scored) + ``reward_capture`` on the tick of capture −
``reward_contact`` × the moves that stopped at a contact. Defaults 1, 10, 0.05.

Episodes: terminated on capture (≥ ``capture.min_hunters`` hunters within ``capture.radius``
of the target, the target inside their hull), truncated after ``world.max_iterations``
iterations of ``world.ticks_per_iteration`` ticks. ``reset(seed=s)`` runs the hunt of seed s
(``swarm sim --seed s``), bit for bit the same each time; ``reset()`` continues with s+1, s+2, ….

``env.hfc_actions()`` gives the velocities the configured HFC strategy and planner would
command now (stepping with them reproduces ``swarm sim``'s ``trajectory_hash``).
"""

import functools
import json
import secrets
import warnings

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _core
from ._config import config_path, episode_seed, overrides

ROLES = ("leader", "follower", "antagonist", "none")


def parallel_env(**kwargs):
    """The hunt as a PettingZoo ``ParallelEnv`` (see the module doc for its keywords)."""
    return HuntEnv(**kwargs)


def env(**kwargs):
    """The AEC form of the hunt (PettingZoo's parallel-to-AEC wrapper)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(HuntEnv(**kwargs))


raw_env = env


class HuntEnv(ParallelEnv):
    """hfc-swarm's hunt, one agent per hunter (see the module doc)."""

    metadata = {"name": "hfc_hunt_v0", "render_modes": ["rgb_array", "ansi"],
                "is_parallelizable": True, "render_fps": 10}

    def __init__(self, render_mode=None, config=None, reward_progress=1.0,
                 reward_capture=10.0, reward_contact=0.05, render_width=400, **config_keys):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} "
                             f"or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.render_width = int(render_width)
        self._core = _core.HuntCore(overrides(config_keys), config=config_path(config), seed=0,
                                    reward_progress=float(reward_progress),
                                    reward_capture=float(reward_capture),
                                    reward_contact=float(reward_contact))
        n = self._core.n_agents
        self.config = json.loads(self._core.config_json())
        self.max_speed = self._core.max_speed
        self.possible_agents = [f"hunter_{i}" for i in range(n)]
        self.agents = []
        low, high = self._core.obs_bounds()
        obs_space = spaces.Box(low=low, high=high, dtype=np.float32)
        act_space = spaces.Box(low=-self.max_speed, high=self.max_speed, shape=(2,),
                               dtype=np.float32)
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        self._seed = None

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
        infos = {a: {} for a in self.agents}
        return {a: obs[i] for i, a in enumerate(self.agents)}, infos

    def step(self, actions):
        # The five dicts are built in Rust (`HuntCore.step_dicts`): most of a single env's
        # step was spent building them here.
        observations, rewards, terminations, truncations, infos, over = \
            self._core.step_dicts(actions, self.agents)
        if over and self.agents:
            summary = self.summary()
            for info in infos.values():
                info["summary"] = summary
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def render(self):
        if self.render_mode is None:
            warnings.warn("render() without a render_mode: pass render_mode='rgb_array' or "
                          "'ansi' to parallel_env")
            return None
        if self.render_mode == "rgb_array":
            return self._core.render_rgb(self.render_width)
        return self._core.render_ansi(80)

    def close(self):
        pass

    def state(self):
        """Every hunter's observation, concatenated (a centralized critic's input)."""
        return self._core.observe().reshape(-1)

    def hfc_actions(self):
        """The velocities the configured HFC strategy + planner command now, per agent.

        Advances the HFC brains' memory by one tick: call once per tick."""
        vel, _, _ = self._core.hfc_commands()
        return {a: vel[i] for i, a in enumerate(self.possible_agents)}

    def hfc_decisions(self):
        """Like ``hfc_actions``, with each hunter's desired position Dp and role."""
        vel, dp, roles = self._core.hfc_commands()
        return {a: {"velocity": vel[i], "dp": dp[i], "role": ROLES[roles[i]]}
                for i, a in enumerate(self.possible_agents)}

    def summary(self):
        """The hunt so far, as ``swarm sim --json`` reports it (``trajectory_hash`` …)."""
        return json.loads(self._core.summary_json())

    def target(self):
        """The target's true position (evaluation only; no hunter observes it)."""
        return np.array(self._core.target(), dtype=np.float32)
