"""Both envs pickle and deep-copy at any point, and a copy steps exactly as the original: what process-based
vector envs (SuperSuit's concat_vec_envs_v1) and deepcopy-based tools rely on."""

from __future__ import annotations

import copy
import multiprocessing
import pickle

import numpy as np
import pytest
import supersuit

from marl_envs import free_kick_v0, reach_circle_v0

ENVS = {
    "reach_circle": lambda: reach_circle_v0.parallel_env(),
    "reach_circle_continuous": lambda: reach_circle_v0.parallel_env(continuous_actions=True, latency=0.2),
    "free_kick": lambda: free_kick_v0.parallel_env(),
}


def sampled_actions(env, rng: np.random.Generator) -> dict:
    actions = {}
    for agent in env.agents:
        space = env.action_space(agent)
        if hasattr(space, "n"):
            actions[agent] = int(rng.integers(space.n))
        else:
            actions[agent] = rng.uniform(space.low, space.high).astype(space.dtype)
    return actions


def advance(env, rng: np.random.Generator, steps: int) -> None:
    for _ in range(steps):
        if not env.agents:
            env.reset()
        env.step(sampled_actions(env, rng))


def assert_same_future(original, duplicate, seed: int, steps: int = 60) -> None:
    """Both envs, fed the same actions (and resets without a seed), give identical outputs."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        if not original.agents:
            assert not duplicate.agents
            first, second = original.reset(), duplicate.reset()
        else:
            actions = sampled_actions(original, rng)
            first, second = original.step(actions), duplicate.step(copy.deepcopy(actions))
        assert repr(first) == repr(second)
        np.testing.assert_array_equal(original.state(), duplicate.state())


@pytest.mark.parametrize("name", ENVS)
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
@pytest.mark.parametrize("when", ["fresh", "after_reset", "mid_episode", "after_many_episodes"])
def test_a_copy_steps_exactly_as_the_original(name, how, when):
    env = ENVS[name]()
    rng = np.random.default_rng(1)
    if when != "fresh":
        env.reset(seed=11)
    if when == "mid_episode":
        advance(env, rng, 5)
    if when == "after_many_episodes":
        advance(env, rng, 250)
    duplicate = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    if when == "fresh":
        env.reset(seed=4)
        duplicate.reset(seed=4)
    assert_same_future(env, duplicate, seed=2)


def test_a_copy_of_a_finished_episode_is_finished_and_resets_alike():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        env.step(sampled_actions(env, rng))
    duplicate = copy.deepcopy(env)
    assert duplicate.agents == [] and duplicate.episode_record().outcome == env.episode_record().outcome
    assert_same_future(env, duplicate, seed=3)


@pytest.mark.parametrize("name", ["reach_circle", "free_kick"])
def test_supersuit_concat_vec_envs_over_two_copies(name):
    """concat_vec_envs_v1 builds each copy by cloudpickling the env (SuperSuit 3.10's multi-process path
    fails before it reaches the env, with its own TypeError, so this runs the copies in one process)."""
    vec = supersuit.pettingzoo_env_to_vec_env_v1(ENVS[name]())
    envs = supersuit.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="gymnasium")
    try:
        observations, _ = envs.reset(seed=0)
        assert observations.shape[0] == 2 * 2  # two copies of a two-agent env
        rng = np.random.default_rng(0)
        space = envs.action_space
        for _ in range(20):
            if hasattr(space, "n"):
                actions = rng.integers(space.n, size=4)
            else:
                actions = rng.uniform(space.low, space.high, size=(4, *space.shape)).astype(space.dtype)
            observations, *_ = envs.step(actions)
        assert observations.shape[0] == 4 and np.all(np.isfinite(observations))
    finally:
        envs.close()


def _play_in_child(payload: bytes, actions: list) -> str:
    env = pickle.loads(payload)
    return repr([env.step(a) for a in actions])


def test_a_pickled_env_continues_exactly_in_another_process():
    env = free_kick_v0.parallel_env()
    env.reset(seed=5)
    rng = np.random.default_rng(5)
    advance(env, rng, 2)
    payload = pickle.dumps(env)
    actions = []
    duplicate = pickle.loads(payload)
    while duplicate.agents and len(actions) < 10:
        actions.append(sampled_actions(duplicate, rng))
        duplicate.step(actions[-1])
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        in_child = pool.apply(_play_in_child, (payload, actions))
    assert in_child == repr([env.step(a) for a in actions])
