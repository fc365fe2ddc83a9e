"""The hunt env: config keywords and their errors, seeding, the swarm sim equivalence, the
vectorized env against single envs, the planning task and the shipped policy."""

import numpy as np
import pytest

import hfc_swarm
from conftest import PLAN_KW


def rollout(env, seed, steps, rng_seed=0):
    """Observations and rewards of `steps` random steps from reset(seed)."""
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    trace = [np.stack([obs[a] for a in env.possible_agents])]
    for _ in range(steps):
        if not env.agents:
            break
        act = {a: rng.uniform(-4, 4, 2).astype(np.float32) for a in env.agents}
        obs, rew, term, trunc, _ = env.step(act)
        trace.append(np.stack([obs[a] for a in env.possible_agents]))
        trace.append(np.array([rew[a] for a in env.possible_agents], dtype=np.float32))
    return trace


def same_bits(a, b):
    return len(a) == len(b) and all(
        x.shape == y.shape and x.tobytes() == y.tobytes() for x, y in zip(a, b))


# --- keyword arguments -------------------------------------------------------------------

def test_config_keys_are_keywords_in_every_spelling():
    a = hfc_swarm.hunt_v0.parallel_env(hunters=5, world_max_speed=3.0)
    b = hfc_swarm.hunt_v0.parallel_env(**{"hunters": 5, "world.max_speed": 3.0})
    c = hfc_swarm.hunt_v0.parallel_env(hunters=5, world={"max_speed": 3.0})
    for env in (a, b, c):
        assert len(env.possible_agents) == 5
        assert env.config["world"]["max_speed"] == 3.0
        assert env.action_space("hunter_0").high[0] == 3.0
    # Nested tables resolve too: train.observation.rays shapes the observation.
    env = hfc_swarm.hunt_v0.parallel_env(train_observation_rays=8)
    assert env.observation_space("hunter_0").shape == (6 + 5 * 3 + 8,)
    # Keys left out of the serialized config at their defaults are keywords too.
    for kw in ({"train_observation_lateral_radius": 0.5}, {"train_observation_max_turn": 30.0},
               {"train_observation_turn_back": True}, {"train_reward_path": 0.25},
               {"train_ship_lateral_radius": 1.0}, {"train_observation_action": "residual"}):
        (key, value), = kw.items()
        env = hfc_swarm.hunt_v0.parallel_env(**kw)
        node = env.config
        for part in ("train", "observation", "reward"):
            if key.startswith(part + "_"):
                node, key = node[part], key[len(part) + 1:]
        assert node[key] == value, kw


@pytest.mark.parametrize("kw, words", [
    ({"world_max_speed": -1.0}, ["world.max_speed", "allowed range"]),
    ({"hunters": 0}, ["hunters", "1..=1024"]),
    ({"hunters": 2000}, ["hunters", "1..=1024"]),
    ({"capture_radius": float("nan")}, ["capture_radius", "finite"]),
    ({"world_max_sped": 1.0}, ["world_max_sped", "unknown config key"]),
    ({"world": {"max_sped": 1.0}}, ["world.max_sped", "unknown"]),
    ({"strategy": "hfc-nonsense"}, ["strategy"]),
    ({"world_max_speed": "fast"}, ["world.max_speed"]),
    ({"world": 3}, ["world", "table"]),
    ({"reward_capture": -1.0}, ["reward_capture", "[0, 1000]"]),
])
def test_bad_keywords_raise_value_error_naming_the_key(kw, words):
    with pytest.raises(ValueError) as e:
        hfc_swarm.hunt_v0.parallel_env(**kw)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_bad_keywords_of_the_other_envs():
    with pytest.raises(ValueError, match="train.observation.rays"):
        hfc_swarm.plan_v0.parallel_env(train_observation_rays=0, **PLAN_KW)
    with pytest.raises(ValueError, match="n_envs"):
        hfc_swarm.VecHunt(0)
    with pytest.raises(ValueError, match="world.tick_dt"):
        hfc_swarm.VecHunt(2, world_tick_dt=0.0)
    with pytest.raises(ValueError, match="render_mode"):
        hfc_swarm.hunt_v0.parallel_env(render_mode="human")
    with pytest.raises(ValueError, match="seed"):
        hfc_swarm.hunt_v0.parallel_env().reset(seed=-1)


def test_config_file_then_keywords(tmp_path):
    f = tmp_path / "hunt.toml"
    f.write_text("hunters = 6\n[world]\nmax_speed = 2.5\n")
    env = hfc_swarm.hunt_v0.parallel_env(config=f, world_max_iterations=27)
    assert len(env.possible_agents) == 6
    assert env.config["world"]["max_speed"] == 2.5
    assert env.config["world"]["max_iterations"] == 27
    f.write_text("[world]\nmax_speeed = 2.5\n")
    with pytest.raises(ValueError, match="max_speeed"):
        hfc_swarm.hunt_v0.parallel_env(config=f)


# --- seeding and the world ----------------------------------------------------------------

def test_same_seed_same_episode_bit_for_bit():
    env = hfc_swarm.hunt_v0.parallel_env()
    a = rollout(env, seed=11, steps=300)
    b = rollout(env, seed=11, steps=300)
    other = hfc_swarm.hunt_v0.parallel_env()
    c = rollout(other, seed=11, steps=300)
    assert same_bits(a, b) and same_bits(a, c)
    d = rollout(env, seed=12, steps=300)
    assert not same_bits(a, d)


def test_unseeded_reset_continues_from_the_seed():
    env = hfc_swarm.hunt_v0.parallel_env()
    env.reset(seed=5)
    o2, _ = env.reset()
    o6, _ = env.reset(seed=6)
    assert all(o2[a].tobytes() == o6[a].tobytes() for a in env.possible_agents)


@pytest.mark.parametrize("seed, kw", [(3, {}), (8, {"planner": "straight", "hunters": 5}),
                                      (2, {"strategy": "hfc-ring", "planner": "apf"}),
                                      (1, {"hunters": 8, "target_count": 2})])
def test_hfc_actions_reproduce_swarm_sim(seed, kw):
    env = hfc_swarm.hunt_v0.parallel_env(**kw)
    env.reset(seed=seed)
    info = {}
    while env.agents:
        _, _, _, _, infos = env.step(env.hfc_actions())
        info = infos["hunter_0"]
    sim = hfc_swarm.run_hunt(seed, **kw)
    assert info["summary"]["trajectory_hash"] == sim["trajectory_hash"]
    assert info["summary"]["captured"] == sim["captured"]
    assert info["summary"].get("captures") == sim.get("captures")
    if kw.get("target_count", 1) > 1:
        assert len(sim["captures"]) == kw["target_count"]


def test_capture_terminates_with_the_capture_bonus():
    env = hfc_swarm.hunt_v0.parallel_env(reward_capture=10.0)
    env.reset(seed=3)  # a hunt that hfc + maddpg captures (test above)
    while env.agents:
        _, rew, term, trunc, _ = env.step(env.hfc_actions())
    assert all(term.values()) and not any(trunc.values())
    assert rew["hunter_0"] > 9.0


def test_iteration_limit_truncates():
    env = hfc_swarm.hunt_v0.parallel_env(world_max_iterations=25)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
        steps += 1
    assert all(trunc.values()) and not any(term.values())
    assert steps == 25 * env.config["world"]["ticks_per_iteration"]


def test_actions_in_any_numeric_form_and_bad_ones_named():
    """float32 arrays (what the spaces sample), float64 arrays, lists and strided views are
    the same velocity; a missing agent commands zero; a wrong shape raises ValueError naming
    the agent."""
    f32 = hfc_swarm.hunt_v0.parallel_env()
    other = hfc_swarm.hunt_v0.parallel_env()
    f32.reset(seed=3)
    other.reset(seed=3)
    forms = [np.array([1.5, -2.0]), [1.5, -2.0], (1.5, -2.0)]  # float64, list, tuple
    want = {a: np.array([1.5, -2.0], np.float32) for a in f32.agents[:3]}
    want[f32.agents[3]] = np.zeros(2, np.float32)
    got = {a: forms[k] for k, a in enumerate(other.agents[:3])}
    o1, r1, *_ = f32.step(want)
    o2, r2, *_ = other.step(got)
    assert all(o1[a].tobytes() == o2[a].tobytes() for a in f32.possible_agents)
    assert r1 == r2
    strided = np.array([[1.5, 9.0], [-2.0, 9.0]], np.float32)[:, 0]
    assert not strided.flags["C_CONTIGUOUS"]
    o3, *_ = other.step({a: strided for a in other.agents})
    o4, *_ = f32.step({a: np.array([1.5, -2.0], np.float32) for a in f32.agents})
    assert all(o3[a].tobytes() == o4[a].tobytes() for a in f32.possible_agents)
    for bad in (np.zeros(3, np.float32), [1.0], "fast"):
        with pytest.raises(ValueError, match="action of hunter_1"):
            f32.step({"hunter_1": bad})


def test_observation_layout():
    env = hfc_swarm.hunt_v0.parallel_env()
    obs, _ = env.reset(seed=4)
    o = obs["hunter_1"]
    s = env.summary()
    assert o.dtype == np.float32 and o.shape == (6 + 5 * 3 + 16,)
    # Own fitness is minus the distance to the target (no sensor noise by default).
    t = env.target()
    assert abs(o[4] + np.hypot(o[0] - t[0], o[1] - t[1])) < 1e-3
    # The first peer entry is hunter_0's pose.
    assert np.array_equal(o[6:8], obs["hunter_0"][0:2])
    assert (o[21:] >= 0).all() and (o[21:] <= 3).all()
    assert s["ticks"] == 0


def test_hfc_decisions_name_roles():
    env = hfc_swarm.hunt_v0.parallel_env()
    env.reset(seed=1)
    d = env.hfc_decisions()
    roles = [d[a]["role"] for a in env.possible_agents]
    assert roles.count("leader") == 1
    assert set(roles) <= set(hfc_swarm.ROLES)


# --- the vectorized env ---------------------------------------------------------------------

@pytest.mark.parametrize("threads", [1, 3])
def test_vechunt_equals_single_envs(threads):
    n, seed, steps = 5, 40, 400
    kw = {"world_max_iterations": 25}
    vec = hfc_swarm.VecHunt(n, seed=seed, threads=threads, **kw)
    singles = [hfc_swarm.hunt_v0.parallel_env(**kw) for _ in range(n)]
    obs = vec.reset()
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=seed + i)
        assert np.stack([o[a] for a in env.possible_agents]).tobytes() == obs[i].tobytes()
    rng = np.random.default_rng(1)
    episodes = [0] * n
    for _ in range(steps):
        act = rng.uniform(-4, 4, (n, vec.n_agents, 2)).astype(np.float32)
        obs, rew, term, trunc = vec.step(act)
        for i, env in enumerate(singles):
            o, r, te, tr, _ = env.step({a: act[i, k] for k, a in enumerate(env.possible_agents)})
            assert r["hunter_0"] == rew[i] and te["hunter_0"] == term[i] and tr["hunter_0"] == trunc[i]
            if te["hunter_0"] or tr["hunter_0"]:
                episodes[i] += 1
                o, _ = env.reset(seed=seed + i + episodes[i] * n)
            assert np.stack([o[a] for a in env.possible_agents]).tobytes() == obs[i].tobytes()
    assert sum(episodes) >= n  # the comparison crossed auto-resets


def test_vechunt_hfc_actions_match_the_single_env():
    vec = hfc_swarm.VecHunt(2, seed=3)
    env = hfc_swarm.hunt_v0.parallel_env()
    env.reset(seed=3)
    for _ in range(30):
        va = vec.hfc_actions()
        sa = env.hfc_actions()
        assert np.stack([sa[a] for a in env.possible_agents]).tobytes() == va[0].tobytes()
        vec.step(va)
        env.step(sa)


# --- the planning task ---------------------------------------------------------------------

@pytest.mark.parametrize("safety_filter,lateral_radius", [(False, 0.0), (True, 0.0), (True, 1.0)])
def test_plan_env_episode_and_shipped_policy(safety_filter, lateral_radius):
    # The shipped policy was trained with the safety filter and ships with a lateral bound of
    # 1 m; both are how the env moves robots, so it runs in an env with or without them.
    env = hfc_swarm.plan_v0.parallel_env(
        **PLAN_KW,
        train_observation_safety_filter=safety_filter,
        train_observation_lateral_radius=lateral_radius,
    )
    obs, _ = env.reset(seed=0)
    assert env.observation_space("robot_0").shape == (3 + 2 + 16 + 5 * 3,)
    assert env.pool_size > 0
    ticks, ret_policy = 0, 0.0
    while env.agents:
        obs, rew, term, trunc, infos = env.step(env.policy_actions(obs))
        ret_policy += sum(rew.values())
        ticks += 1
    assert ticks == 10 and all(trunc.values()) and not any(term.values())
    # The shipped policy beats standing still on the same draws.
    still = 0.0
    for seed in range(20):
        env.reset(seed=seed)
        while env.agents:
            _, rew, _, _, _ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
            still += sum(rew.values())
    learned = 0.0
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, rew, _, _, _ = env.step(env.policy_actions(obs))
            learned += sum(rew.values())
    assert learned > still


def test_vechunt_reset_each_repeats_seeds():
    vec = hfc_swarm.VecHunt(3)
    obs = vec.reset(seeds=[7, 7, 9])
    assert obs[0].tobytes() == obs[1].tobytes() != obs[2].tobytes()
    env = hfc_swarm.hunt_v0.parallel_env()
    o, _ = env.reset(seed=9)
    assert np.stack([o[a] for a in env.possible_agents]).tobytes() == obs[2].tobytes()
    with pytest.raises(ValueError, match="seeds"):
        vec.reset(seeds=[1, 2])
