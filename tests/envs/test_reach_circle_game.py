"""reach_circle_v0 plays the paper's game: navigation around the other robot, the scripted players, the
latency signature (a faking attacker beats a blocker only with latency) and the ``scripted`` learner type."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from agents.cli import main
from agents.config import load_run_config, run_config_from_dict
from agents.trainer import Runner
from marl_envs import free_kick_v0, reach_circle_v0
from marl_envs.core.motion import HolonomicNavigator
from marl_envs.reach_circle.scripted import POLICIES, play_matchup, policy

ATTACKER, DEFENDER = "attacker", "defender"
CLEARANCE = 2 * 0.09 + 0.05


# -- navigation ---------------------------------------------------------------------------------------
def drive(navigator: HolonomicNavigator, start, target, obstacle, seconds: float = 3.0, dt: float = 1 / 30):
    """Integrate a point robot under the navigator's commands; returns its path."""
    (px, py), (vx, vy) = start, (0.0, 0.0)
    path = [(px, py)]
    for _ in range(int(seconds / dt)):
        vx, vy = navigator.command_one(px, py, vx, vy, *target, dt, *obstacle)
        px, py = px + vx * dt, py + vy * dt
        path.append((px, py))
    return path


INSIDE = [(0.05, 0.0), (0.0, 0.0), (0.0, 0.2), (-0.2, 0.05), (0.1, -0.15)]


def edge_point(target, robot):
    """The inflated disc's edge point nearest ``target`` (obstacle at the origin; toward the robot when
    the target is the disc's very centre)."""
    wx, wy = target if math.hypot(*target) > 0 else robot
    norm = math.hypot(wx, wy)
    return CLEARANCE * wx / norm, CLEARANCE * wy / norm


@pytest.mark.parametrize("target", INSIDE)
def test_a_target_inside_the_inflated_disc_is_headed_for_around_the_disc_never_through_it(target):
    """From anywhere outside the disc, the heading leads to the disc's edge point nearest the target
    along a ray that does not cut into the disc: straight where that is clear, else along a tangent."""
    navigator = HolonomicNavigator(2.0, 3.0, CLEARANCE)
    rng = np.random.default_rng(1)
    for _ in range(300):
        angle, radius = rng.uniform(-math.pi, math.pi), rng.uniform(CLEARANCE * 1.05, 1.5)
        robot = (radius * math.cos(angle), radius * math.sin(angle))
        hx, hy = navigator.heading(*robot, *target, obstacles=[(0.0, 0.0)])
        norm = math.hypot(hx, hy)
        reach = math.dist(robot, edge_point(target, robot))
        # Closest approach to the obstacle's centre of the ray robot + s * heading, 0 <= s <= reach.
        s = min(max(-(robot[0] * hx + robot[1] * hy) / norm, 0.0), reach)
        closest = math.hypot(robot[0] + s * hx / norm, robot[1] + s * hy / norm)
        assert closest >= CLEARANCE * (1 - 1e-9), (robot, target, closest)


@pytest.mark.parametrize("target", INSIDE)
def test_a_robot_sent_inside_the_disc_goes_around_it_and_stops_at_its_edge(target):
    """Driven (slowly enough for its acceleration to follow the tangent), the robot never cuts into the
    disc and comes to rest at the edge point nearest the target; the old rule drove straight at it."""
    navigator = HolonomicNavigator(0.5, 3.0, CLEARANCE)
    start = (-1.0, 0.3)
    path = drive(navigator, start, target, (0.0, 0.0), seconds=6.0, dt=1 / 240)
    assert min(math.hypot(*p) for p in path) > CLEARANCE - 0.005
    if math.hypot(*target) > 0:
        assert math.dist(path[-1], edge_point(target, start)) < 0.005
    else:
        assert math.hypot(*path[-1]) == pytest.approx(CLEARANCE, abs=0.005)


def test_a_target_just_outside_the_disc_is_reached_around_it():
    navigator = HolonomicNavigator(0.5, 3.0, CLEARANCE)
    target = (CLEARANCE + 0.02, 0.0)
    path = drive(navigator, (-1.0, 0.0), target, (0.0, 0.0), seconds=8.0, dt=1 / 240)
    assert min(math.hypot(*p) for p in path) > CLEARANCE - 0.005
    assert math.dist(path[-1], target) < 0.005


def test_the_general_and_the_one_obstacle_commands_agree():
    navigator = HolonomicNavigator(2.0, 3.0, CLEARANCE)
    rng = np.random.default_rng(0)
    for _ in range(500):
        p, v, t, o = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        if rng.random() < 0.3:
            t = o + rng.uniform(-CLEARANCE, CLEARANCE, 2) / 2  # inside the disc
        one = navigator.command_one(*p, *v, *t, 0.01, *o)
        general = navigator.command(*p, *v, *t, 0.01, obstacles=[tuple(o)])
        assert one == pytest.approx(general, abs=1e-12)


# -- scripted players ---------------------------------------------------------------------------------
def matchup(attacker: str, defender: str, latency: float, episodes: int = 300) -> float:
    """The attacker's mean discounted reward (0.8 per second) over seeded episodes."""
    return play_matchup(attacker, defender, episodes, latency=latency).mean


def test_latency_is_what_lets_a_faking_attacker_beat_the_blocker():
    assert matchup("feint", "block", 0.1) >= 0.5
    assert matchup("feint", "block", 0.0) <= 0.1


def test_the_game_is_not_degenerate():
    random_v_random = matchup("random", "random", 0.1)
    assert 0.55 <= random_v_random <= 0.75
    assert matchup("centre", "random", 0.1) > random_v_random
    # A learner needs some reward to start from: random play scores now and then against the blocker.
    assert matchup("random", "block", 0.1, episodes=1000) > 0.0


def test_policies_name_their_roles():
    assert set(POLICIES) == {"random", "centre", "block", "feint", "lead"}
    assert POLICIES["feint"].agents == (ATTACKER,) and POLICIES["lead"].agents == (DEFENDER,)
    for spec in POLICIES.values():
        assert spec.summary, f"{spec.name} has no docstring"


def test_a_policy_sees_only_its_own_observation_in_either_mode():
    rotated, world = reach_circle_v0.parallel_env(), reach_circle_v0.parallel_env(obs_mode="global")
    obs_r, _ = rotated.reset(seed=4)
    obs_g, _ = world.reset(seed=4)
    for name in ("centre", "feint"):
        assert policy(name)(obs_r[ATTACKER]) == policy(name)(obs_g[ATTACKER])
    assert policy("lead")(obs_r[DEFENDER]) == policy("lead")(obs_g[DEFENDER])
    draws = [policy("random", seed=7)(obs_r[ATTACKER]) for _ in range(3)]
    assert len(set(draws)) == 1  # the same seed, the same first draw


def test_continuous_policies_name_the_same_points():
    env = reach_circle_v0.parallel_env(continuous_actions=True)
    obs, _ = env.reset(seed=0)
    action = policy("feint", env=env)(obs[ATTACKER])
    assert action.dtype == np.float32 and env.action_space(ATTACKER).contains(action)
    assert action[0] == pytest.approx((policy("feint")(obs[ATTACKER]) - 3) / 3)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"name": "dash"}, r"unknown reach_circle scripted policy 'dash'.*'block'.*'feint'"),
        ({"name": "block", "agent": ATTACKER}, r"'block' plays defender, not 'attacker'.*\['centre', 'feint'"),
        ({"name": "feint", "agent": DEFENDER}, r"'feint' plays attacker, not 'defender'"),
        ({"name": "feint", "circle_action": 4}, r"circle_action must be 1, 2 or 3"),
        ({"name": "lead", "lead_time": -1}, r"lead_time must be a non-negative"),
    ],
)
def test_bad_policy_requests_are_refused_by_name(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        policy(**kwargs)


# -- the scripted learner type ------------------------------------------------------------------------
def circle_config(attacker: dict, defender: dict, **train) -> dict:
    return {
        "name": "scripted_test",
        "seed": 0,
        "env": {"id": "reach_circle", "kwargs": {}},
        "learners": {
            "attacker": {"agents": [ATTACKER], **attacker},
            "defender": {"agents": [DEFENDER], **defender},
        },
        "train": {"episodes": 50, "reward_at": "end", **train},
        "checkpoint": {"every": 0},
    }


def test_a_scripted_learner_plays_its_policy_through_the_trainer():
    config = run_config_from_dict(
        circle_config(
            {"type": "scripted", "config": {"policy": "feint"}}, {"type": "scripted", "config": {"policy": "block"}}
        ),
        "<test>",
    )
    runner = Runner(config)
    env = reach_circle_v0.parallel_env()
    direct = policy("feint", agent=ATTACKER, env=env)
    observations, _ = runner.env.reset(seed=3)
    env.reset(seed=3)
    attacker = runner.learner("attacker")
    attacker.start_episode([ATTACKER])
    assert attacker.act(ATTACKER, observations[ATTACKER]) == direct(observations[ATTACKER])
    assert attacker.state_dict() == {"policy": "feint"}


@pytest.mark.parametrize(
    ("config", "pattern"),
    [
        (circle_config({"type": "scripted", "config": {"policy": "dash"}}, {"type": "random"}), r"'dash'.*'feint'"),
        (circle_config({"type": "scripted", "config": {"policy": "block"}}, {"type": "random"}), r"plays defender"),
    ],
)
def test_bad_scripted_learners_are_refused_naming_what_exists(config, pattern):
    with pytest.raises(ValueError, match=r"learners\.attacker\.config\.policy: .*" + pattern):
        Runner(run_config_from_dict(config, "<test>"))


def test_a_scripted_learner_in_an_env_without_scripted_policies_is_refused():
    config = {
        "name": "mpe",
        "env": {"id": "mpe2.simple_spread_v3:parallel_env", "kwargs": {"max_cycles": 5}},
        "learners": {
            "team": {"type": "scripted", "agents": ["agent_0", "agent_1", "agent_2"], "config": {"policy": "block"}}
        },
        "train": {"episodes": 1},
        "checkpoint": {"every": 0},
    }
    with pytest.raises(ValueError, match=r"has no scripted policies; envs with them: \['reach_circle', 'free_kick'\]"):
        Runner(run_config_from_dict(config, "<test>"))


def test_the_free_kick_scripted_team_plays_through_the_trainer():
    config = {
        "name": "free_kick_scripted",
        "env": {"id": "free_kick", "kwargs": {}},
        "learners": {
            "team": {"type": "scripted", "agents": ["attacker_0", "attacker_1"], "config": {"policy": "pass"}}
        },
        "train": {"episodes": 1},
        "checkpoint": {"every": 0},
    }
    runner = Runner(run_config_from_dict(config, "<test>"))
    env = free_kick_v0.parallel_env()
    team = free_kick_v0.ScriptedAttackers(env, tactic="pass")
    observations, _ = runner.env.reset(seed=2)
    env.reset(seed=2)
    learner = runner.learner("team")
    for agent in ("attacker_0", "attacker_1"):
        np.testing.assert_array_equal(learner.act(agent, observations[agent]), team.act(observations[agent]))
    joint = dict(config, learners={"team": {**config["learners"]["team"], "joint": True}})
    joint_learner = Runner(run_config_from_dict(joint, "<test>")).learner("team")
    np.testing.assert_array_equal(
        joint_learner.act("team", observations["attacker_0"]), team.joint_action(observations["attacker_0"])
    )


# -- learners find the fake ---------------------------------------------------------------------------
def test_grawolf_finds_the_fake_against_the_blocker_and_challenge_finds_it_again(tmp_path):
    """The paper's 4000 trials against the scripted blocker: GraWoLF's attacker learns to beat it, and
    ``marl challenge`` (a fresh attacker against the frozen scripted defender) finds the same fake."""
    run_dir = tmp_path / "vs_block"
    args = ["train", "configs/reach_circle/grawolf_vs_block.yaml", "--out", str(run_dir), "--progress", "off"]
    assert main([*args, "--no-plot", "--set", "eval.episodes=200"]) == 0
    config = load_run_config("configs/reach_circle/grawolf_vs_block.yaml")
    assert config.learners["defender"].type == "scripted"
    last_eval = (run_dir / "evaluations.csv").read_text().splitlines()[-1].split(",")
    header = (run_dir / "evaluations.csv").read_text().splitlines()[0].split(",")
    assert float(last_eval[header.index("discounted/attacker/mean")]) >= 0.4
    challenge = ["challenge", str(run_dir), "--challenger", "attacker", "--eval-episodes", "200"]
    assert main([*challenge, "--out", str(tmp_path / "challenger"), "--progress", "off"]) == 0
    result = json.loads((tmp_path / "challenger" / "challenge.json").read_text())
    assert result["discounted/attacker/mean"] >= 0.4


def test_evaluate_and_challenge_take_scripted_players_from_the_command_line(tmp_path, capsys):
    """`--scripted attacker=feint` measures a learned defender's exploitability; `--scripted defender=block`
    trains a challenger against the scripted blocker instead of the run's defender."""
    run_dir = tmp_path / "selfplay"
    tiny = ["--set", "train.episodes=20", "--set", "checkpoint.every=10", "--progress", "off", "--no-plot"]
    assert main(["train", *tiny, "--out", str(run_dir)]) == 0
    out = tmp_path / "feint.json"
    assert main(["evaluate", str(run_dir), "--scripted", "attacker=feint", "--episodes", "20", "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["scripted"] == {"attacker": "feint"} and 0.0 <= summary["discounted/attacker/mean"] <= 1.0
    challenge = ["challenge", str(run_dir), "--challenger", "attacker", "--scripted", "defender=block"]
    assert main([*challenge, "--episodes", "10", "--eval-episodes", "10", "--progress", "off"]) == 0
    assert "challengers" in capsys.readouterr().out
    assert main(["evaluate", str(run_dir), "--scripted", "attacker"]) == 2
    assert "--scripted 'attacker': expected NAME=POLICY" in capsys.readouterr().err
    assert main(["evaluate", str(run_dir), "--scripted", "attacker=block", "--episodes", "2"]) == 2
    assert "'block' plays defender, not 'attacker'" in capsys.readouterr().err
