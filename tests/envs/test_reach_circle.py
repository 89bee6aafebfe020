"""reach_circle_v0: PettingZoo's API checks, and one test per statement of specs/circle.md."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pettingzoo
import pytest

import marl_envs
from marl_envs import reach_circle_v0
from marl_envs.reach_circle.env import action_point

ATTACKER, DEFENDER = "attacker", "defender"


def random_actions(env, rng: np.random.Generator) -> dict:
    if env.continuous_actions:
        return {a: rng.uniform(-1.0, 1.0, size=(1,)).astype(np.float32) for a in env.agents}
    return {a: int(rng.integers(7)) for a in env.agents}


def play(env, rng: np.random.Generator, steps: int, seed: int = 0):
    """Yield (observations, rewards, terminations, truncations, infos) of ``steps`` random steps."""
    env.reset(seed=seed)
    for _ in range(steps):
        out = env.step(random_actions(env, rng))
        yield out
        if not env.agents:
            env.reset()


# -- PettingZoo's own checks: tests/envs/test_api.py, for every registered env -------------------------
def test_registered_on_import():
    env = pettingzoo.make("parallel", "marl_envs/reach_circle-v0", latency=0.0)
    assert isinstance(env, reach_circle_v0.ReachCircleEnv)
    assert env.latency == 0.0
    aec = pettingzoo.make("aec", "marl_envs/reach_circle-v0")
    assert aec.possible_agents == [ATTACKER, DEFENDER]
    assert "marl_envs/reach_circle-v0" in [e.id for e in marl_envs.ENVS]


# -- determinism --------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [{}, {"continuous_actions": True}])
def test_same_seed_same_1000_steps(kwargs):
    runs = []
    for _ in range(2):
        env = reach_circle_v0.parallel_env(**kwargs)
        rng = np.random.default_rng(123)
        runs.append(list(play(env, rng, 1000, seed=7)))
    for step, (a, b) in enumerate(zip(*runs, strict=True)):
        for agent in (ATTACKER, DEFENDER):
            if agent in a[0]:
                np.testing.assert_array_equal(a[0][agent], b[0][agent], err_msg=f"step {step}")
        assert a[1:4] == b[1:4], f"step {step}"


def test_reset_forgets_previous_episodes():
    """An episode depends only on its seed and actions, not on what the env played before."""
    fresh = reach_circle_v0.parallel_env()
    used = reach_circle_v0.parallel_env()
    list(play(used, np.random.default_rng(5), 500))
    np.testing.assert_array_equal(seeded_trace(fresh), seeded_trace(used))


def seeded_trace(env) -> np.ndarray:
    """The attacker's observations over one episode from ``reset(seed=42)`` with seeded random actions."""
    rng = np.random.default_rng(9)
    obs, _ = env.reset(seed=42)
    trace = [obs[ATTACKER].copy()]
    while env.agents:
        obs, *_ = env.step(random_actions(env, rng))
        trace.append(obs[ATTACKER].copy())
    return np.array(trace)


def test_an_episode_that_ends_in_contact_leaves_nothing_to_the_next():
    """Chipmunk's solver leaves a bias velocity on bodies in contact; reset must clear it.

    Both robots heading for the centre keep the defender pressed against the attacker until the time
    limit, so the episode ends in contact. (Before reset cleared the bias, the next episode's first
    physics step moved the robots by it, and the episode then diverged from a fresh env's.)
    """
    reference = seeded_trace(reach_circle_v0.parallel_env())
    for history_seed in range(3):
        used = reach_circle_v0.parallel_env()
        used.reset(seed=1000 + history_seed)
        steps = 0
        while used.agents:
            used.step({ATTACKER: 3, DEFENDER: 3})  # both at the centre point
            steps += 1
        assert steps == used.max_cycles  # the time limit: the robots were still pushing
        np.testing.assert_array_equal(seeded_trace(used), reference)


def test_envs_freed_in_any_order_release_their_spaces_safely():
    """Each reset moves the bodies into a new C space (pymunk_fast.move_to_new_space); freeing envs, their
    spaces and pymunk's bodies must not touch freed memory, in whatever order the collector goes."""
    script = (
        "import gc\n"
        "from marl_envs import reach_circle_v0\n"
        "envs = []\n"
        "for i in range(60):\n"
        "    env = reach_circle_v0.parallel_env()\n"
        "    for seed in range(3):\n"
        "        env.reset(seed=seed)\n"
        "        while env.agents:\n"
        "            env.step({'attacker': 3, 'defender': 3})\n"
        "    envs.append(env)\n"
        "    if i % 2:\n"
        "        del envs[0]\n"
        "        gc.collect()\n"
        "print('done')\n"  # the remaining envs are freed at interpreter exit
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "done", out.stderr[-2000:]


# -- actions ------------------------------------------------------------------------------------------
def test_seven_action_points_for_known_attacker_position():
    # Attacker at (0.8, 0.6): d = 1, u = (-0.6, 0.8); point k is (k - 3) * 0.5 * u.
    expected = [((k - 3) * 0.5 * -0.6, (k - 3) * 0.5 * 0.8) for k in range(7)]
    got = [action_point(0.8, 0.6, (k - 3) / 3) for k in range(7)]
    np.testing.assert_allclose(got, expected, atol=1e-12)
    # The line is 3 d long, through the centre, perpendicular to the attacker's direction.
    assert math.dist(got[0], got[6]) == pytest.approx(3.0)
    assert got[3] == (0.0, 0.0) or np.allclose(got[3], 0.0)
    for point in got:
        assert point[0] * 0.8 + point[1] * 0.6 == pytest.approx(0.0)


def test_attacker_targets_named_point_and_defender_the_midpoint():
    env = reach_circle_v0.parallel_env(latency=0.0, obs_mode="global")
    obs, _ = env.reset(seed=3)
    ax, ay = obs[ATTACKER][:2]
    env.step({ATTACKER: 6, DEFENDER: 0})
    point6, point0 = action_point(ax, ay, 1.0), action_point(ax, ay, -1.0)
    np.testing.assert_allclose(env._targets[ATTACKER], point6, atol=1e-6)
    np.testing.assert_allclose(env._targets[DEFENDER], ((ax + point0[0]) / 2, (ay + point0[1]) / 2), atol=1e-6)


def test_defender_builds_its_line_from_the_delayed_attacker():
    env = reach_circle_v0.parallel_env(latency=0.1, obs_mode="global")
    env.reset(seed=4)
    obs, *_ = env.step({ATTACKER: 0, DEFENDER: 3})
    seen_x, seen_y = obs[DEFENDER][:2]  # the defender's view of the attacker: 0.1 s old
    true_x, true_y = env.state()[:2]
    assert math.dist((seen_x, seen_y), (true_x, true_y)) > 0.01  # the attacker did move meanwhile
    env.step({ATTACKER: 0, DEFENDER: 5})
    arena = env.field.shrunk(env.robot_radius)
    px, py = action_point(seen_x, seen_y, 2 / 3)
    np.testing.assert_allclose(env._targets[DEFENDER], arena.clamp((seen_x + px) / 2, (seen_y + py) / 2), atol=1e-6)
    # The attacker, in contrast, uses its own current position.
    np.testing.assert_allclose(env._targets[ATTACKER], arena.clamp(*action_point(true_x, true_y, -1.0)), atol=1e-6)


def test_targets_outside_the_field_are_clamped():
    env = reach_circle_v0.parallel_env(latency=0.0)
    env.reset(seed=0)
    for _ in range(3):
        env.step({ATTACKER: 6, DEFENDER: 6})
    arena = env.field.shrunk(env.robot_radius)
    for target in env._targets.values():
        assert arena.contains(*target)


def test_continuous_action_equals_the_matching_discrete_point():
    discrete = reach_circle_v0.parallel_env()
    continuous = reach_circle_v0.parallel_env(continuous_actions=True)
    rng = np.random.default_rng(1)
    discrete.reset(seed=11)
    continuous.reset(seed=11)
    while discrete.agents:
        ks = {a: int(rng.integers(7)) for a in discrete.agents}
        out_d = discrete.step(ks)
        out_c = continuous.step({a: np.array([(k - 3) / 3], dtype=np.float32) for a, k in ks.items()})
        for agent in out_d[0]:
            np.testing.assert_allclose(out_d[0][agent], out_c[0][agent], atol=1e-5)
        assert out_d[1:4] == out_c[1:4]


# -- latency ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("latency, delay_steps", [(0.1, 1), (0.2, 2), (0.0, 0)])
def test_opponent_is_exactly_latency_old_and_own_state_current(latency, delay_steps):
    env = reach_circle_v0.parallel_env(latency=latency, obs_mode="global")
    rng = np.random.default_rng(2)
    obs, _ = env.reset(seed=8)
    states = [env.state()]
    checked = 0
    while env.agents:
        obs, *_ = env.step(random_actions(env, rng))
        states.append(env.state())
        if not env.agents:
            break  # a final step cut short by the goal is less than a decision period long
        old = states[max(0, len(states) - 1 - delay_steps)]
        now = states[-1]
        np.testing.assert_array_equal(obs[ATTACKER][:4], now[:4])  # own state: current
        np.testing.assert_array_equal(obs[ATTACKER][4:], old[4:])  # opponent: latency old
        np.testing.assert_array_equal(obs[DEFENDER][4:], now[4:])
        np.testing.assert_array_equal(obs[DEFENDER][:4], old[:4])
        checked += 1
    assert checked > 3


def test_rotated_observation_puts_the_attacker_on_the_x_axis():
    rotated = reach_circle_v0.parallel_env()
    world = reach_circle_v0.parallel_env(obs_mode="global")
    rng = np.random.default_rng(3)
    rotated.reset(seed=5)
    world.reset(seed=5)
    while rotated.agents:
        actions = random_actions(rotated, rng)
        ro, *_ = rotated.step(actions)
        wo, *_ = world.step(actions)
        for agent in ro:
            ax, ay, avx, avy, dx, dy, dvx, dvy = wo[agent].astype(np.float64)
            d = math.hypot(ax, ay)
            turn = np.array([[ax, ay], [-ay, ax]]) / d  # rotates the attacker's direction onto +x
            vectors = np.array([[avx, avy], [dx, dy], [dvx, dvy]])
            expected = [d, *(vectors @ turn.T).ravel()]
            np.testing.assert_allclose(ro[agent], expected, atol=1e-5)
            # Distances are preserved by the rotation.
            assert math.hypot(ro[agent][3], ro[agent][4]) == pytest.approx(math.hypot(dx, dy), abs=1e-5)


# -- motion limits and contacts ----------------------------------------------------------------------
def test_speed_and_acceleration_limits():
    # One frame per step, so every physics step is visible in the global observations.
    env = reach_circle_v0.parallel_env(frames_per_decision=1, latency=0.0, obs_mode="global", max_time=20.0)
    dt = env.frame_time
    rng = np.random.default_rng(4)
    previous = None
    free_steps = 0
    for _ in play(env, rng, 3000, seed=1):
        state = env.state().astype(np.float64)
        for v in (state[2:4], state[6:8]):
            assert np.hypot(*v) <= env.max_speed + 1e-5
        if previous is not None and env.agents:
            gap = math.dist(state[0:2], state[4:6])
            arena = env.field.shrunk(env.robot_radius + 1e-3)
            in_contact = gap < 2 * env.robot_radius + 1e-3 or not all(arena.contains(*state[i : i + 2]) for i in (0, 4))
            if not in_contact:
                for i in (2, 6):
                    change = np.hypot(*(state[i : i + 2] - previous[i : i + 2]))
                    assert change <= env.max_accel * dt + 1e-5
                free_steps += 1
        previous = state if env.agents else None
    assert free_steps > 1000


def test_robots_never_overlap_or_leave_the_field():
    env = reach_circle_v0.parallel_env(frames_per_decision=1, latency=0.0, max_time=20.0)
    rng = np.random.default_rng(6)
    arena = env.field.shrunk(env.robot_radius)
    min_gap = math.inf
    for _ in play(env, rng, 4000, seed=2):
        if not env.agents:
            continue
        a = env._attacker.position
        d = env._defender.position
        min_gap = min(min_gap, math.dist(a, d))
        assert math.dist(a, d) >= 2 * env.robot_radius - 1e-9
        assert arena.contains(*a) and arena.contains(*d)
    assert min_gap < 2 * env.robot_radius + 0.01  # the robots did meet: the check was exercised


# -- rewards and episode end --------------------------------------------------------------------------
def test_reaching_the_circle_ends_with_plus_minus_one_and_nothing_else_is_rewarded():
    env = reach_circle_v0.parallel_env()
    rng = np.random.default_rng(7)
    reached = 0
    for _obs, rewards, terminations, truncations, infos in play(env, rng, 3000):
        if terminations[ATTACKER]:
            reached += 1
            assert rewards == {ATTACKER: 1.0, DEFENDER: -1.0}
            assert terminations == {ATTACKER: True, DEFENDER: True}
            assert truncations == {ATTACKER: False, DEFENDER: False}
            assert math.hypot(*env._attacker.position) < env.circle_radius
            assert 0 < infos[ATTACKER]["dt"] <= env.decision_period + 1e-12
        else:
            assert rewards == {ATTACKER: 0.0, DEFENDER: 0.0}
            assert math.hypot(*env._attacker.position) >= env.circle_radius
    assert reached > 20


def test_truncation_after_max_time():
    env = reach_circle_v0.parallel_env(max_time=0.5)  # too short to reach the circle from 1 m
    env.reset(seed=0)
    for step in range(1, 6):
        _, rewards, terminations, truncations, infos = env.step({ATTACKER: 3, DEFENDER: 0})
        assert infos[ATTACKER]["time"] == pytest.approx(0.1 * step)
        assert infos[DEFENDER]["dt"] == pytest.approx(0.1)
        assert rewards == {ATTACKER: 0.0, DEFENDER: 0.0}
        assert not any(terminations.values())
        assert all(truncations.values()) == (step == 5)
    assert env.agents == []
    assert reach_circle_v0.parallel_env().max_cycles == 100


def test_reset_distribution():
    env = reach_circle_v0.parallel_env(obs_mode="global")
    angles = []
    for seed in range(200):
        obs, infos = env.reset(seed=seed)
        ax, ay, avx, avy, dx, dy, dvx, dvy = obs[ATTACKER].astype(np.float64)
        assert math.hypot(ax, ay) == pytest.approx(1.25, abs=1e-6)
        assert (dx, dy) == pytest.approx((ax / 2, ay / 2), abs=1e-6)
        assert (avx, avy, dvx, dvy) == (0.0, 0.0, 0.0, 0.0)
        assert infos[ATTACKER] == {"time": 0.0, "dt": 0.0, "outcome": None}
        angles.append(math.atan2(ay, ax))
    # Uniform over the circle: every quadrant is visited.
    assert set(np.digitize(angles, [-math.pi / 2, 0.0, math.pi / 2])) == {0, 1, 2, 3}


@pytest.mark.parametrize("kwargs", [{}, {"obs_mode": "global"}, {"continuous_actions": True}, {"latency": 0.0}])
def test_observations_lie_inside_their_space(kwargs):
    env = reach_circle_v0.parallel_env(**kwargs, max_time=20.0)
    rng = np.random.default_rng(8)
    for obs, *_ in play(env, rng, 3000, seed=3):
        for agent, value in obs.items():
            space = env.observation_space(agent)
            assert value.dtype == np.float32
            assert space.contains(value), (agent, value, space)


def test_random_play_matches_the_prototype():
    """The spec's prototype: random v random 0.62, random attacker v an always-block defender 0.04."""
    env = reach_circle_v0.parallel_env()
    rng = np.random.default_rng(0)

    def discounted_attacker_reward(defender_action) -> float:
        total = 0.0
        for episode in range(300):
            env.reset(seed=episode)
            while env.agents:
                d_action = int(rng.integers(7)) if defender_action is None else defender_action
                _, rewards, _, _, infos = env.step({ATTACKER: int(rng.integers(7)), DEFENDER: d_action})
            total += rewards[ATTACKER] * 0.8 ** infos[ATTACKER]["time"]
        return total / 300

    assert 0.52 < discounted_attacker_reward(None) < 0.72
    assert discounted_attacker_reward(3) < 0.15


# -- bad input ----------------------------------------------------------------------------------------
def test_step_before_reset_and_after_the_end():
    env = reach_circle_v0.parallel_env(max_time=0.1)
    with pytest.raises(ValueError, match="reset"):
        env.step({ATTACKER: 0, DEFENDER: 0})
    env.reset(seed=0)
    env.step({ATTACKER: 0, DEFENDER: 0})
    with pytest.raises(ValueError, match="reset"):
        env.step({ATTACKER: 0, DEFENDER: 0})


@pytest.mark.parametrize(
    "actions, pattern",
    [
        ({ATTACKER: 0}, r"missing actions for \['defender'\]"),
        ({ATTACKER: 0, DEFENDER: 0, "goalie": 1}, r"unknown or finished agents \['goalie'\]"),
        ({ATTACKER: 7, DEFENDER: 0}, r"'attacker' is 7; expected an integer in 0\.\.6"),
        ({ATTACKER: 0, DEFENDER: -1}, r"'defender' is -1; expected an integer in 0\.\.6"),
        ({ATTACKER: float("nan"), DEFENDER: 0}, r"'attacker' is nan"),
        ({ATTACKER: np.array([1, 2]), DEFENDER: 0}, r"'attacker' has shape \(2,\)"),
    ],
)
def test_bad_discrete_actions(actions, pattern):
    env = reach_circle_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=pattern):
        env.step(actions)


def test_non_integer_discrete_action_is_a_type_error():
    env = reach_circle_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(TypeError, match=r"'defender' is 2\.5 of type float; expected an integer"):
        env.step({ATTACKER: 0, DEFENDER: 2.5})
    with pytest.raises(TypeError, match="dict"):
        env.step([0, 0])


@pytest.mark.parametrize(
    "value, pattern",
    [
        (np.array([1.5], dtype=np.float32), r"'attacker' is 1\.5, outside the action space"),
        (np.array([-1.01]), r"outside the action space: expected values in \[-1, 1\]"),
        (np.array([np.nan]), r"finite values"),
        (np.array([np.inf]), r"finite values"),
        (np.array([0.1, 0.2]), r"has shape \(2,\)"),
        (0.5, r"has shape \(\)"),
    ],
)
def test_bad_continuous_actions(value, pattern):
    env = reach_circle_v0.parallel_env(continuous_actions=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=pattern):
        env.step({ATTACKER: value, DEFENDER: np.zeros(1, dtype=np.float32)})


def test_a_bad_action_changes_nothing():
    env = reach_circle_v0.parallel_env()
    env.reset(seed=0)
    before = env.state().copy()
    with pytest.raises(ValueError):
        env.step({ATTACKER: 0, DEFENDER: 9})
    np.testing.assert_array_equal(env.state(), before)
    env.step({ATTACKER: 0, DEFENDER: 3})  # and the episode goes on


@pytest.mark.parametrize(
    "kwargs, error, pattern",
    [
        ({"robot_radius": -0.1}, ValueError, "robot_radius must be positive"),
        ({"circle_radius": 0}, ValueError, "circle_radius must be positive"),
        ({"latency": 0.05}, ValueError, r"latency=0\.05 is not a multiple of the frame time"),
        ({"latency": -0.1}, ValueError, "latency must be non-negative"),
        ({"obs_mode": "egocentric"}, ValueError, r"obs_mode must be one of \('rotated', 'global'\)"),
        ({"render_mode": "ansi"}, ValueError, "render_mode must be one of"),
        ({"max_time": 1.05}, ValueError, "not a multiple of the decision period"),
        ({"field_size": (4.9,)}, ValueError, "field_size must be"),
        ({"start_distance": 3.0}, ValueError, "only has room"),
        ({"max_speed": "fast"}, TypeError, "max_speed must be a number"),
        ({"frames_per_decision": 0}, ValueError, "frames_per_decision must be a positive integer"),
        ({"continuous_actions": 1}, TypeError, "continuous_actions must be True or False"),
    ],
)
def test_bad_keyword_arguments(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        reach_circle_v0.parallel_env(**kwargs)
