"""`marl reproduce ddpg` end to end on a tiny budget: runs, resume, table, curves and trajectory plots."""

import json

import pytest

from agents.cli import main
from agents.config import ConfigError
from agents.experiments.ddpg import PAPER, best_run, load_config
from agents.experiments.free_kick_validation import RunValidation

TINY = [
    "seeds=[0,1]",
    "episodes=4",
    "jobs=1",
    "checkpoint_every=2",
    "return_window=2",
    "run_overrides=[eval.every=2, eval.episodes=2, 'learners.*.config.batch_size=32', "
    "'learners.*.config.learning_starts=32', 'learners.*.config.buffer_size=1000']",
]


def test_reproduce_ddpg_runs_every_seed_and_writes_table_curves_and_trajectories(tmp_path, capsys):
    out = tmp_path / "repro"
    argv = ["reproduce", "ddpg", "--out", str(out)] + [arg for item in TINY for arg in ("--set", item)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| IL | 2 x 4 | 0/2 |" in printed and "| JAL | 2 x 4 |" in printed
    results = json.loads((out / "results.json").read_text())
    assert set(results["runs"]) == {"il/seed_0", "il/seed_1", "jal/seed_0", "jal/seed_1"}
    for run in results["runs"].values():
        assert [episode for episode, _ in run["goal_rates"]] == [2, 4]
    jal = results["approaches"]["jal"]
    assert jal["runs"] == 2 and sum(jal["final_outcomes"].values()) == 2 * 50  # final policies, team reward
    assert results["runs"]["il/seed_0"]["final_team_validation"]["return_kind"] == "team"
    for name in ("table.md", "goal_rate.png", "training_return.png", "trajectory_il.png", "trajectory_jal.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "il" / "seed_0" / "checkpoints" / "ep_00000004.ckpt").exists()
    # a larger budget resumes the runs that are there instead of starting over
    more = [*TINY[:1], "episodes=6", *TINY[2:]]
    argv = ["reproduce", "ddpg", "--out", str(out), "--no-plots"] + [arg for item in more for arg in ("--set", item)]
    assert main(argv) == 0
    assert "2 new" in capsys.readouterr().out
    results = json.loads((out / "results.json").read_text())
    assert [e for e, _ in results["runs"]["jal/seed_1"]["goal_rates"]] == [2, 4, 6]


def test_best_run_prefers_success_then_goal_rate():
    def verdict(success, final, best, converged, final_return=0.0):
        return RunValidation(success, converged, final, best, None, 10, 2000, final_return)

    runs = {0: verdict(False, 0.4, 0.6, None), 1: verdict(True, 1.0, 1.0, 1800), 2: verdict(True, 1.0, 1.0, 1200)}
    assert best_run(runs) == 2  # both perfect: the earlier convergence
    assert best_run({0: verdict(False, 0.0, 0.0, None), 3: verdict(False, 0.1, 0.1, None)}) == 3
    no_goals = {0: verdict(False, 0.0, 0.0, None, 1.0), 1: verdict(False, 0.0, 0.0, None, 3.5)}
    assert best_run(no_goals) == 1  # nobody scores: the highest return
    assert best_run({}) is None
    assert PAPER["il"]["successes"] == 2 and PAPER["jal"]["successes"] == 6


def test_reproduce_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="approaches"):
        load_config(None, ["approaches=[vdn]"])
    with pytest.raises(ConfigError, match="seeds"):
        load_config(None, ["seeds=[1,1]"])
    with pytest.raises(ConfigError, match=r"episodes: expected a value >= 1"):
        load_config(None, ["episodes=0"])
    with pytest.raises(ConfigError, match="unknown key"):
        load_config(None, ["budget=5"])
