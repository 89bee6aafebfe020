"""Loggers: TensorBoard (and W&B) get the very scalars of metrics.jsonl; a missing package or an unknown
logger name is one clear error."""

import importlib.util
import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from agents.config import ConfigError, load_run_config, read_yaml
from agents.loggers import MissingLoggerPackageError, RunLoggers, logger_names, open_loggers, tagged_scalars
from agents.trainer import Trainer

ROOT = Path(__file__).resolve().parents[2]
GRAWOLF = ROOT / "configs" / "reach_circle" / "grawolf.yaml"
SHORT = ["train.episodes=30", "eval.every=10", "eval.episodes=5", "checkpoint.every=10", "train.progress=off"]
NOT_SCALARS = {"kind", "episode", "seed"}

needs_tensorboard = pytest.mark.skipif(
    importlib.util.find_spec("tensorboard") is None,
    reason="tensorboard is not installed (the [tensorboard] extra: pip install -e '.[tensorboard]')",
)


def rows(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def events(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar series of the run's TensorBoard files, read back the way TensorBoard reads them."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(run_dir / "tensorboard"), size_guidance={"scalars": 0})  # 0: keep all
    accumulator.Reload()
    return {tag: [(e.step, e.value) for e in accumulator.Scalars(tag)] for tag in accumulator.Tags()["scalars"]}


def expected_scalars(run_rows: list[dict], learners: dict[str, list[str]]) -> dict[str, list[tuple[int, float]]]:
    """What the loggers promise, computed from the rows independently of agents.loggers, as float32."""
    series: dict[str, list[tuple[int, float]]] = {}

    def put(tag: str, step: int, value: float) -> None:
        series.setdefault(tag, []).append((step, float(np.float32(value))))

    outcomes: set[str] = set()
    for row in run_rows:
        step, prefix = row["episode"], ("train" if row["kind"] == "episode" else "eval")
        for key, value in row.items():
            if key not in NOT_SCALARS and isinstance(value, int | float) and not key.startswith("outcome/"):
                put(f"{prefix}/{key}", step, value)
        suffix = "" if prefix == "train" else "/mean"
        for name, agents in learners.items():
            put(f"{prefix}/learner/{name}/discounted", step, np.mean([row[f"discounted/{a}{suffix}"] for a in agents]))
        if prefix == "eval":
            outcomes |= {key.removeprefix("outcome/") for key in row if key.startswith("outcome/")}
            for outcome in sorted(outcomes):  # an outcome seen before and missing now: count 0
                count = row.get(f"outcome/{outcome}", 0)
                put(f"eval/outcome/{outcome}", step, count)
                put(f"eval/outcome_rate/{outcome}", step, count / row["episodes"])
    return series


# -- the real thing: a short GraWoLF run and its event files -------------------------------------------
@needs_tensorboard
def test_tensorboard_gets_every_scalar_of_the_metrics_rows(tmp_path):
    run_dir = tmp_path / "run"
    config = load_run_config(GRAWOLF, [*SHORT, "train.logger=tensorboard"])
    Trainer(config, run_dir).run()
    run_rows = rows(run_dir)
    assert [r["episode"] for r in run_rows if r["kind"] == "eval"] == [10, 20, 30]
    got = events(run_dir)
    assert got == expected_scalars(run_rows, {"attacker": ["attacker"], "defender": ["defender"]})
    # A few by name, so that the tags themselves are pinned down.
    evals = [r for r in run_rows if r["kind"] == "eval"]
    assert got["eval/discounted/attacker/mean"] == [
        (r["episode"], pytest.approx(r["discounted/attacker/mean"], rel=1e-6)) for r in evals
    ]
    assert len(got["train/attacker/win_rate_share"]) == 30 and "train/seed" not in got and "train/outcome" not in got
    assert {"train/return/defender", "train/steps", "train/time", "eval/episodes", "eval/steps/mean"} <= set(got)


@needs_tensorboard
@pytest.mark.parametrize(
    ("learners", "team"),
    [
        # the scripted attacking team as one joint learner: goals, a team return
        (
            {
                "team": {
                    "type": "scripted",
                    "agents": ["attacker_0", "attacker_1"],
                    "joint": True,
                    "joint_observation": "first",
                    "config": {"policy": "pass"},
                }
            },
            {"team": ["attacker_0", "attacker_1"]},
        ),
        # a scripted passer and a random teammate: outcomes that come and go between evaluations
        (
            {
                "passer": {"type": "scripted", "agents": ["attacker_0"], "config": {"policy": "pass"}},
                "other": {"type": "random", "agents": ["attacker_1"]},
            },
            {"passer": ["attacker_0"], "other": ["attacker_1"]},
        ),
    ],
)
def test_the_free_kicks_goal_rate_and_team_return(tmp_path, learners, team):
    data = {
        "name": "kick",
        "env": {"id": "free_kick"},
        "learners": learners,
        "train": {"episodes": 20, "progress": "off", "logger": "tensorboard"},
        "eval": {"every": 5, "episodes": 6},
    }
    run_dir = tmp_path / "kick"
    Trainer(load_run_config(data=data), run_dir).run()
    run_rows = rows(run_dir)
    got = events(run_dir)
    assert got == expected_scalars(run_rows, team)
    evals = [r for r in run_rows if r["kind"] == "eval"]
    if "team" in team:
        assert got["eval/outcome_rate/goal"] == [(r["episode"], 1.0) for r in evals]  # the validation goal rate
    else:  # an outcome of an evaluation that a later one lacks is there as 0 then, not left out
        gone = [k for k in evals[0] if k.startswith("outcome/") and k not in evals[-1]]
        assert gone, evals
        assert got[f"eval/{gone[0]}"][-1] == (20, 0.0)


@needs_tensorboard
def test_a_resumed_run_logs_each_episode_once(tmp_path):
    """A run killed after its checkpoint at 10 had logged up to 20: the resume repeats 11-20, and
    TensorBoard shows each step once, with the values of metrics.jsonl."""
    run_dir = tmp_path / "run"
    config = load_run_config(GRAWOLF, [*SHORT, "train.episodes=20", "checkpoint.keep=all", "train.logger=tensorboard"])
    Trainer(config, run_dir).run()
    (run_dir / "checkpoints" / "ep_00000020.ckpt").unlink()  # as if killed between episode 20 and its checkpoint
    assert len(list((run_dir / "tensorboard").iterdir())) == 1
    trainer = Trainer.resume(run_dir)
    assert trainer.episode == 10
    trainer.run()
    assert len(list((run_dir / "tensorboard").iterdir())) == 2
    got = events(run_dir)
    assert [step for step, _ in got["train/steps"]] == list(range(1, 21))
    assert got == expected_scalars(rows(run_dir), {"attacker": ["attacker"], "defender": ["defender"]})


@needs_tensorboard
def test_a_resume_may_add_a_logger(tmp_path, capsys):
    run_dir = tmp_path / "run"
    overrides = [f"--set={o}" for o in [*SHORT, "train.episodes=10"]]
    assert main(["train", str(GRAWOLF), *overrides, "--out", str(run_dir), "--no-plot"]) == 0
    assert not (run_dir / "tensorboard").exists()
    resume = ["train", "--resume", str(run_dir), "--episodes", "20", "--no-plot", "--progress", "off"]
    assert main([*resume, "--logger", "tensorboard"]) == 0
    assert [step for step, _ in events(run_dir)["train/steps"]] == list(range(11, 21))
    assert read_yaml(run_dir / "config.yaml")["train"]["logger"] == []  # for this process only


@needs_tensorboard
def test_tensorboard_logging_needs_no_torch(tmp_path):
    script = (
        "import sys\n"
        "sys.modules['torch'] = None  # any import of torch now fails, as on a machine without it\n"
        "from agents.cli import main\n"
        "code = main(['train', '--set', 'train.episodes=3', '--logger', 'tensorboard', '--no-plot', '--progress',"
        " 'off', '--out', sys.argv[1]])\n"
        "assert code == 0, code\n"
    )
    run_dir = tmp_path / "run"
    result = subprocess.run([sys.executable, "-c", script, str(run_dir)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert list((run_dir / "tensorboard").glob("events.out.tfevents.*"))
    assert read_yaml(run_dir / "config.yaml")["train"]["logger"] == ["tensorboard"]  # the flag is recorded


# -- the scalars of a row -----------------------------------------------------------------------------
def test_tagged_scalars_of_an_episode_and_an_evaluation_row():
    episode = {
        "kind": "episode",
        "episode": 7,
        "seed": 4088532484,
        "steps": 3,
        "time": 2.5,
        "return/a": 1.0,
        "discounted/a": 0.5,
        "discounted/b": 0.25,
        "outcome": "goal",
        "team/updates": 3.0,
        "flag": True,
    }
    assert tagged_scalars(episode, {"team": ["a", "b"]}) == {
        "train/steps": 3.0,
        "train/time": 2.5,
        "train/return/a": 1.0,
        "train/discounted/a": 0.5,
        "train/discounted/b": 0.25,
        "train/team/updates": 3.0,
        "train/learner/team/discounted": 0.375,
    }
    evaluation = {"kind": "eval", "episode": 10, "episodes": 4, "discounted/a/mean": 0.5, "outcome/goal": 1}
    assert tagged_scalars(evaluation, {"l": ["a"]}, outcomes=["out"]) == {
        "eval/episodes": 4.0,
        "eval/discounted/a/mean": 0.5,
        "eval/outcome/goal": 1.0,
        "eval/learner/l/discounted": 0.5,
        "eval/outcome/out": 0.0,
        "eval/outcome_rate/goal": 0.25,
        "eval/outcome_rate/out": 0.0,
    }


class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def write(self, scalars, step):
        self.calls.append(("write", dict(scalars), step))

    def flush(self):
        self.calls.append(("flush",))

    def close(self):
        self.calls.append(("close",))


def test_run_loggers_remember_outcomes_and_pass_restarts_on():
    recorder = Recorder()
    run = RunLoggers([recorder], {})
    run.write({"kind": "eval", "episode": 5, "episodes": 2, "outcome/out": 2})
    run.write({"kind": "eval", "episode": 10, "episodes": 2, "outcome/goal": 2})
    assert recorder.calls[-1] == (
        "write",
        {
            "eval/episodes": 2.0,
            "eval/outcome/goal": 2.0,
            "eval/outcome/out": 0.0,
            "eval/outcome_rate/goal": 1.0,
            "eval/outcome_rate/out": 0.0,
        },
        10,
    )
    run.resumed(5, ["episodes", "outcome/timeout"])  # the checkpoint's evaluations.csv columns
    run.write({"kind": "eval", "episode": 10, "episodes": 2})
    assert set(recorder.calls[-1][1]) == {"eval/episodes", "eval/outcome/timeout", "eval/outcome_rate/timeout"}
    run.flush()
    run.close()
    assert recorder.calls[-2:] == [("flush",), ("close",)]
    assert not open_loggers(["tensorboard"], None)  # no run directory: nothing to write under


# -- names: the config key and the flag ------------------------------------------------------------------
def test_logger_names_take_a_name_a_comma_list_or_a_list():
    assert logger_names(None) == [] and logger_names("none") == [] and logger_names([]) == []
    assert logger_names("tensorboard") == ["tensorboard"]
    assert logger_names("wandb, tensorboard") == ["wandb", "tensorboard"]
    assert logger_names(["tensorboard", "tensorboard,wandb"]) == ["tensorboard", "wandb"]
    with pytest.raises(ValueError, match=r"^--logger: unknown logger 'tensorbord'; expected one of tensorboard, wandb"):
        logger_names(["tensorbord"])


def test_the_config_key_is_validated_strictly():
    assert load_run_config(None, []).train.logger == []
    assert load_run_config(None, ["train.logger=tensorboard,wandb"]).train.logger == ["tensorboard", "wandb"]
    assert load_run_config(None, ["train.logger=[wandb]"]).train.logger == ["wandb"]
    with pytest.raises(ConfigError, match=r"train\.logger: unknown logger 'tb'; expected one of tensorboard, wandb"):
        load_run_config(None, ["train.logger=tb"])
    with pytest.raises(ConfigError, match=r"train\.logger: expected a logger name or a list of them \(tensorboard, "):
        load_run_config(None, ["train.logger=5"])
    with pytest.raises(ConfigError, match=r"train\.logger\[1\]: expected a logger name .*, got 1 \(int\)$"):
        load_run_config(None, ["train.logger=[wandb, 1]"])


def error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines  # one line, no traceback
    return lines[0]


def test_the_flag_overrides_the_config_and_is_recorded(tmp_path, capsys):
    run_dir = tmp_path / "run"
    base = ["train", "--set", "train.episodes=2", "--no-plot", "--progress", "off", "--out", str(run_dir)]
    assert main([*base, "--logger", "bogus"]) == 2
    assert (
        error_line(capsys)
        == "marl train: error: --logger: unknown logger 'bogus'; expected one of tensorboard, wandb, none"
    )
    assert not run_dir.exists()
    assert main([*base, "--set", "train.logger=tensorboard", "--logger", "none"]) == 0
    assert read_yaml(run_dir / "config.yaml")["train"]["logger"] == []
    assert not (run_dir / "tensorboard").exists()


# -- a missing package ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["tensorboard", "wandb"])
def test_a_missing_package_is_one_line_naming_the_extra(tmp_path, capsys, monkeypatch, name):
    monkeypatch.setitem(sys.modules, name, None)  # `import NAME` now fails, as without the package
    message = f"--logger {name} needs the {name} package: pip install -e '.[{name}]'"
    with pytest.raises(MissingLoggerPackageError) as caught:
        open_loggers([name], tmp_path)
    assert str(caught.value) == message and isinstance(caught.value, ImportError | ValueError)
    run_dir = tmp_path / "run"
    assert main(["train", "--set", "train.episodes=2", "--logger", name, "--no-plot", "--out", str(run_dir)]) == 2
    assert error_line(capsys) == f"marl train: error: {message}"
    assert not run_dir.exists()  # refused before the run wrote anything


# -- W&B, through a stand-in module (wandb itself is not a test dependency) -----------------------------
class FakeRun:
    def __init__(self, kwargs: dict) -> None:
        self.kwargs, self.logged, self.finished = kwargs, [], False

    def log(self, data, step):
        self.logged.append((step, data))

    def finish(self):
        self.finished = True


def fake_wandb(monkeypatch) -> list[FakeRun]:
    runs: list[FakeRun] = []
    module = types.ModuleType("wandb")

    def init(**kwargs):
        runs.append(FakeRun(kwargs))
        return runs[-1]

    module.init = init
    monkeypatch.setitem(sys.modules, "wandb", module)
    return runs


def test_wandb_gets_the_same_scalars_offline_under_the_run_directory(tmp_path, monkeypatch):
    runs = fake_wandb(monkeypatch)
    monkeypatch.delenv("WANDB_MODE", raising=False)
    monkeypatch.delenv("WANDB_PROJECT", raising=False)
    run_dir = tmp_path / "run"
    config = load_run_config(GRAWOLF, [*SHORT, "train.episodes=10", "eval.every=5"])
    Trainer(config, run_dir, loggers="wandb").run()
    (run,) = runs
    assert run.finished
    assert run.kwargs["mode"] == "offline" and run.kwargs["dir"] == str(run_dir) and run.kwargs["resume"] == "allow"
    assert run.kwargs["name"] == config.name and run.kwargs["project"] == "marl-envs"
    assert run.kwargs["config"]["train"]["episodes"] == 10
    run_id = (run_dir / "wandb" / "marl-run-id").read_text().strip()
    assert run.kwargs["id"] == run_id
    run_rows = rows(run_dir)
    learners = {"attacker": ["attacker"], "defender": ["defender"]}
    assert [step for step, _ in run.logged] == [r["episode"] for r in run_rows]
    outcomes: list[str] = []
    for (_, data), row in zip(run.logged, run_rows, strict=True):
        assert data == tagged_scalars(row, learners, outcomes)
        outcomes += [k.removeprefix("outcome/") for k in row if k.startswith("outcome/")]
    # A resume continues the same W&B run; a WANDB_MODE the user set is W&B's to follow.
    monkeypatch.setenv("WANDB_MODE", "online")
    Trainer.resume(run_dir, episodes=12, loggers=["wandb"]).run()
    assert runs[-1].kwargs["id"] == run_id and "mode" not in runs[-1].kwargs
    assert [step for step, _ in runs[-1].logged] == [11, 12]


def test_a_logger_that_fails_to_close_still_releases_the_lock(tmp_path, monkeypatch):
    class Failing(Recorder):
        def close(self):
            raise OSError("disk full")

    trainer = Trainer(load_run_config(None, ["train.episodes=1", "train.progress=off"]), tmp_path / "run")
    trainer._loggers = RunLoggers([Failing()])
    with pytest.raises(OSError, match="disk full"):
        trainer.run()
    Trainer.resume(tmp_path / "run").close()  # the lock is free again
