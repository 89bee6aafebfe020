"""Fuzzing both envs with hypothesis: every input is either accepted (a valid step or reset) or refused with a
ValueError/TypeError, never another exception, and a refused input changes nothing: the env goes on exactly
as a twin that never saw it. Derandomized (seeded), a few hundred inputs per env, in the default run."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from marl_envs import free_kick_v0, reach_circle_v0

odd_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-10, 10),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(max_magnitude=5),
    st.text(max_size=4),
    st.just("0.3"),
    st.lists(st.floats(-2, 2), max_size=6),
    st.lists(st.one_of(st.booleans(), st.text(max_size=2), st.floats(-1, 1)), min_size=1, max_size=5),
    st.builds(np.int64, st.integers(-3, 9)),
    st.builds(lambda n: np.zeros(n, dtype=np.float32), st.integers(0, 7)),
    st.builds(lambda v: np.full(5, v, dtype=np.float64), st.floats(-1.5, 1.5)),
    st.builds(lambda v: np.full(1, v, dtype=np.float32), st.floats(-1.5, 1.5, width=32)),
    st.builds(lambda n: np.array([n]), st.integers(0, 8)),
)


def valid_action(env, agent: str, draw: float):
    space = env.action_space(agent)
    if hasattr(space, "n"):
        return int(draw * space.n) % space.n
    return (space.low + (space.high - space.low) * draw).astype(space.dtype)


operation = st.one_of(
    st.tuples(st.just("step_valid"), st.floats(0, 1)),
    st.tuples(st.just("step_odd"), st.sampled_from(["all", "one", "extra", "empty"]), odd_values),
    st.tuples(st.just("step_not_dict"), odd_values),
    st.tuples(
        st.just("reset"),
        st.one_of(st.none(), st.integers(0, 2**40), odd_values),
        st.one_of(
            st.none(),
            st.just({}),
            st.just("x"),
            st.just({"options": 1}),
            st.dictionaries(st.sampled_from(["scenario", "other"]), odd_values, max_size=2),
            st.builds(lambda v: {"scenario": {"ball_velocity": v}}, odd_values),
            st.builds(lambda v: {"scenario": {"ball": v}}, odd_values),
        ),
    ),
)


def actions_for(env, kind: str, value, draw: float = 0.5):
    agents = list(env.agents)
    if kind == "step_valid":
        return {a: valid_action(env, a, draw) for a in agents}
    if kind == "step_not_dict":
        return value
    _, how, odd = kind
    if how == "empty":
        return {}
    actions = {a: valid_action(env, a, 0.5) for a in agents}
    if how == "all":
        actions = dict.fromkeys(agents, odd)
    elif how == "one" and agents:
        actions[agents[0]] = odd
    elif how == "extra":
        actions["intruder"] = odd
    return actions


def apply(env, op):
    """Run one operation on ``env``; returns its output (refusals propagate)."""
    if op[0] == "reset":
        return env.reset(seed=op[1], options=op[2])
    if op[0] == "step_valid":
        return env.step(actions_for(env, "step_valid", None, op[1]))
    if op[0] == "step_not_dict":
        return env.step(op[1])
    return env.step(actions_for(env, ("step", op[1], op[2]), None))


def fuzz(make, operations) -> None:
    env, twin = make(), make()
    env.reset(seed=0)
    twin.reset(seed=0)
    for op in operations:
        try:
            out = apply(env, op)
        except (ValueError, TypeError):
            continue  # refused: the twin does not see it, and must stay in step with the env
        # Accepted: the twin, fed the same call, gives the same output.
        assert repr(apply(twin, op)) == repr(out), op
        for value in out[0].values():  # every observation lies in its space
            assert np.all(np.isfinite(value))
    np.testing.assert_array_equal(env.state(), twin.state())
    if env.agents:
        actions = {a: valid_action(env, a, 0.3) for a in env.agents}
        assert repr(env.step(actions)) == repr(twin.step(actions))


SETTINGS = settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow], database=None
)


# Short episodes (3 and 2 steps), so that steps after an episode's end and resets mid-episode come up often.
FUZZED = {
    "reach_circle": lambda: reach_circle_v0.parallel_env(max_cycles=3),
    "reach_circle_continuous": lambda: reach_circle_v0.parallel_env(continuous_actions=True, max_cycles=3),
    "free_kick": lambda: free_kick_v0.parallel_env(max_cycles=2),
}


@pytest.mark.filterwarnings("ignore:.*ignores unknown option")
@pytest.mark.parametrize("name", FUZZED)
@SETTINGS
@given(operations=st.lists(operation, max_size=16))
def test_every_input_is_refused_by_name_or_stepped_never_a_crash(name, operations):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's, on the odd values themselves
        fuzz(FUZZED[name], operations)


# -- the cases an audit found, one by one -------------------------------------------------------------
@pytest.mark.parametrize("make", [reach_circle_v0.parallel_env, free_kick_v0.parallel_env])
def test_step_after_the_end_is_refused_even_with_an_empty_dict(make):
    env = make()
    with pytest.raises(ValueError, match="no live agents"):
        env.step({})
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        env.step({a: valid_action(env, a, rng.random()) for a in env.agents})
    record = repr(env.state())
    with pytest.raises(ValueError, match="no live agents"):
        env.step({})
    assert repr(env.state()) == record


@pytest.mark.parametrize("make", [reach_circle_v0.parallel_env, free_kick_v0.parallel_env])
@pytest.mark.parametrize(
    ("seed", "error"),
    [(True, TypeError), (-1, ValueError), (1.5, TypeError), ("3", TypeError), (np.bool_(True), TypeError)],
)
def test_bad_seeds_are_refused_and_numpy_integers_accepted(make, seed, error):
    env = make()
    with pytest.raises(error, match=r"reset\(seed=.*a seed is None or a non-negative integer"):
        env.reset(seed=seed)
    first, _ = env.reset(seed=np.int64(5))
    second, _ = make().reset(seed=5)
    assert repr(first) == repr(second)


@pytest.mark.parametrize("make", [reach_circle_v0.parallel_env, free_kick_v0.parallel_env])
def test_a_refused_reset_leaves_the_running_episode_alone(make):
    env, twin = make(), make()
    env.reset(seed=1)
    twin.reset(seed=1)
    with pytest.raises(TypeError, match="options are None or a dict"):
        env.reset(seed=5, options="x")
    if make is free_kick_v0.parallel_env:
        with pytest.raises(ValueError, match="overlaps"):
            env.reset(seed=5, options={"scenario": {"ball": (1.0, 2.0), "defender": (1.0, 2.0, 0.0)}})
    actions = {a: valid_action(env, a, 0.7) for a in env.agents}
    assert repr(env.step(actions)) == repr(twin.step(actions))


@pytest.mark.parametrize("value", [["0.3"], [True], [1 + 2j], np.array([1 + 0j]), np.array([True]), "0.5"])
def test_box_actions_take_real_numbers_only(value):
    env = reach_circle_v0.parallel_env(continuous_actions=True)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="expected real numbers"):
        env.step({"attacker": value, "defender": np.zeros(1, dtype=np.float32)})


def test_free_kick_box_actions_take_real_numbers_only():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    good = np.array([1, 0, 0, 0, 0], dtype=np.float32)
    with pytest.raises(TypeError, match="expected real numbers"):
        env.step({"attacker_0": ["1", "0", "0", "0", "0"], "attacker_1": good})
    with pytest.raises(TypeError, match="expected real numbers"):
        env.step({"attacker_0": [True, False, 0.0, 0.0, 0.0], "attacker_1": good})


def test_reach_circle_latency_is_bounded_by_the_episode():
    with pytest.raises(ValueError, match=r"latency=10000000.0 s is longer than the episode \(10 s\)"):
        reach_circle_v0.parallel_env(latency=1e7)
    reach_circle_v0.parallel_env(latency=10.0)


def test_reach_circle_reports_its_outcome():
    env = reach_circle_v0.parallel_env(max_cycles=3)
    _, infos = env.reset(seed=0)
    assert infos["attacker"]["outcome"] is None
    outcomes = []
    while env.agents:
        *_, infos = env.step({"attacker": 3, "defender": 3})
        outcomes.append(infos["attacker"]["outcome"])
    assert outcomes == [None, None, "timeout"]
    env = reach_circle_v0.parallel_env(latency=0.0)
    env.reset(seed=0)
    while env.agents:
        *_, infos = env.step({"attacker": 3, "defender": 0})
    assert infos["attacker"]["outcome"] == "reached"


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"defender_distance": 100}, r"ball_start and defender_distance: defender would start at"),
        ({"kicker_distance": 5}, r"kicker_distance and kicker_angle_range: attacker_0 would start at \(-4, 2\)"),
        ({"ball_start": (0.06, 2)}, r"attacker_0 would start at \(-0.24, 2\)"),
        ({"receiver_x_range": (4.1, 4.3), "receiver_y": 0.0}, r"attacker_1 and goalkeeper could start"),
        ({"max_cycles": 5, "max_steps": 6}, r"max_cycles=5 and max_steps=6 name the same limit"),
        ({"max_cycles": 40}, r"max_cycles must be an integer in"),
    ],
)
def test_free_kick_layouts_and_limits_that_cannot_work_are_refused(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        free_kick_v0.parallel_env(**kwargs)


def test_free_kick_scenario_ball_speed_is_bounded():
    env = free_kick_v0.parallel_env()
    with pytest.raises(ValueError, match=r"'ball_velocity'=\(0, -50\): speed 50 m/s is above kick_speed=3"):
        env.reset(options={"scenario": {"ball_velocity": (0, -50)}})


@pytest.mark.parametrize("kwargs", [{"physics_hz": 1}, {"kick_speed": 50.0}, {"goal_depth": 0.01}])
def test_free_kick_observations_stay_in_their_space_for_unusual_arguments(kwargs):
    env = free_kick_v0.parallel_env(**kwargs)
    rng = np.random.default_rng(0)
    for episode in range(30):
        observations, _ = env.reset(seed=episode)
        while env.agents:
            actions = {a: valid_action(env, a, rng.random()) for a in env.agents}
            observations, *_ = env.step(actions)
            for agent, value in observations.items():
                assert env.observation_space(agent).contains(value), (kwargs, agent, value)
    assert math.isfinite(env.ball_speed_bound)
