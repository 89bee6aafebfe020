"""benchmarks/free_kick_clock.py: the clock written into an observation, a policy that kicks by the
clock found out, and a policy without the clock found clock-free."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import agents
from agents.cli import main as marl

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "free_kick_clock.py"
CONFIG = ROOT / "configs" / "free_kick" / "sac_jal_macro_budget.yaml"


@pytest.fixture(scope="module")
def clock():
    spec = importlib.util.spec_from_file_location("free_kick_clock", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def train(run: Path, *overrides: str) -> None:
    options = ["--set", "train.episodes=2", "--set", "eval.every=0", "--progress", "off", "--no-plot"]
    marl(["train", str(CONFIG), "--out", str(run), *options, *[x for o in overrides for x in ("--set", o)]])


def test_the_clock_is_written_as_five_bits_most_significant_first(clock):
    obs = np.arange(18, dtype=np.float32)
    changed = clock.with_clock(obs, 11)
    np.testing.assert_array_equal(changed[13:], [0, 1, 0, 1, 1])
    np.testing.assert_array_equal(changed[:13], obs[:13])
    assert obs[13] == 13  # the observation itself is left alone


def test_a_policy_that_kicks_by_the_clock_is_found_out(clock, tmp_path):
    run = tmp_path / "seed_0"
    train(run)
    policies = agents.load(run)
    (slot,) = policies.runner.slots

    def kick_at_one_second(team, observation, explore):
        kick = np.array([0, 1, 0, 0, 0], np.float32)
        walk = np.array([1, 0, 0, 0, 0], np.float32)  # standing still: the ball stays on its spot
        return np.concatenate([kick if list(observation[13:]) == [0, 0, 0, 0, 1] else walk, walk])

    slot.learner.act = kick_at_one_second
    rows = clock.decisions(policies, 2, seed=1000000)
    # Each episode: a walk at 0 s (a kick at 1 s), then the kick at 1 s (a walk at 0 or 2 s); the ball
    # leaves its spot with the kick, so lining up ends there.
    assert [(second, kicked, keyed) for _, second, kicked, keyed in rows] == [(0, False, True), (1, True, True)] * 2
    hard = sum(b < clock.HARD_ANGLE for b, *_ in rows) // 2  # episodes from the starts below 12°
    easy = 2 - hard
    row = clock.table({"run": rows}).splitlines()[2]
    each = [f"{2 * n} | {n} ({n}) | {n} ({n})" for n in (hard, easy)]  # every decision clock-keyed
    assert row == f"| run | {each[0]} | {each[1]} |"


def test_a_policy_without_the_clock_never_depends_on_it(clock, tmp_path):
    run = tmp_path / "seed_0"
    train(run, "learners.team.config.observation_features=free_kick_no_time")
    rows = clock.replay(str(run), 2)
    assert rows and not any(keyed for *_, keyed in rows)


def test_a_run_of_another_env_is_refused_by_name(clock, tmp_path):
    run = tmp_path / "circle"
    marl(["train", "--out", str(run), "--set", "train.episodes=2", "--progress", "off", "--no-plot"])
    with pytest.raises(ValueError, match="not the free kick"):
        clock.replay(str(run), 1)
