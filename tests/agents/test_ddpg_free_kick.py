"""DDPG on the free kick: IL's shared buffer, JAL's decision points, validation, and (slow) learning."""

import numpy as np
import pytest

from agents.cli import main
from agents.config import load_run_config
from agents.experiments.free_kick_validation import (
    judge_run,
    validate_run,
    validation_from_summary,
    validations_from_history,
)
from agents.trainer import Runner, Trainer, evaluate_runner

FREE_KICK = "free_kick"
CONFIGS = "configs/free_kick"
SMALL = [f"learners.*.config.{key}" for key in ("batch_size=64", "learning_starts=64", "buffer_size=2000")]


def free_kick_config(approach: str, overrides=(), episodes: int = 4) -> object:
    return load_run_config(
        f"{CONFIGS}/ddpg_{approach}.yaml",
        [f"env.id={FREE_KICK}", f"train.episodes={episodes}", "eval.every=2", "eval.episodes=3", *SMALL, *overrides],
    )


class StepLog:
    """Wraps an env's reset/step to log the ready flags the trainer saw before each step."""

    def __init__(self, env) -> None:
        self.env, self.ready_before_step = env, []
        reset, step = env.reset, env.step

        def logged_reset(*args, **kwargs):
            obs, infos = reset(*args, **kwargs)
            self.ready = {a: infos[a]["ready"] for a in infos}
            return obs, infos

        def logged_step(actions):
            self.ready_before_step.append(dict(self.ready))
            self.actions.append(actions)
            out = step(actions)
            self.ready = {a: out[4][a]["ready"] for a in out[4]}
            return out

        self.actions = []
        env.reset, env.step = logged_reset, logged_step


def test_jal_decides_exactly_when_either_attacker_is_ready():
    runner = Runner(free_kick_config("jal"))
    learner = runner.learner("team")
    assert learner.action_size == 10 and learner.obs_size == 18  # the paper's joint action and state
    calls = []
    original_act = learner.act

    def act(agent, obs, explore=True):
        action = original_act(agent, obs, explore)
        calls.append((agent, np.array(obs), action))
        return action

    learner.act = act
    log = StepLog(runner.env)
    decisions_expected = 0
    for seed in range(6):
        calls.clear()
        log.ready_before_step.clear()
        log.actions.clear()
        before = len(learner.buffer)
        runner.play(seed=seed, learn=True)
        # one decision at every step where either attacker was ready, and at no other step
        decision_steps = [k for k, ready in enumerate(log.ready_before_step) if any(ready.values())]
        assert len(calls) == len(decision_steps) > 0
        decisions_expected += len(calls)
        assert len(learner.buffer) - before == len(calls)  # one transition per team decision
        # each decision's joint action reaches the attackers split in order: attacker_0's 5, then attacker_1's
        for (agent, _, joint), k in zip(calls, decision_steps, strict=True):
            assert agent == "team"
            np.testing.assert_array_equal(log.actions[k]["attacker_0"], joint[:5])
            np.testing.assert_array_equal(log.actions[k]["attacker_1"], joint[5:])
    assert decisions_expected > 6  # more than one decision per episode: the busy steps are skipped


def test_il_fills_one_buffer_from_both_attackers():
    runner = Runner(free_kick_config("il"))
    learner = runner.learner("attackers")
    assert learner.action_size == 5 and learner.obs_size == 18
    assert learner.agents == ("attacker_0", "attacker_1")
    acted = []
    original_act = learner.act
    learner.act = lambda agent, obs, explore=True: acted.append(agent) or original_act(agent, obs, explore)
    for seed in range(5):
        runner.play(seed=seed, learn=True)
    assert {"attacker_0", "attacker_1"} <= set(acted)
    assert len(learner.buffer) == len(acted)  # every decision of either attacker became a transition
    rows = learner.buffer.storage[: len(learner.buffer)].numpy()
    # own (x, y) come first in each view: the buffer holds both attackers' positions as "own"
    own_y = rows[:, 1]
    assert (own_y > 0).any() and (own_y < -2).any()  # attacker_0 starts near y = 2, attacker_1 at y = -2.5


def test_validation_inside_training_and_marl_validate(tmp_path, capsys):
    run_dir = tmp_path / "jal"
    result = Trainer(free_kick_config("jal", episodes=4), run_dir, progress=False).run()
    validations = validations_from_history(result.history)
    assert [v.episode for v in validations] == [2, 4]
    assert all(v.episodes == 3 and sum(v.outcomes.values()) == 3 for v in validations)
    verdict = judge_run(validations)
    assert verdict.validations == 2 and verdict.last_episode == 4
    assert main(["validate", str(run_dir), "--episodes", "4"]) == 0
    out = capsys.readouterr().out
    assert "training: 2 validations up to episode 4" in out
    assert "goal rate" in out and "over 4 episodes" in out and "team return" in out
    validation, path = validate_run(run_dir, episodes=4)
    assert validation.episode == 4 and path.name == "ep_00000004.ckpt" and validation.return_kind == "team"
    assert main(["validate", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_convergence_is_the_first_perfect_validation():
    def summary(goals: int) -> dict:
        return {"episodes": 50, "outcome/goal": goals, "outcome/timeout": 50 - goals, "return/attacker_0/mean": 1.0}

    rows = [{"kind": "eval", "episode": 200 * (i + 1), **summary(g)} for i, g in enumerate([0, 10, 50, 40, 50])]
    validations = validations_from_history(rows)
    assert [v.goal_rate for v in validations] == [0.0, 0.2, 1.0, 0.8, 1.0]
    verdict = judge_run(validations)
    assert verdict.success and verdict.convergence_episode == 600 and verdict.first_goal_episode == 400
    assert verdict.final_goal_rate == 1.0 and verdict.best_goal_rate == 1.0
    never = judge_run(validations_from_history(rows[:2]))
    assert not never.success and never.convergence_episode is None and never.final_goal_rate == 0.2
    assert validation_from_summary({"episodes": 50}, 0).goal_rate == 0.0  # no goal key: no goals


@pytest.mark.slow
def test_jal_learns_to_beat_random_play_within_a_short_budget():
    """3000 episodes of the paper's JAL (about a minute): the greedy policy's team return beats random play's."""
    config = load_run_config(f"{CONFIGS}/ddpg_jal.yaml", [f"env.id={FREE_KICK}", "train.episodes=3000", "eval.every=0"])
    trained = Trainer(config, progress=False)
    trained.run()
    learned = validation_from_summary(evaluate_runner(trained.runner, 50, seed=1_000_000), 3000)
    random_config = load_run_config(
        data={
            "env": {"id": FREE_KICK, "kwargs": {"reward_mode": "team"}},
            "learners": {"team": {"type": "random", "agents": ["attacker_0", "attacker_1"], "joint": True}},
        }
    )
    random_play = validation_from_summary(evaluate_runner(Runner(random_config), 50, seed=1_000_000), 0)
    assert learned.mean_return > random_play.mean_return + 0.3, (learned, random_play)
