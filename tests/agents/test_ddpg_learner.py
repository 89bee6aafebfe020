"""The DDPG learner through the trainer: IL and JAL wiring, determinism, exact resume, config errors.

These run on mpe2's continuous-action ``simple_spread`` (three agents), with small networks and batches
so that each test takes a second or two; the free-kick specifics are in ``test_ddpg_free_kick.py``.
"""

import json

import numpy as np
import pytest
import torch
from gymnasium import spaces

from agents.base import LearnerSpec, Transition
from agents.config import ConfigError, load_run_config
from agents.ddpg import Config, DDPGLearner, build
from agents.trainer import Runner, Trainer

SMALL = {
    "hidden_sizes": [16, 16],
    "batch_size": 32,
    "learning_starts": 32,
    "buffer_size": 500,
    "exploration": "gaussian",
    "updates_per_episode": 2,
}


def mpe_config(joint: bool = False, episodes: int = 6, seed: int = 0, **learner) -> dict:
    return {
        "name": "ddpg_test",
        "seed": seed,
        "env": {"id": "mpe2.simple_spread_v3:parallel_env", "kwargs": {"continuous_actions": True, "max_cycles": 10}},
        "learners": {
            "ddpg": {
                "type": "ddpg",
                "agents": ["agent_0", "agent_1", "agent_2"],
                "joint": joint,
                "config": {**SMALL, **learner},
            }
        },
        "train": {"episodes": episodes, "progress": "off"},
        "eval": {"every": 3, "episodes": 2},
        "checkpoint": {"every": 3},
    }


def test_il_shares_one_learner_and_fills_its_buffer_from_every_agent():
    runner = Runner(load_run_config(data=mpe_config()))
    learner = runner.learner("ddpg")
    assert isinstance(learner, DDPGLearner) and learner.action_size == 5 and learner.obs_size == 18
    runner.play(seed=1, learn=True)
    assert len(learner.buffer) == 3 * 10  # 10 steps, a transition per agent per step
    rows = learner.buffer.storage[:30]
    obs = rows[:, learner.buffer.obs_columns]
    # each step's three rows are the three agents' own views (their own velocity and position first)
    assert not torch.equal(obs[0], obs[1]) and not torch.equal(obs[1], obs[2])
    assert rows[9 * 3 :, learner.buffer.truncated_column].tolist() == [1.0, 1.0, 1.0]  # max_cycles: truncation
    assert rows[:, learner.buffer.terminated_column].sum() == 0


def test_jal_is_one_learner_over_the_joint_action():
    runner = Runner(load_run_config(data=mpe_config(joint=True)))
    learner = runner.learner("ddpg")
    assert learner.action_size == 15 and learner.obs_size == 54  # concatenated views by default
    assert learner.agents == ("ddpg",)
    runner.play(seed=1, learn=True)
    assert len(learner.buffer) == 10  # one transition per team decision


def test_same_seed_gives_the_same_learning_curve_and_another_seed_does_not():
    def curve(seed: int) -> list:
        result = Trainer(load_run_config(data=mpe_config(seed=seed)), progress=False).run()
        return [(row["kind"], row.get("ddpg/critic_loss"), row.get("return/agent_0/mean")) for row in result.history]

    first = curve(0)
    assert any(loss is not None for _, loss, _ in first)  # updates did happen
    assert curve(0) == first
    assert curve(1) != first


@pytest.mark.parametrize("impl", ["fused", "autograd"])
def test_save_load_and_resume_reproduce_training_exactly(tmp_path, impl):
    config = mpe_config(episodes=6, update_impl=impl)
    whole = Trainer(load_run_config(data=config), tmp_path / "whole", progress=False).run()
    half = mpe_config(episodes=3, update_impl=impl)
    Trainer(load_run_config(data=half), tmp_path / "resumed", progress=False).run()
    resumed = Trainer.resume(tmp_path / "resumed", episodes=6, progress=False).run()
    assert resumed.history == whole.history
    assert (tmp_path / "whole" / "metrics.jsonl").read_text() == (tmp_path / "resumed" / "metrics.jsonl").read_text()
    # and the learner states are bit-identical
    a = Trainer.resume(tmp_path / "whole", progress=False).runner.learner("ddpg").state_dict()
    b = Trainer.resume(tmp_path / "resumed", progress=False).runner.learner("ddpg").state_dict()
    for name in ("actor", "critic", "target_actor", "target_critic"):
        for key in a[name]:
            assert torch.equal(a[name][key], b[name][key])
    assert torch.equal(a["buffer"]["rows"], b["buffer"]["rows"])
    assert json.dumps(a["explore_rng"]) == json.dumps(b["explore_rng"])


def test_learner_state_round_trip_continues_identically():
    spec = LearnerSpec("ddpg", ("a",), spaces.Box(-1, 1, (3,)), spaces.Box(0, 1, (2,)), np.random.SeedSequence(3))
    config = Config(hidden_sizes=(8,), batch_size=16, learning_starts=16, buffer_size=64, exploration="gaussian")
    rng = np.random.default_rng(0)
    transitions = [
        Transition("a", rng.normal(size=3), rng.random(2), float(rng.normal()), rng.normal(size=3), 1.0, False, False)
        for _ in range(80)
    ]
    first, second = build(spec, config), build(spec, config)
    for t in transitions[:40]:
        first.observe(t)
    first.end_episode()
    second.load_state_dict(first.state_dict())
    for learner in (first, second):
        for t in transitions[40:]:
            learner.observe(t)
        learner.stats = learner.end_episode()
        learner.action = learner.act("a", transitions[0].obs)
    assert first.stats == second.stats
    np.testing.assert_array_equal(first.action, second.action)


def test_explore_false_is_the_actor_exactly_and_inside_the_box():
    spec = LearnerSpec(
        "ddpg",
        ("a",),
        spaces.Box(-1, 1, (3,)),
        spaces.Box(np.array([0, 0, -1, -1, -1], np.float32), np.ones(5, np.float32)),
        np.random.SeedSequence(0),
    )
    learner = build(spec, Config())
    obs = np.array([0.1, -0.2, 0.3], np.float32)
    greedy = learner.act("a", obs, explore=False)
    assert spec.action_space.contains(greedy)
    np.testing.assert_array_equal(learner.act("a", obs, explore=False), greedy)
    np.testing.assert_allclose(learner.scaling.to_unit(greedy), learner.policy_unit(obs), atol=1e-6)
    explored = [learner.act("a", obs, explore=True) for _ in range(50)]
    assert any(not np.array_equal(a, greedy) for a in explored)
    assert all(spec.action_space.contains(a) for a in explored)


def test_bad_configs_and_spaces_are_clear_errors():
    bad = mpe_config(tau=0.0)
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config: tau must be positive"):
        load_run_config(data=bad)
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config\.exploraton: unknown key"):
        load_run_config(data=mpe_config(exploraton="gaussian"))
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config\.exploration: expected one of"):
        load_run_config(data=mpe_config(exploration="ou"))
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config\.batch_size: expected a value >= 1"):
        load_run_config(data=mpe_config(batch_size=0))
    with pytest.raises(ValueError, match="hidden_sizes must be a non-empty list"):
        Config(hidden_sizes=()).validate()
    with pytest.raises(TypeError, match="DDPG needs a Box observation space"):
        build(LearnerSpec("d", ("a",), spaces.Discrete(3), spaces.Box(0, 1, (2,)), np.random.SeedSequence(0)), Config())
    with pytest.raises(ValueError, match="must be bounded"):
        build(
            LearnerSpec("d", ("a",), spaces.Box(0, 1, (2,)), spaces.Box(-np.inf, 1, (2,)), np.random.SeedSequence(0)),
            Config(),
        )
    with pytest.raises(ValueError, match="macro_selectors=2 does not fit"):
        build(
            LearnerSpec("d", ("a",), spaces.Box(0, 1, (2,)), spaces.Box(0, 1, (1,)), np.random.SeedSequence(0)),
            Config(),
        )


@pytest.mark.parametrize(("per_episode", "per_step", "expected"), [(1, 0, 2), (3, 0, 6), (0, 1, 20), (1, 2, 42)])
def test_update_schedules(per_episode, per_step, expected):
    """Updates after each episode and/or after each env step, once the buffer holds learning_starts rows."""
    config = mpe_config(updates_per_episode=per_episode, updates_per_step=per_step, learning_starts=1, batch_size=8)
    runner = Runner(load_run_config(data=config))
    for seed in (1, 2):  # two episodes of 10 steps
        runner.play(seed=seed, learn=True)
    assert runner.learner("ddpg").updates == expected
    evaluation = runner.play(seed=3, learn=False)  # no learning, no updates
    assert runner.learner("ddpg").updates == expected and evaluation.stats == {}
