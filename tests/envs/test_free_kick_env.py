"""free_kick_v0: PettingZoo API, rendering, determinism, spaces, registration and bad input."""

import math
import subprocess
import sys

import numpy as np
import pettingzoo
import pytest

import marl_envs
from marl_envs import free_kick_v0
from marl_envs.free_kick.scripted import ScriptedAttackers

AGENTS = ("attacker_0", "attacker_1")


def walk(forward=0.0, sideways=0.0, turn=0.0):
    return np.array([1.0, 0.0, forward, sideways, turn], dtype=np.float32)


def random_actions(env, rng):
    return {a: rng.uniform(env.action_space(a).low, env.action_space(a).high).astype(np.float32) for a in env.agents}


# PettingZoo's API, seeding, max_cycles and rendering checks run for every registered env in
# tests/envs/test_api.py; what follows is particular to the free kick.
def test_max_cycles_is_pettingzoos_name_for_max_steps():
    assert free_kick_v0.parallel_env(max_cycles=7).max_steps == 7
    assert free_kick_v0.parallel_env(max_steps=7).max_cycles == 7


def test_rgb_array_frames_show_the_field(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = free_kick_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # field, lines, robots, ball
    env.step({a: walk(1.0) for a in AGENTS})
    frames = env.render_step_frames()
    assert len(frames) == 1 + env.render_fps  # the reset frame, then render_fps per game second
    assert all(f.shape == frame.shape for f in frames)
    assert not np.array_equal(frames[0], frames[-1])  # the robots moved
    env.close()
    human = free_kick_v0.parallel_env(render_mode="human", render_fps=250)
    human.reset(seed=0)
    human.step({a: walk() for a in AGENTS})  # draws into an SDL dummy window, no display needed
    assert human.render() is None
    human.close()


def test_render_needs_reset_and_a_mode():
    assert free_kick_v0.parallel_env().render() is None
    with pytest.raises(ValueError, match="before reset"):
        free_kick_v0.parallel_env(render_mode="rgb_array").render()


def test_registries_build_both_views():
    assert "marl_envs/free_kick-v0" in pettingzoo.parallel_registry
    par = pettingzoo.make("parallel", "marl_envs/free_kick-v0")
    assert par.metadata["name"] == "free_kick_v0" and par.possible_agents == list(AGENTS)
    import gymnasium

    jal = gymnasium.make("marl_envs/FreeKickJAL-v0")
    assert jal.action_space.shape == (10,) and jal.observation_space.shape == (18,)
    entry = marl_envs.registration.find_env("free_kick")
    assert entry.gymnasium_ids == ("marl_envs/FreeKickJAL-v0",)


def test_import_stays_light():
    code = "import sys, marl_envs; print(sorted(m for m in ('matplotlib', 'pygame', 'torch') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_spaces():
    env = free_kick_v0.parallel_env()
    space = env.action_space("attacker_0")
    assert space.shape == (5,) and space.dtype == np.float32
    assert space.low.tolist() == [0, 0, -1, -1, -1] and space.high.tolist() == [1, 1, 1, 1, 1]
    obs_space = env.observation_space("attacker_1")
    assert obs_space.shape == (18,) and obs_space.dtype == np.float32
    assert obs_space.low[13:].tolist() == [0] * 5 and obs_space.high[13:].tolist() == [1] * 5


def _episodes(seed, n, policy="random"):
    """Observations, rewards and infos of ``n`` episodes, for comparing runs."""
    env = free_kick_v0.parallel_env()
    rng = np.random.default_rng(seed)
    team = ScriptedAttackers(env)
    trace = []
    for episode in range(n):
        obs, infos = env.reset(seed=seed + episode)
        trace.append([o.tolist() for o in obs.values()])
        while env.agents:
            actions = team(obs, infos) if policy == "scripted" else random_actions(env, rng)
            obs, rew, term, trunc, infos = env.step(actions)
            trace.append(([o.tolist() for o in obs.values()], rew, term, trunc, [i["outcome"] for i in infos.values()]))
    return trace


@pytest.mark.parametrize("policy", ["random", "scripted"])
def test_same_seed_same_episodes(policy):
    first = _episodes(7, 4, policy)
    assert first == _episodes(7, 4, policy)
    assert first != _episodes(8, 4, policy)


def test_unseeded_reset_continues_the_seeded_stream():
    a, b = free_kick_v0.parallel_env(), free_kick_v0.parallel_env()
    a.reset(seed=3)
    b.reset(seed=3)
    np.testing.assert_array_equal(a.reset()[0]["attacker_1"], b.reset()[0]["attacker_1"])


def test_observations_lie_inside_their_space():
    env = free_kick_v0.parallel_env(kick_speed_noise=0.3, kick_angle_noise=0.3)
    rng = np.random.default_rng(0)
    team = ScriptedAttackers(env)
    seen = 0
    for seed in range(40):
        obs, infos = env.reset(seed=seed)
        while env.agents:
            actions = team(obs, infos) if seed % 2 else random_actions(env, rng)
            obs, _, _, _, infos = env.step(actions)
            for agent, o in obs.items():
                assert env.observation_space(agent).contains(o), (agent, o)
                seen += 1
    assert seen > 300


def test_observations_are_the_same_world_from_each_side():
    env = free_kick_v0.parallel_env()
    obs, _ = env.reset(seed=2)
    obs, *_ = env.step({a: walk(0.5, 0.3, 0.2) for a in AGENTS})
    o0, o1 = obs["attacker_0"], obs["attacker_1"]
    np.testing.assert_array_equal(o0[0:3], o1[3:6])
    np.testing.assert_array_equal(o0[3:6], o1[0:3])
    np.testing.assert_array_equal(o0[6:], o1[6:])
    state = env.state()
    assert env.state_space.contains(state)
    np.testing.assert_array_equal(state[0:6], o0[0:6])
    assert state[10] == o0[12]  # goalkeeper y


# -- bad input --------------------------------------------------------------------------------------
def test_step_before_reset_and_after_the_end():
    env = free_kick_v0.parallel_env(max_steps=1)
    with pytest.raises(ValueError, match="reset"):
        env.step({a: walk() for a in AGENTS})
    env.reset(seed=0)
    env.step({a: walk() for a in AGENTS})
    assert env.agents == []
    with pytest.raises(ValueError, match="reset"):
        env.step({a: walk() for a in AGENTS})


@pytest.mark.parametrize(
    ("actions", "error", "match"),
    [
        ({"attacker_0": walk()}, ValueError, r"missing actions for \['attacker_1'\]"),
        ({"attacker_0": walk(), "attacker_1": walk(), "defender": walk()}, ValueError, "unknown or finished"),
        ([walk(), walk()], TypeError, "takes a dict"),
        ({"attacker_0": walk(), "attacker_1": np.zeros(4, np.float32)}, ValueError, "'attacker_1' has shape"),
        ({"attacker_0": walk(), "attacker_1": np.zeros((1, 5), np.float32)}, ValueError, "'attacker_1' has shape"),
        ({"attacker_0": walk(float("nan")), "attacker_1": walk()}, ValueError, "'attacker_0'.*finite"),
        ({"attacker_0": walk(), "attacker_1": walk(turn=float("inf"))}, ValueError, "'attacker_1'.*finite"),
        ({"attacker_0": walk(1.5), "attacker_1": walk()}, ValueError, "'attacker_0'.*outside the action space"),
        ({"attacker_0": np.array([-0.1, 0, 0, 0, 0]), "attacker_1": walk()}, ValueError, "outside the action space"),
        ({"attacker_0": "kick", "attacker_1": walk()}, TypeError, "'attacker_0' is 'kick'"),
    ],
)
def test_bad_actions_name_agent_value_and_expectation(actions, error, match):
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(error, match=match):
        env.step(actions)


def test_actions_of_busy_agents_are_still_validated():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    env.step({"attacker_0": np.array([0, 1, 0, 0, 0], np.float32), "attacker_1": walk()})
    with pytest.raises(ValueError, match="'attacker_0'"):
        env.step({"attacker_0": walk(2.0), "attacker_1": walk()})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"reward_mode": "shared"}, "reward_mode must be one of"),
        ({"credit": "kick"}, "credit must be one of"),
        ({"max_steps": 0}, "max_steps must be an integer in"),
        ({"max_steps": 32}, "max_steps must be an integer in"),
        ({"max_steps": True}, "max_steps must be an integer"),
        ({"physics_hz": 0}, "physics_hz"),
        ({"kick_contact_time": 0.015}, "not a multiple of the physics step"),
        ({"kick_contact_time": 6.0}, "after the kick's end"),
        ({"kick_steps": 0}, "kick_steps"),
        ({"walk_speed": (0.3, 0.2)}, "walk_speed must be"),
        ({"walk_speed": (0.3, -0.2, 1.0)}, r"walk_speed\[1\] must be positive"),
        ({"ball_elasticity": 1.5}, "ball_elasticity must be in"),
        ({"ball_friction": -0.8}, "ball_friction must be non-negative"),
        ({"ball_friction": float("nan")}, "ball_friction must be finite"),
        ({"kick_cone": 4.0}, "kick_cone must be in"),
        ({"ball_start": (5.0, 2.0)}, "ball_start"),
        ({"receiver_x_range": (2.0, 1.0)}, "low <= high"),
        ({"receiver_y": -3.0}, "attacker_1 would start"),
        ({"kicker_distance": 0.1}, "would put attacker_0 into the ball"),
        ({"defender_distance": 0.1}, "would put the defender into the ball"),
        ({"render_mode": "ascii"}, "render_mode must be one of"),
        ({"trace_hz": 0}, "trace_hz must be positive"),
    ],
)
def test_bad_keyword_arguments_fail_at_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        free_kick_v0.parallel_env(**kwargs)


def test_wrong_types_and_unknown_keywords():
    with pytest.raises(TypeError, match="kick_speed must be a number"):
        free_kick_v0.parallel_env(kick_speed="fast")
    with pytest.raises(TypeError):
        free_kick_v0.parallel_env(kick_sped=3.0)


@pytest.mark.parametrize(
    ("scenario", "error", "match"),
    [
        ({"bal": (1, 1)}, ValueError, r"unknown scenario key\(s\) \['bal'\]"),
        ({"ball": (1, 1, 1)}, ValueError, "expected 2 numbers"),
        ({"attacker_0": (9.0, 0.0, 0.0)}, ValueError, "robot's centre must lie"),
        ({"goalkeeper_y": 2.0}, ValueError, "between the posts"),
        ({"ball": (float("nan"), 0.0)}, ValueError, "finite"),
        ({"attacker_1": (1.7, 1.6, 0.0)}, ValueError, "attacker_1 .* and defender .* overlap"),
        ({"attacker_0": (1.1, 2.0, 0.0)}, ValueError, "attacker_0 .* overlaps the ball"),
        ([1, 2], TypeError, "'scenario' must be a dict"),
    ],
)
def test_bad_scenarios(scenario, error, match):
    env = free_kick_v0.parallel_env()
    with pytest.raises(error, match=match):
        env.reset(seed=0, options={"scenario": scenario})


def test_unknown_reset_options_are_ignored():
    env = free_kick_v0.parallel_env()
    a = env.reset(seed=0, options={"something_else": 1})[0]
    b = env.reset(seed=0)[0]
    np.testing.assert_array_equal(a["attacker_0"], b["attacker_0"])


def test_reset_layout_matches_the_spec():
    env = free_kick_v0.parallel_env()
    for seed in range(20):
        obs, infos = env.reset(seed=seed)
        o = obs["attacker_0"]
        assert o[6:10].tolist() == [1.0, 2.0, 0.0, 0.0]
        assert math.hypot(o[0] - 1.0, o[1] - 2.0) == pytest.approx(0.3, abs=1e-6)
        beta = math.atan2(o[1] - 2.0, 1.0 - o[0])
        assert -1e-6 <= beta <= math.pi / 4 + 1e-6
        assert o[2] == pytest.approx(-beta, abs=1e-6)  # facing the ball
        assert o[4] == -2.5 and 1.0 <= o[3] <= 2.0
        assert o[5] == pytest.approx(math.atan2(2.0 + 2.5, 1.0 - o[3]), abs=1e-6)
        # The defender 0.75 m from the ball toward the goal's centre, the keeper centred.
        assert math.hypot(o[10] - 1.0, o[11] - 2.0) == pytest.approx(0.75, abs=1e-6)
        assert (o[11] - 2.0) / (o[10] - 1.0) == pytest.approx(-2.0 / 3.5, abs=1e-6)
        assert o[12] == 0.0 and o[13:].tolist() == [0.0] * 5
        assert all(infos[a]["ready"] for a in AGENTS)
