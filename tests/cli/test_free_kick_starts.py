"""benchmarks/free_kick_starts.py: the start draws read back from the first observation, the per-band
table, and a replay of a trained run's validation episodes."""

import importlib.util
import math
from pathlib import Path

import pytest

from agents.cli import main as marl
from marl_envs.free_kick.env import FreeKickEnv

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "free_kick_starts.py"


@pytest.fixture(scope="module")
def starts():
    spec = importlib.util.spec_from_file_location("free_kick_starts", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("b_degrees", [0.0, 7.5, 30.0, 45.0])
def test_the_kicker_angle_is_read_back_from_the_first_observation(starts, b_degrees):
    env, b = FreeKickEnv(), math.radians(b_degrees)
    (ball_x, ball_y), r = env.ball_start, env.kicker_distance
    kicker = (ball_x - r * math.cos(b), ball_y + r * math.sin(b), -b)  # the layout's placement, facing the ball
    observations, _ = env.reset(seed=3, options={"scenario": {"attacker_0": kicker}})
    assert starts.kicker_angle(observations["attacker_0"]) == pytest.approx(b_degrees, abs=1e-3)


def test_the_band_table_counts_goals_and_names_the_other_outcomes(starts):
    rows = [(1.0, 1.2, "out"), (3.0, 1.5, "goal"), (10.0, 1.1, "defender_touch"), (45.0, 2.0, "goal")]
    table = starts.band_table({"run": rows}).splitlines()
    assert table[0].startswith("| run | b in [0, 6)° |")
    assert table[2] == "| run | 1/2 (out 1) | 0/1 (defender_touch 1) | 0/0 | 0/0 | 1/1 | 2/4 |"


def test_a_trained_run_is_replayed_on_the_validation_seeds(starts, tmp_path, capsys):
    run = tmp_path / "seed_0"
    config = Path(__file__).resolve().parents[2] / "configs" / "free_kick" / "sac_jal_efficient.yaml"
    marl(
        [
            "train",
            str(config),
            "--out",
            str(run),
            "--set",
            "train.episodes=2",
            "--set",
            "eval.every=0",
            "--progress",
            "off",
            "--no-plot",
        ]
    )
    rows = starts.replay(str(run), 3)  # from the run's eval.seed, as main() below
    assert len(rows) == 3
    for b, receiver_x, outcome in rows:
        assert 0.0 <= b <= 45.0 and 1.0 <= receiver_x <= 2.0 and outcome in starts.OUTCOMES
    capsys.readouterr()
    assert starts.main([str(run), "--episodes", "3", "--plot", str(tmp_path / "starts.png")]) == 0
    shown = capsys.readouterr().out
    row = next(line for line in shown.splitlines() if "seed_0 |" in line)
    assert row.endswith(f"| {sum(outcome == 'goal' for _, _, outcome in rows)}/3 |")  # the same 3 episodes
    assert (tmp_path / "starts.png").stat().st_size > 0


def test_a_run_of_another_env_is_refused_by_name(starts, tmp_path):
    run = tmp_path / "circle"
    marl(["train", "--out", str(run), "--set", "train.episodes=2", "--progress", "off", "--no-plot"])
    with pytest.raises(ValueError, match="not the free kick"):
        starts.replay(str(run), 1)
