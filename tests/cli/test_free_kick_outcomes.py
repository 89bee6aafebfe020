"""benchmarks/free_kick_outcomes.py: training episodes' endings cut into windows, the first goal, the
table, the plot, and what it refuses."""

import csv
import importlib.util
import sys
from pathlib import Path

import pytest

from agents.cli import main as marl

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "free_kick_outcomes.py"


@pytest.fixture(scope="module")
def outcomes():
    spec = importlib.util.spec_from_file_location("free_kick_outcomes", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    # Registered before it runs: its dataclass looks its own module up by name.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def write_run(run: Path, endings: list[str], steps: int = 3) -> Path:
    run.mkdir(parents=True)
    with (run / "episodes.csv").open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["episode", "steps", "outcome"])
        writer.writerows([episode, steps, ending] for episode, ending in enumerate(endings, start=1))
    return run


def log(outcomes_module, endings: list[str], steps: list[int] | None = None):
    return outcomes_module.EpisodeLog(endings, steps if steps is not None else [3] * len(endings))


def test_windows_are_consecutive_and_the_last_is_cut_at_the_end(outcomes):
    endings = ["timeout"] * 3 + ["out", "goal", "defender_touch", "goal"]
    cut = outcomes.windows(log(outcomes, endings, [20, 20, 20, 2, 9, 4, 11]), 3)
    assert [(w.start, w.end, w.episodes) for w in cut] == [(0, 3, 3), (3, 6, 3), (6, 7, 1)]
    assert cut[0].share("timeout") == 1.0
    assert cut[1].share("goal") == pytest.approx(1 / 3)
    assert cut[2].share("goal") == 1.0
    assert [w.mean_steps for w in cut] == [20.0, 5.0, 11.0]
    assert [(w.start, w.end) for w in outcomes.windows(log(outcomes, endings), 3, upto=4)] == [(0, 3), (3, 4)]


def test_the_first_goal_is_one_based_and_none_without_one(outcomes):
    assert outcomes.first_and_early_goals(["out", "timeout", "goal", "goal"])[0] == 3
    assert outcomes.first_and_early_goals(["out", "defender_touch"])[0] is None
    assert outcomes.first_and_early_goals(["goal", "out", "goal", "goal"], early=3) == (1, 2)


def test_the_table_gives_each_run_its_first_goal_early_goals_and_shares(outcomes):
    runs = {"a": log(outcomes, ["timeout", "timeout", "out", "goal"], [20, 20, 2, 9]), "b": log(outcomes, ["out"] * 4)}
    table = outcomes.outcome_table(runs, size=2, early=3).splitlines()
    assert table[0] == (
        "| run | episodes | first training goal | goals in the first 3 | goal % | out % | defender_touch % "
        "| keeper_touch % | timeout % | steps |"
    )
    assert table[2] == "| a | 1-2 | 4 | 0 | 0.0 | 0.0 | 0.0 | 0.0 | 100.0 | 20.0 |"
    assert table[3] == "|  | 3-4 |  |  | 50.0 | 50.0 | 0.0 | 0.0 | 0.0 | 5.5 |"
    assert table[4] == "| b | 1-2 | — | 0 | 0.0 | 100.0 | 0.0 | 0.0 | 0.0 | 3.0 |"


def test_runs_with_the_same_last_parts_keep_apart_names(outcomes, tmp_path):
    names = outcomes.run_names([str(tmp_path / "x" / "jal" / "seed_2"), str(tmp_path / "y" / "jal" / "seed_2")])
    assert names == ["x/jal/seed_2", "y/jal/seed_2"]
    assert outcomes.run_names(["runs/jal/seed_0", "runs/jal/seed_1"]) == ["jal/seed_0", "jal/seed_1"]


def test_main_prints_the_table_and_writes_the_plot(outcomes, tmp_path, capsys):
    first = write_run(tmp_path / "preset" / "seed_2", ["timeout"] * 5 + ["out"] * 5)
    second = write_run(tmp_path / "constant" / "seed_2", ["defender_touch"] * 5 + ["goal"] * 5)
    png = tmp_path / "outcomes.png"
    assert outcomes.main([str(first), str(second), "--window", "5", "--early", "10", "--plot", str(png)]) == 0
    printed = capsys.readouterr().out
    assert "| preset/seed_2 | 1-5 | — | 0 | 0.0 | 0.0 | 0.0 | 0.0 | 100.0 | 3.0 |" in printed
    assert "| constant/seed_2 | 1-5 | 6 | 5 | 0.0 | 0.0 | 100.0 | 0.0 | 0.0 | 3.0 |" in printed
    assert png.stat().st_size > 0


def test_a_real_training_run_is_read(outcomes, tmp_path):
    run = tmp_path / "seed_0"
    config = Path(__file__).resolve().parents[2] / "configs" / "free_kick" / "sac_jal_macro_budget.yaml"
    marl(["train", str(config), "--out", str(run), "--set", "train.episodes=3", "--set", "eval.every=0",
          "--progress", "off", "--no-plot"])  # fmt: skip
    episodes = outcomes.read_episodes(run)
    assert len(episodes.outcomes) == len(episodes.steps) == 3
    assert set(episodes.outcomes) <= set(outcomes.OUTCOMES)
    assert all(steps >= 1 for steps in episodes.steps)


def test_a_directory_without_an_episode_log_is_refused_by_name(outcomes, tmp_path, capsys):
    with pytest.raises(SystemExit):
        outcomes.main([str(tmp_path)])
    assert f"{tmp_path}: no episodes.csv" in capsys.readouterr().err


@pytest.mark.parametrize(("header", "missing"), [("episode,steps", "outcome"), ("episode,outcome", "steps")])
def test_a_log_without_outcomes_or_lengths_is_refused(outcomes, tmp_path, header, missing):
    (tmp_path / "episodes.csv").write_text(f"{header}\n1,3\n")
    with pytest.raises(ValueError, match=f"no '{missing}' column"):
        outcomes.read_episodes(tmp_path)


@pytest.mark.parametrize("flag", ["--window", "--early", "--upto"])
def test_a_non_positive_count_is_refused_by_flag(outcomes, tmp_path, capsys, flag):
    run = write_run(tmp_path / "seed_0", ["out"])
    with pytest.raises(SystemExit):
        outcomes.main([str(run), flag, "0"])
    assert f"{flag} 0: expected a positive number of episodes" in capsys.readouterr().err
