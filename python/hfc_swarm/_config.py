"""Keyword arguments → the JSON overrides the Rust side applies to the hunt's config.

Every config key of the hunt (``swarm config --print-default`` lists them) is a keyword
argument: flat with underscores (``world_max_speed=3.0``), dotted through ``**{"world.max_speed":
3.0}``, or a whole table as a dict (``world={"max_speed": 3.0}``). The Rust side resolves the
names, checks types and ranges with hfc-core's own validation and raises ``ValueError`` naming
the key and its allowed range. ``config=`` is a TOML file applied first.
"""

import json
import math
import os


def overrides(config_keys):
    """The keyword arguments as the JSON object the Rust side reads (order kept)."""
    def plain(v, key):
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"invalid config: `{key}` = {v}: must be a finite number")
        if isinstance(v, os.PathLike):
            return os.fspath(v)
        if isinstance(v, dict):
            return {k: plain(x, f"{key}.{k}") for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x, key) for x in v]
        if hasattr(v, "item") and callable(v.item):  # numpy scalars
            return plain(v.item(), key)
        return v

    values = {k: plain(v, k) for k, v in config_keys.items()}
    try:
        return json.dumps(values, allow_nan=False)
    except TypeError as e:
        raise ValueError(f"config keyword arguments must be numbers, strings, lists or dicts: {e}")


def config_path(config):
    """`config=` as a path string (or None)."""
    if config is None:
        return None
    return os.fspath(config)


def episode_seed(seed):
    """Check a reset seed: an int in [0, 2**64)."""
    if isinstance(seed, bool) or not isinstance(seed, int) and not hasattr(seed, "__index__"):
        raise ValueError(f"seed must be an int in [0, 2**64), got {seed!r}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise ValueError(f"seed must be an int in [0, 2**64), got {seed}")
    return seed
