"""The trainer: semi-Markov transitions, discounting, teams, determinism, resume after a kill, bad input."""

import json
import os
import signal
import subprocess
import sys
import time
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import ParallelEnv

import agents.config
import agents.runner
from agents import checkpoint
from agents.base import Learner
from agents.config import load_run_config
from agents.trainer import Runner, Trainer

# -- a recording learner and two small envs ---------------------------------------------------------


@dataclass
class RecordConfig:
    gamma: float = 0.9
    time_unit: str = "auto"


class Recorder(Learner):
    """Acts 0, 1, 0, 1, ... (or a fixed Box action) and keeps every call it gets."""

    def __init__(self, spec, config):
        self.spec, self.gamma, self.time_unit = spec, config.gamma, config.time_unit
        self.transitions, self.acts, self.count = [], [], 0

    def act(self, agent, obs, explore=True):
        self.acts.append((agent, np.array(obs).tolist()))
        self.count += 1
        if isinstance(self.spec.action_space, spaces.Box):
            return np.full(self.spec.action_space.shape, 0.1 * self.count, dtype=np.float32)
        return self.count % 2

    def observe(self, transition):
        self.transitions.append(transition)
        return {"seen": 1.0}

    def state_dict(self):
        return {"count": self.count}

    def load_state_dict(self, state):
        self.count = state["count"]


@pytest.fixture
def recorder_type(monkeypatch):
    module = types.SimpleNamespace(Config=RecordConfig, build=Recorder)
    real = agents.runner.learner_module

    def lookup(kind):
        return module if kind == "record" else real(kind)

    monkeypatch.setattr(agents.runner, "learner_module", lookup)
    monkeypatch.setattr(agents.config, "learner_module", lookup)


class TickEnv(ParallelEnv):
    """Two agents; ``a`` decides every step, ``b`` every ``period`` steps; step k pays both ``k + 1``.

    Each step lasts ``dt`` seconds; the episode is truncated after ``length`` steps. Actions are logged.
    """

    metadata = {"name": "tick"}

    def __init__(self, period=3, length=7, dt=0.5, box=False, with_dt=True):
        self.possible_agents = ["a", "b"]
        self.period, self.length, self.dt, self.with_dt = period, length, dt, with_dt
        self.act_space = spaces.Box(-5, 5, (2,), np.float32) if box else spaces.Discrete(2)
        self.log = []

    def observation_space(self, agent):
        return spaces.Box(0, 100, (1,), np.float32)

    def action_space(self, agent):
        return self.act_space

    def _infos(self):
        ready = {"a": True, "b": self.k % self.period == 0}
        base = {"dt": self.dt if self.k else 0.0} if self.with_dt else {}
        return {agent: {**base, "ready": ready[agent]} for agent in self.agents}

    def reset(self, seed=None, options=None):
        self.k = 0
        self.agents = self.possible_agents[:]
        return {a: np.array([0.0], np.float32) for a in self.agents}, self._infos()

    def step(self, actions):
        self.log.append(dict(actions))
        reward = float(self.k + 1)
        self.k += 1
        obs = {a: np.array([float(self.k)], np.float32) for a in self.agents}
        done = self.k >= self.length
        infos = self._infos()
        result = (
            obs,
            dict.fromkeys(self.agents, reward),
            dict.fromkeys(self.agents, False),
            dict.fromkeys(self.agents, done),
            infos,
        )
        if done:
            self.agents = []
        return result


def tick_config(learners, reward_at="start"):
    return load_run_config(
        data={"env": {"id": "tests:tick"}, "learners": learners, "train": {"reward_at": reward_at, "progress": "off"}}
    )


# -- transitions ------------------------------------------------------------------------------------
@pytest.mark.parametrize("reward_at", ["start", "end"])
def test_transitions_follow_ready_and_discount_by_dt(recorder_type, reward_at):
    env = TickEnv(period=3, length=7, dt=0.5)
    learners = {"a": {"type": "record", "agents": ["a"]}, "b": {"type": "record", "agents": ["b"]}}
    runner = Runner(tick_config(learners, reward_at), env=env)
    result = runner.play(seed=0, learn=True)
    b = runner.learner("b")
    spans = [(t.obs[0], t.next_obs[0], t.elapsed, t.time, t.truncated) for t in b.transitions]
    assert spans == [(0.0, 3.0, 1.5, 0.0, False), (3.0, 6.0, 1.5, 1.5, False), (6.0, 7.0, 0.5, 3.0, True)]
    shift = 0.5 if reward_at == "end" else 0.0  # a step's reward counted from its start or its end
    for t in b.transitions:
        first = int(t.obs[0])
        steps = round(t.elapsed / 0.5)
        expected = sum(0.9 ** (0.5 * j + shift) * (first + j + 1) for j in range(steps))
        assert t.reward == pytest.approx(expected)
    # b decided 3 times and repeated its action while busy; a decided every step.
    assert len(b.acts) == 3 and len(runner.learner("a").transitions) == 7
    assert [step["b"] for step in env.log] == [1, 1, 1, 0, 0, 0, 1]
    # The episode's discounted return uses the same convention from t = 0.
    assert result.discounted["b"] == pytest.approx(sum(0.9 ** (0.5 * k + shift) * (k + 1) for k in range(7)))
    assert result.time == pytest.approx(3.5) and result.steps == 7
    assert result.stats["b/seen"] == 1.0


def test_without_dt_time_is_counted_in_steps(recorder_type):
    env = TickEnv(period=2, length=4, with_dt=False)
    learners = {"a": {"type": "record", "agents": ["a"]}, "b": {"type": "record", "agents": ["b"]}}
    runner = Runner(tick_config(learners), env=env)
    runner.play(seed=0, learn=True)
    first = runner.learner("b").transitions[0]
    assert first.elapsed == 2.0 and first.reward == pytest.approx(1 + 0.9 * 2)


def test_seconds_without_dt_is_an_error(recorder_type):
    learners = {
        "a": {"type": "record", "agents": ["a"], "config": {"time_unit": "seconds"}},
        "b": {"type": "record", "agents": ["b"]},
    }
    runner = Runner(tick_config(learners), env=TickEnv(with_dt=False))
    with pytest.raises(ValueError, match="learner 'a' counts time in seconds"):
        runner.play(seed=0, learn=True)


def test_shared_learner_gets_every_agents_transitions(recorder_type):
    runner = Runner(tick_config({"both": {"type": "record", "agents": ["a", "b"]}}), env=TickEnv(period=3, length=6))
    runner.play(seed=0, learn=True)
    agents_seen = [t.agent for t in runner.learner("both").transitions]
    assert agents_seen.count("a") == 6 and agents_seen.count("b") == 2


def test_joint_learner_decides_for_the_team_when_any_member_is_ready(recorder_type):
    env = TickEnv(period=3, length=6, box=True)
    entry = {"type": "record", "agents": ["a", "b"], "joint": True, "team_reward": "sum"}
    runner = Runner(tick_config({"team": entry}), env=env)
    team = runner.learner("team")
    assert team.spec.action_space.shape == (4,) and team.spec.observation_space.shape == (2,)
    assert team.spec.agents == ("team",) and team.spec.joint_members == ("a", "b")
    runner.play(seed=0, learn=True)
    assert len(team.acts) == 6 and all(agent == "team" for agent, _ in team.acts)  # a is ready every step
    assert team.acts[0][1] == [0.0, 0.0]  # the members' observations concatenated
    first = env.log[0]
    assert np.allclose(first["a"], [0.1, 0.1]) and np.allclose(first["b"], [0.1, 0.1])
    assert team.transitions[0].reward == pytest.approx(2.0)  # both members' reward 1, summed
    assert team.transitions[0].action.shape == (4,)


def test_every_agent_needs_a_learner_and_names_must_exist(recorder_type):
    with pytest.raises(ValueError, match=r"\['b'\] have no learner"):
        Runner(tick_config({"a": {"type": "record", "agents": ["a"]}}), env=TickEnv())
    with pytest.raises(ValueError, match="not agents of the env"):
        Runner(tick_config({"x": {"type": "record", "agents": ["a", "b", "c"]}}), env=TickEnv())


# -- determinism, resume, checkpoints ---------------------------------------------------------------
SMALL = ["train.episodes=60", "checkpoint.every=20", "eval.every=30", "eval.episodes=5", "train.progress=off"]


def test_same_seed_gives_identical_metrics():
    first = Trainer(load_run_config(None, SMALL)).run().history
    second = Trainer(load_run_config(None, SMALL)).run().history
    assert first == second
    other = Trainer(load_run_config(None, [*SMALL, "seed=1"])).run().history
    assert other != first


def test_a_learner_seed_moves_that_learners_draws_and_nothing_else():
    """``learners.<name>.seed`` replaces the run seed for that learner only; the episodes keep the run's."""
    plain = Trainer(load_run_config(None, [*SMALL, "seed=1"])).run().history
    same = Trainer(load_run_config(None, [*SMALL, "seed=1", "learners.attacker.seed=1"])).run().history
    assert same == plain  # naming the run seed itself changes nothing
    moved = Trainer(load_run_config(None, [*SMALL, "seed=1", "learners.attacker.seed=0"])).run().history
    assert moved != plain
    episodes = [(row["episode"], row["seed"]) for row in plain if row["kind"] == "episode"]
    assert [(row["episode"], row["seed"]) for row in moved if row["kind"] == "episode"] == episodes


def test_a_learner_seed_is_the_seed_its_learner_is_built_with(recorder_type):
    config = load_run_config(
        data={
            "seed": 2,
            "env": {"id": "tests:tick"},
            "learners": {"a": {"type": "record", "agents": ["a"], "seed": 5}, "b": {"type": "record", "agents": ["b"]}},
        }
    )
    seeds = {c.name: c.learner.spec.seed for c in Runner(config, env=TickEnv()).controllers}
    for name, expected in {"a": agents.runner.learner_seed(5, "a"), "b": agents.runner.learner_seed(2, "b")}.items():
        assert (seeds[name].entropy, seeds[name].spawn_key) == (expected.entropy, expected.spawn_key)


KILL_SETS = ["checkpoint.every=25", "eval.every=50", "eval.episodes=10", "train.progress=off"]


def _train_cmd(out: Path, episodes: int) -> list[str]:
    sets = [f"train.episodes={episodes}", *KILL_SETS]
    return [
        sys.executable,
        "-m",
        "agents.cli",
        "train",
        "--out",
        str(out),
        "--no-plot",
        *[item for s in sets for item in ("--set", s)],
    ]


def _wait_for(path: Path, process: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"{path} never appeared (exit code {process.poll()})")
        time.sleep(0.005)


@pytest.mark.parametrize("how", ["sigkill", "sigint"])
def test_resume_after_a_kill_equals_the_uninterrupted_run(tmp_path, how):
    episodes = 200
    run_dir = tmp_path / "run"
    process = subprocess.Popen(_train_cmd(run_dir, episodes), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for(run_dir / "checkpoints" / "ep_00000025.ckpt", process)
    process.send_signal(signal.SIGKILL if how == "sigkill" else signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    if how == "sigint":
        assert process.returncode == 130, stderr.decode()
        assert b"interrupted after episode" in stderr
    else:
        assert process.returncode == -signal.SIGKILL
    rows_at_kill = len((run_dir / "metrics.jsonl").read_text().splitlines())
    assert rows_at_kill < episodes  # it really was cut short
    result = Trainer.resume(run_dir, progress=False).run()
    assert result.episodes == episodes and not result.interrupted
    reference = tmp_path / "reference"
    Trainer(load_run_config(None, [f"train.episodes={episodes}", *KILL_SETS]), reference).run()
    for name in ("metrics.jsonl", "episodes.csv", "evaluations.csv"):
        assert (run_dir / name).read_text() == (reference / name).read_text(), name


def test_a_damaged_checkpoint_is_refused_with_its_name(tmp_path):
    run_dir = tmp_path / "run"
    Trainer(load_run_config(None, SMALL), run_dir).run()
    path = run_dir / "checkpoints" / "ep_00000060.ckpt"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(checkpoint.CheckpointError, match=f"{path}.*damaged.*checksum"):
        Trainer.resume(run_dir, progress=False)
    path.write_bytes(bytes(data[: len(data) // 3]))
    with pytest.raises(checkpoint.CheckpointError, match=f"{path}.*damaged"):
        Trainer.resume(run_dir, progress=False)
    path.write_bytes(b"PK\x03\x04 not a checkpoint")
    with pytest.raises(checkpoint.CheckpointError, match=f"{path} is not a marl checkpoint"):
        Trainer.resume(run_dir, progress=False)


def test_an_existing_run_directory_is_not_overwritten(tmp_path):
    run_dir = tmp_path / "run"
    Trainer(load_run_config(None, SMALL), run_dir).run()
    with pytest.raises(ValueError, match="already holds a run"):
        Trainer(load_run_config(None, SMALL), run_dir)


def test_checkpoints_keep_last_plus_keep_at(tmp_path):
    run_dir = tmp_path / "run"
    Trainer(load_run_config(None, [*SMALL, "checkpoint.every=10", "checkpoint.keep_at=[20, 30]"]), run_dir).run()
    names = sorted(p.name for p in (run_dir / "checkpoints").iterdir())
    assert names == ["ep_00000020.ckpt", "ep_00000030.ckpt", "ep_00000060.ckpt"]
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["episode"] for r in rows if r["kind"] == "eval"] == [30, 60]
    assert os.listdir(run_dir / "checkpoints") == [
        n for n in os.listdir(run_dir / "checkpoints") if not n.startswith(".")
    ]
