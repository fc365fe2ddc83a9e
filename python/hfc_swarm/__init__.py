"""hfc_swarm: hfc-swarm's robot hunt from Python, stepped in Rust (the hfc-core crate).

- ``hfc_swarm.hunt_v0.parallel_env(**kw)``: the hunt as a PettingZoo ``ParallelEnv``, one agent
  per hunter (observation, action and team reward documented in ``hunt_v0``).
- ``hfc_swarm.plan_v0.parallel_env(**kw)``: the MADDPG planning task of ``swarm train``
  (observation layout v1, its reward), with the shipped policy callable.
- ``hfc_swarm.VecHunt(n_envs, **kw)``: many hunts stepped at once in Rust, numpy in and out.
- ``hfc_swarm.run_hunt(seed, **kw)``: one whole ``swarm sim`` hunt, its summary.

Every config key is a keyword argument (``world_max_speed=3.0``) or comes from ``config=FILE``;
an invalid one raises ``ValueError`` naming the key and its allowed range.
"""

import json

from . import _core
from ._config import config_path, overrides
from .vector import VecHunt
from . import hunt_v0, plan_v0

ROLES = ("leader", "follower", "antagonist", "none")
OBS_LAYOUT_VERSION = _core.OBS_LAYOUT_VERSION


def run_hunt(seed=0, config=None, **config_keys):
    """One whole hunt as ``swarm sim --seed SEED --json`` runs it; its summary as a dict."""
    return json.loads(_core.run_hunt(overrides(config_keys), config_path(config), int(seed)))


def default_config():
    """The default configuration as a nested dict (every key a keyword argument may name)."""
    return json.loads(_core.default_config_json())


__all__ = ["hunt_v0", "plan_v0", "VecHunt", "run_hunt", "default_config", "ROLES",
           "OBS_LAYOUT_VERSION"]
