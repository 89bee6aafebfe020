"""agents.load: a run's frozen policies in a plain PettingZoo loop, taking marl evaluate's very actions."""

from pathlib import Path

import numpy as np
import pytest

import agents
import agents.config as config_module
import agents.runner as runner_module
from agents.config import UntrustedConfigError, load_run_config
from agents.evaluation import evaluate, policy_config
from agents.load import AgentPolicy, FunctionPolicy, Policies
from agents.trainer import Trainer

SMALL = ["train.episodes=20", "checkpoint.every=10", "eval.every=0", "train.progress=off"]


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory) -> Path:
    """GraWoLF self-play on the circle task, 20 episodes, checkpoints at 10 and 20."""
    run_dir = tmp_path_factory.mktemp("circle") / "run"
    config = load_run_config(None, [*SMALL, "checkpoint.keep=all"])
    Trainer(config, run_dir).run()
    return run_dir


def _team_run(tmp_path: Path, joint_observation: str) -> Path:
    """A random joint learner for the circle's two agents (the team), two episodes."""
    data = {
        "name": "team",
        "seed": 3,
        "env": {"id": "reach_circle"},
        "learners": {
            "team": {
                "type": "random",
                "agents": ["attacker", "defender"],
                "joint": True,
                "joint_observation": joint_observation,
            }
        },
        "train": {"episodes": 2, "progress": "off"},
        "eval": {"every": 0},
    }
    run_dir = tmp_path / f"team_{joint_observation}"
    Trainer(load_run_config(data=data), run_dir).run()
    return run_dir


def _recorded_evaluation(monkeypatch, config, episodes: int, seed: int) -> tuple[list[dict], dict]:
    """marl evaluate's own code path, with every action it hands the env recorded."""
    recorded: list[dict] = []
    make_env = runner_module.make_env

    def recording_make_env(env_id, kwargs=None):
        env = make_env(env_id, kwargs)
        step = env.step

        def recording_step(actions):
            recorded.append({agent: np.asarray(action).tolist() for agent, action in actions.items()})
            return step(actions)

        env.step = recording_step
        return env

    monkeypatch.setattr(runner_module, "make_env", recording_make_env)
    summary = evaluate(config, episodes, seed)
    monkeypatch.setattr(runner_module, "make_env", make_env)
    return recorded, summary


def _plain_loop(
    policies: Policies, episodes: int, seed: int, per_agent: bool = True, busy: list | None = None
) -> tuple[list[dict], list]:
    """Episodes of a plain PettingZoo loop; the actions taken, each episode's returns (and in ``busy``, the
    agents that were busy at each step)."""
    env = policies.make_env()
    actions_seen: list[dict] = []
    returns = []
    for k in range(episodes):
        observations, infos = env.reset(seed=seed + k)
        policies.reset()
        total = dict.fromkeys(env.possible_agents, 0.0)
        while env.agents:
            if per_agent:
                actions = {agent: policies[agent].act(observations[agent], infos[agent]) for agent in env.agents}
            else:
                actions = policies.act(observations, infos)
            actions_seen.append({agent: np.asarray(action).tolist() for agent, action in actions.items()})
            if busy is not None:
                busy.append({agent for agent in env.agents if not infos[agent].get("ready", True)})
            observations, rewards, _, _, infos = env.step(actions)
            for agent, reward in rewards.items():
                total[agent] += reward
        returns.append(total)
    return actions_seen, returns


def test_a_plain_loop_takes_marl_evaluates_actions(circle_run, monkeypatch):
    seed, episodes = 2_000_000, 4
    config, _ = policy_config(circle_run)
    expected, summary = _recorded_evaluation(monkeypatch, config, episodes, seed)
    policies = agents.load(circle_run)
    assert set(policies) == {"attacker", "defender"}
    assert isinstance(policies["attacker"], AgentPolicy) and policies["attacker"].learner_type == "grawolf"
    actions, returns = _plain_loop(policies, episodes, seed)
    assert actions == expected
    assert len({str(a["attacker"]) for a in actions}) > 1  # a policy that acts, not a constant
    assert np.mean([r["attacker"] for r in returns]) == pytest.approx(summary["return/attacker/mean"])


def test_the_newest_checkpoint_or_the_one_asked_for(circle_run):
    assert agents.load(circle_run).episode == 20
    older = agents.load(circle_run, 10)
    assert older.episode == 10 and older.checkpoint.name == "ep_00000010.ckpt"
    assert agents.load(circle_run, str(older.checkpoint)).episode == 10
    with pytest.raises(FileNotFoundError, match="no checkpoint at episode 15"):
        agents.load(circle_run, 15)


def test_random_replaces_a_learner_as_evaluate_does(circle_run, monkeypatch):
    policies = agents.load(circle_run, random=["defender"])
    assert policies["defender"].learner_type == "random" and policies["attacker"].learner_type == "grawolf"
    config, _ = policy_config(circle_run, random=["defender"])
    expected, _ = _recorded_evaluation(monkeypatch, config, 2, 7)
    assert _plain_loop(policies, 2, 7)[0] == expected


def test_bad_input_names_what_was_expected(tmp_path, circle_run):
    with pytest.raises(FileNotFoundError, match=r"no config\.yaml"):
        agents.load(tmp_path)
    with pytest.raises(TypeError, match="checkpoint must be"):
        agents.load(circle_run, 1.5)
    with pytest.raises(TypeError, match="random must be a list"):
        agents.load(circle_run, random="defender")
    with pytest.raises(ValueError, match="neither a learner"):
        agents.load(circle_run, random=["goalkeeper"])
    policies = agents.load(circle_run)
    with pytest.raises(KeyError, match="no agent 'keeper'"):
        policies["keeper"]
    with pytest.raises(TypeError, match="observations must be a dict"):
        policies.act([1, 2])


def test_a_run_naming_code_loads_only_with_trust_config(tmp_path, monkeypatch):
    """As ``--trust-config`` on the CLI: a run directory's ``module:callable`` env id is code to run."""
    monkeypatch.setattr(config_module, "_trusted_env_ids", set())  # a process that trusts no code id yet
    code_id = "marl_envs.reach_circle.env:parallel_env"  # a real env, but reached as module:callable
    data = {
        "name": "code",
        "env": {"id": code_id},
        "learners": {
            "attacker": {"type": "random", "agents": ["attacker"]},
            "defender": {"type": "random", "agents": ["defender"]},
        },
        "train": {"episodes": 2, "progress": "off"},
    }
    run_dir = tmp_path / "code"
    Trainer(load_run_config(data=data), run_dir).run()  # the config we name is trusted, in this process
    monkeypatch.setattr(config_module, "_trusted_env_ids", set())  # later: another process loads the run
    with pytest.raises(UntrustedConfigError, match=r"env\.id: 'marl_envs\.reach_circle\.env:parallel_env' is a module"):
        agents.load(run_dir)
    policies = agents.load(run_dir, trust_config=True)
    assert policies.env_id == code_id and set(policies) == {"attacker", "defender"}


def test_a_joint_learner_gives_each_member_its_slice(tmp_path, monkeypatch):
    run_dir = _team_run(tmp_path, "first")
    config, _ = policy_config(run_dir)
    expected, _ = _recorded_evaluation(monkeypatch, config, 3, 11)
    per_agent, _ = _plain_loop(agents.load(run_dir), 3, 11, per_agent=True)
    all_at_once, _ = _plain_loop(agents.load(run_dir), 3, 11, per_agent=False)
    assert per_agent == expected and all_at_once == expected
    assert agents.load(run_dir)["defender"].joint


def test_a_concatenating_team_is_asked_all_at_once(tmp_path, monkeypatch):
    run_dir = _team_run(tmp_path, "concat")
    policies = agents.load(run_dir)
    env = policies.make_env()
    observations, _ = env.reset(seed=0)
    with pytest.raises(TypeError, match=r"Policies.act\(observations, infos\)"):
        policies["attacker"].act(observations["attacker"])
    config, _ = policy_config(run_dir)
    expected, _ = _recorded_evaluation(monkeypatch, config, 2, 5)
    assert _plain_loop(agents.load(run_dir), 2, 5, per_agent=False)[0] == expected


def test_function_policy_repeats_while_busy():
    calls = []
    policy = FunctionPolicy("a", lambda obs: calls.append(obs) or len(calls), "counting")
    assert policy.act(0) == 1
    assert policy.act(1, {"ready": False}) == 1
    assert policy.act(2, {"ready": True}) == 2
    policy.reset()
    assert policy.act(3, {"ready": False}) == 3  # a new episode always decides
    with pytest.raises(TypeError, match="must be callable"):
        FunctionPolicy("a", 3, "three")


def test_macro_actions_a_busy_member_repeats_as_in_the_trainer(tmp_path, monkeypatch):
    """The free kick's scripted team as a joint learner: members are busy for several steps (kicks)."""
    data = {
        "name": "scripted_team",
        "env": {"id": "free_kick"},
        "learners": {
            "team": {
                "type": "scripted",
                "agents": ["attacker_0", "attacker_1"],
                "joint": True,
                "joint_observation": "first",
                "config": {"policy": "pass"},
            }
        },
        "train": {"episodes": 1, "progress": "off"},
        "eval": {"every": 0},
    }
    run_dir = tmp_path / "kick"
    Trainer(load_run_config(data=data), run_dir).run()
    config, _ = policy_config(run_dir)
    expected, summary = _recorded_evaluation(monkeypatch, config, 2, 0)
    all_at_once, returns = _plain_loop(agents.load(run_dir), 2, 0, per_agent=False)
    assert all_at_once == expected  # exact, busy members included
    assert np.mean([r["attacker_0"] for r in returns]) == pytest.approx(summary["return/attacker_0/mean"])
    # One member at a time: a member asked while busy cannot know that its teammate will make the team
    # decide, so it holds the old decision's part; the env ignores a busy member's action, so the play
    # (every ready member's action, the returns) is the trainer's.
    busy: list[set] = []
    per_agent, per_agent_returns = _plain_loop(agents.load(run_dir), 2, 0, per_agent=True, busy=busy)
    assert any(busy), "the episode should have busy steps (kicks)"
    assert len(per_agent) == len(expected)
    for taken, wanted, held in zip(per_agent, expected, busy, strict=True):
        assert {a: v for a, v in taken.items() if a not in held} == {a: v for a, v in wanted.items() if a not in held}
    assert per_agent_returns == returns


def test_the_docs_example_runs(circle_run, capsys):
    page = (Path(__file__).resolve().parents[2] / "docs" / "agents" / "loading.md").read_text()
    code = page.split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 12
    exec(code.replace('"runs/grawolf_reach_circle"', repr(str(circle_run))), {})
    lines = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert [line[0] for line in lines] == ["0", "1", "2"]
    assert all(line[1] in ("reached", "timeout") for line in lines)


def test_a_challenger_draws_from_the_challenge_seed_not_its_runs_learner_seed(tmp_path):
    run_dir = tmp_path / "run"
    Trainer(load_run_config(None, [*SMALL, "learners.attacker.seed=7", "learners.defender.seed=8"]), run_dir).run()
    config, _ = policy_config(run_dir, fresh=["attacker"])
    assert config.learners["attacker"].seed is None and not config.learners["attacker"].frozen
    assert config.learners["defender"].seed == 8 and config.learners["defender"].frozen
