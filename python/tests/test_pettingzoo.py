"""PettingZoo's own checks on both environments: the parallel API test and the seed test."""

import warnings

import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import hfc_swarm
from conftest import PLAN_KW


def test_hunt_parallel_api():
    parallel_api_test(hfc_swarm.hunt_v0.parallel_env(), num_cycles=1000)


def test_hunt_parallel_seed():
    parallel_seed_test(lambda: hfc_swarm.hunt_v0.parallel_env(), num_cycles=500)


def test_plan_parallel_api():
    parallel_api_test(hfc_swarm.plan_v0.parallel_env(**PLAN_KW), num_cycles=1000)


def test_plan_parallel_seed():
    parallel_seed_test(lambda: hfc_swarm.plan_v0.parallel_env(**PLAN_KW), num_cycles=500)


@pytest.mark.parametrize("mode", ["rgb_array", "ansi"])
def test_hunt_renders(mode):
    env = hfc_swarm.hunt_v0.parallel_env(render_mode=mode, render_width=200)
    env.reset(seed=1)
    out = env.render()
    if mode == "rgb_array":
        assert out.dtype.name == "uint8" and out.ndim == 3 and out.shape[1:] == (200, 3)
        # Hunters (blue) and the target (red) are drawn.
        assert ((out[..., 2] > 200) & (out[..., 0] < 60)).any()
        assert ((out[..., 0] > 200) & (out[..., 1] < 60)).any()
    else:
        assert "T" in out and "0" in out and out.startswith("iteration 1")


def test_aec_form_passes_the_api_test():
    from pettingzoo.test import api_test

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(hfc_swarm.hunt_v0.env(), num_cycles=200)
