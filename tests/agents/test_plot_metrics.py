"""Each task's key metrics in the progress line and in `marl plot` (issue 16)."""

import io

import pytest

from agents.cli import main
from agents.config import run_config_from_dict
from agents.trainer import Trainer


def _train(tmp_path, config):
    stream = io.StringIO()
    Trainer(run_config_from_dict(config, "<test>"), tmp_path / config["name"], progress="lines", stream=stream).run()
    return tmp_path / config["name"], stream.getvalue()


def free_kick_run(tmp_path):
    team = {"type": "scripted", "agents": ["attacker_0", "attacker_1"], "joint": True, "config": {"policy": "pass"}}
    config = {
        "name": "free_kick",
        "env": {"id": "free_kick", "kwargs": {}},
        "learners": {"team": team},
        "train": {"episodes": 2},
        "eval": {"every": 2, "episodes": 2},
        "checkpoint": {"every": 0},
    }
    return _train(tmp_path, config)


def circle_run(tmp_path):
    random = {"type": "random", "config": {"gamma": 0.8, "time_unit": "seconds"}}
    config = {
        "name": "circle",
        "env": {"id": "reach_circle", "kwargs": {}},
        "learners": {"attacker": {**random, "agents": ["attacker"]}, "defender": {**random, "agents": ["defender"]}},
        "train": {"episodes": 3, "reward_at": "end"},
        "eval": {"every": 3, "episodes": 2},
        "checkpoint": {"every": 0},
    }
    return _train(tmp_path, config)


def test_free_kick_progress_shows_one_team_return_and_the_validation_goal_rate(tmp_path):
    _, text = free_kick_run(tmp_path)
    line = text.strip().splitlines()[-1]
    assert "team discounted " in line and "validation goal rate 1.00" in line  # the scripted team scores
    assert "attacker_0" not in line and "attacker_1" not in line  # one entry per learner, not per agent


def test_circle_progress_shows_the_attackers_discounted_reward(tmp_path):
    _, text = circle_run(tmp_path)
    line = text.strip().splitlines()[-1]
    assert "attacker discounted " in line and ", eval " in line and "goal rate" not in line


def test_free_kick_plot_has_one_line_per_learner_the_goal_rate_and_references(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from agents.plots import learning_curve_figure, legend_labels

    run_dir, _ = free_kick_run(tmp_path)
    fig, _, _ = learning_curve_figure(run_dir, window=10)
    returns, goals = legend_labels(fig)
    assert returns == [
        "team (scripted JAL), mean of 10",
        "team (scripted JAL), evaluation",
        "scripted team (10.17)",
        "random play (0.64)",
    ]
    assert goals == ["validation goal rate", "scripted team (1.00)", "random play (0.00)"]
    dashed = [line.get_ydata()[0] for line in fig.axes[1].lines if line.get_linestyle() == "--"]
    assert dashed == [1.0, 0.0]
    assert main(["plot", str(run_dir), "--window", "10"]) == 0
    assert (run_dir / "plots" / "learning_curve.png").stat().st_size > 10_000
    assert "learning_curve.png" in capsys.readouterr().out


def test_circle_plot_labels_learners_and_draws_random_v_random(tmp_path):
    pytest.importorskip("matplotlib")
    from agents.plots import CIRCLE_RANDOM_ATTACKER, learning_curve_figure, legend_labels

    run_dir, _ = circle_run(tmp_path)
    fig, episodes, _ = learning_curve_figure(run_dir, window=2)
    assert episodes == [1, 2, 3] and len(fig.axes) == 1  # no outcome panel for the circle task
    [labels] = legend_labels(fig)
    assert labels == [
        "attacker (random), mean of 2",
        "attacker (random), evaluation",
        "defender (random), mean of 2",
        "defender (random), evaluation",
        "random v random attacker (0.626)",
    ]
    dashed = [line.get_ydata()[0] for line in fig.axes[0].lines if line.get_linestyle() == "--"]
    assert dashed == [CIRCLE_RANDOM_ATTACKER]


def test_a_shared_learner_over_two_attackers_is_one_entry_and_one_line(tmp_path):
    pytest.importorskip("matplotlib")
    from agents.plots import learning_curve_figure, legend_labels

    team = {"type": "scripted", "agents": ["attacker_0", "attacker_1"], "config": {"policy": "pass"}}
    config = {
        "name": "shared",
        "env": {"id": "free_kick", "kwargs": {"reward_mode": "team"}},
        "learners": {"shared": team},
        "train": {"episodes": 2},
        "checkpoint": {"every": 0},
    }
    run_dir, text = _train(tmp_path, config)
    assert text.strip().splitlines()[-1].count(" discounted ") == 1
    fig, _, _ = learning_curve_figure(run_dir, window=10)
    assert legend_labels(fig) == [["shared (scripted), mean of 10", "scripted team (10.17)", "random play (0.64)"]]
