"""The start curriculum: valid receiver starts, the config's checks, training-only use, exact resume."""

import csv

import numpy as np
import pytest

from agents.config import ConfigError, load_run_config
from agents.curriculum import StartCurriculum
from agents.trainer import Trainer
from marl_envs.free_kick import FreeKickEnv
from marl_envs.free_kick.curriculum import (
    RECEIVER_DISTANCE,
    SMALL_KICKER_ANGLE,
    receiver_start,
    small_kicker_angle_start,
)
from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1


def random_free_kick(episodes: int = 12, share: float = 0.5, curriculum: str = "free_kick_receiver") -> dict:
    return {
        "name": "curriculum_test",
        "seed": 3,
        "env": {"id": "free_kick", "kwargs": {"reward_mode": "team"}},
        "learners": {"team": {"type": "random", "agents": ["attacker_0", "attacker_1"]}},
        "train": {"episodes": episodes, "progress": "off", "curriculum": curriculum, "curriculum_share": share},
        "eval": {"every": 4, "episodes": 3},
        "checkpoint": {"every": 4},
    }


def test_receiver_starts_are_valid_scenarios_on_the_receivers_side():
    env = FreeKickEnv()
    rolling = 0
    for k in range(300):
        scenario = receiver_start(np.random.default_rng(k), env)
        env.reset(seed=k, options={"scenario": scenario})  # the env's own checks accept it
        ball, receiver = np.array(scenario["ball"]), np.array(scenario[ATTACKER_1][:2])
        assert ball[1] < 0.5
        if "ball_velocity" in scenario:
            rolling += 1
            velocity = np.array(scenario["ball_velocity"])
            assert velocity @ (receiver - ball) > 0  # rolling toward attacker_1
        else:
            assert RECEIVER_DISTANCE[0] - 1e-9 <= np.linalg.norm(receiver - ball) <= RECEIVER_DISTANCE[1] + 1e-9
        state = env.state()
        np.testing.assert_allclose(state[3:5], receiver, atol=1e-6)
    assert 60 < rolling < 240


def test_small_kicker_angle_starts_are_the_papers_starts_below_12_degrees():
    env = FreeKickEnv()
    angles = []
    for k in range(300):
        scenario = small_kicker_angle_start(np.random.default_rng(k), env)
        assert set(scenario) == {ATTACKER_0}  # everyone else is the env's own draw
        own, _ = env.reset(seed=k)
        observations, _ = env.reset(seed=k, options={"scenario": scenario})
        kicker, ball = observations[ATTACKER_0][0:3], observations[ATTACKER_0][6:8]
        offset = kicker[:2] - ball
        assert np.linalg.norm(offset) == pytest.approx(0.3, abs=1e-6)
        angle = np.arctan2(offset[1], -offset[0])  # b of the env's start rule ball + 0.3 (-cos b, sin b)
        assert kicker[2] == pytest.approx(np.arctan2(-offset[1], -offset[0]), abs=1e-6)  # facing the ball
        angles.append(angle)
        # attacker_1, the ball, the defender and the goalkeeper start where the env's own draw puts them
        np.testing.assert_array_equal(observations[ATTACKER_0][3:], own[ATTACKER_0][3:])
    angles = np.array(angles)
    assert angles.min() >= 0.0 and angles.max() < SMALL_KICKER_ANGLE
    assert angles.min() < 0.05 * SMALL_KICKER_ANGLE and angles.max() > 0.95 * SMALL_KICKER_ANGLE


def test_options_come_from_the_episode_seed_and_the_share():
    env = FreeKickEnv()
    curriculum = StartCurriculum("free_kick_receiver", 0.25, env)
    drawn = [curriculum.options(seed) for seed in range(400)]
    assert drawn == [curriculum.options(seed) for seed in range(400)]
    share = sum(d is not None for d in drawn) / 400
    assert 0.18 < share < 0.32
    assert StartCurriculum("none", 0.0, env).options(5) is None


@pytest.mark.parametrize(
    "name,share,message",
    [
        ("none", 0.5, r"train.curriculum_share=0.5 needs a train.curriculum"),
        ("free_kick_receiver", 0.0, r"train.curriculum='free_kick_receiver' needs a positive train.curriculum_share"),
    ],
)
def test_a_share_without_a_curriculum_or_the_reverse_is_refused(name, share, message):
    with pytest.raises(ConfigError, match=message):
        Trainer(load_run_config(data=random_free_kick(share=share, curriculum=name)), progress=False)
    with pytest.raises(ConfigError, match="curriculum"):
        load_run_config(data=random_free_kick(curriculum="receiver"))
    with pytest.raises(ConfigError, match="curriculum_share"):
        load_run_config(data=random_free_kick(share=1.5))


def test_only_training_episodes_get_the_curriculum_and_resume_is_exact(tmp_path, monkeypatch):
    config = load_run_config(data=random_free_kick())
    trainer = Trainer(config, tmp_path / "whole", progress=False)
    seen = []
    reset = trainer.runner.env.reset

    def spy(seed=None, options=None):
        seen.append((trainer.evaluating, options is not None))
        return reset(seed=seed, options=options)

    trainer.evaluating = False
    evaluate_now = trainer.evaluate_now

    def evaluating():
        trainer.evaluating = True
        try:
            return evaluate_now()
        finally:
            trainer.evaluating = False

    monkeypatch.setattr(trainer.runner.env, "reset", spy)
    monkeypatch.setattr(trainer, "evaluate_now", evaluating)
    whole = trainer.run()
    assert not any(options for evaluating, options in seen if evaluating)
    assert any(options for evaluating, options in seen if not evaluating)
    with open(tmp_path / "whole" / "episodes.csv") as f:
        starts = [row["start"] for row in csv.DictReader(f)]
    assert set(starts) == {"env", "free_kick_receiver"}
    Trainer(load_run_config(data=random_free_kick(episodes=6)), tmp_path / "resumed", progress=False).run()
    resumed = Trainer.resume(tmp_path / "resumed", episodes=12, progress=False).run()
    assert resumed.history == whole.history


def test_the_small_kicker_angle_curriculum_trains_from_those_starts_only(tmp_path, monkeypatch):
    config = load_run_config(data=random_free_kick(episodes=8, share=1.0, curriculum="free_kick_small_kicker_angle"))
    trainer = Trainer(config, tmp_path / "run", progress=False)
    trainer.config.eval.every = 0
    angles = []
    reset = trainer.runner.env.reset

    def spy(seed=None, options=None):
        observations, infos = reset(seed=seed, options=options)
        kicker, ball = observations[ATTACKER_0][0:2], observations[ATTACKER_0][6:8]
        angles.append(np.arctan2(kicker[1] - ball[1], ball[0] - kicker[0]))
        return observations, infos

    monkeypatch.setattr(trainer.runner.env, "reset", spy)
    trainer.run()
    with open(tmp_path / "run" / "episodes.csv") as f:
        assert {row["start"] for row in csv.DictReader(f)} == {"free_kick_small_kicker_angle"}
    assert len(angles) == 8 and all(0.0 <= angle < SMALL_KICKER_ANGLE for angle in angles)
