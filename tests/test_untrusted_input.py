"""Bad input and untrusted files get a clear refusal (exit code 2, one line), never a crash, a hang or
someone else's code: the CLI, config and checkpoint half of issue 15 (the env half is test_env_fuzz.py)."""

from __future__ import annotations

import hashlib
import io
import json
import re
import time
from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import ParallelEnv

import agents.config as config_module
from agents import checkpoint as ckpt
from agents.cli import main
from agents.config import (
    ConfigError,
    UntrustedConfigError,
    is_code_env_id,
    load_run_config,
    load_run_dir_config,
    read_yaml,
    trust_env_id,
    trusted_env_ids,
)
from agents.sweep import parse_seeds, run_jobs
from agents.trainer import Trainer, make_env

TINY = ["--set", "train.episodes=4", "--set", "checkpoint.every=2", "--set", "eval.every=0", "--progress", "off"]
CODE_ENV = f"{__name__}:OneAgentEnv"


class OneAgentEnv(ParallelEnv):
    """One agent, two steps an episode: a third-party env reached through ``module:callable``."""

    metadata = {"name": "one_agent"}

    def __init__(self, length: int = 2) -> None:
        self.possible_agents = ["a"]
        self.length = length

    def observation_space(self, agent):
        return spaces.Box(0, 10, (1,), np.float32)

    def action_space(self, agent):
        return spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        self.k, self.agents = 0, ["a"]
        return {"a": np.zeros(1, np.float32)}, {"a": {}}

    def step(self, actions):
        self.k += 1
        done = self.k >= self.length
        if done:
            self.agents = []
        return {"a": np.full(1, self.k, np.float32)}, {"a": 1.0}, {"a": done}, {"a": False}, {"a": {}}


@pytest.fixture(autouse=True)
def fresh_trust(monkeypatch):
    """Each test starts as a new process would: no module:callable env id trusted yet."""
    monkeypatch.setattr(config_module, "_trusted_env_ids", set())


def error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    return lines[0]


def circle_run(tmp_path: Path, name: str = "run") -> Path:
    run_dir = tmp_path / name
    assert main(["train", *TINY, "--out", str(run_dir), "--no-plot"]) == 0
    return run_dir


def code_config(tmp_path: Path, env_id: str = CODE_ENV, kwargs: dict | None = None) -> Path:
    path = tmp_path / "code.yaml"
    env = {"id": env_id, "kwargs": kwargs or {}}
    data = {"name": "code", "env": env, "learners": {"a": {"type": "random", "agents": ["a"]}}}
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


# -- 1. the trust boundary ------------------------------------------------------------------------------
def test_which_env_ids_are_code():
    for registered in ("reach_circle", "free_kick", "marl_envs/reach_circle-v0", "marl_envs.reach_circle_v0"):
        assert not is_code_env_id(registered)
    assert not is_code_env_id("marl_envs.free_kick_v0:parallel_env")  # a registered env's own entry point
    assert not is_code_env_id("marl_envs.matrix_game_v0:parallel_env")  # the matrix game, registered too
    assert is_code_env_id("os:system") and is_code_env_id("mpe2.simple_spread_v3:parallel_env")


def test_a_config_the_user_names_may_run_code_and_its_run_can_be_resumed(tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert main(["train", str(code_config(tmp_path)), *TINY, "--out", str(run_dir), "--no-plot"]) == 0
    # Same process: the user named this id, so the runs made from it need no flag.
    assert main(["evaluate", str(run_dir), "--episodes", "2"]) == 0
    config_module._trusted_env_ids.clear()  # a later command: a new process
    assert main(["evaluate", str(run_dir), "--episodes", "2"]) == 2
    assert "--trust-config" in error_line(capsys)
    assert main(["evaluate", str(run_dir), "--episodes", "2", "--trust-config"]) == 0
    config_module._trusted_env_ids.clear()
    assert main(["train", "--resume", str(run_dir), "--episodes", "6", "--no-plot", "--progress", "off"]) == 2
    assert "config.yaml: env.id" in error_line(capsys)
    resume = ["train", "--resume", str(run_dir), "--episodes", "6", "--no-plot", "--progress", "off"]
    assert main([*resume, "--trust-config"]) == 0


def test_a_run_directory_naming_code_is_refused_by_every_command(tmp_path, capsys):
    run_dir = circle_run(tmp_path)
    capsys.readouterr()
    marker = tmp_path / "ran"
    text = (run_dir / "config.yaml").read_text()
    text = text.replace("id: reach_circle", "id: os:system").replace(
        "kwargs: {}", f"kwargs: {{command: 'touch {marker}'}}"
    )
    (run_dir / "config.yaml").write_text(text)
    commands = [
        ["evaluate", str(run_dir), "--episodes", "1"],
        ["challenge", str(run_dir), "--challenger", "attacker", "--episodes", "1", "--eval-episodes", "1"],
        ["validate", str(run_dir)],
        ["train", "--resume", str(run_dir), "--progress", "off"],
    ]
    for command in commands:
        assert main(command) == 2, command
        line = error_line(capsys)
        assert f"{run_dir / 'config.yaml'}: env.id: 'os:system'" in line and "--trust-config" in line, line
    assert not marker.exists()  # nothing ran
    with pytest.raises(UntrustedConfigError):
        load_run_dir_config(run_dir)
    # Trusted, it does run, and what it returns (an int) is refused as no env.
    assert main(["evaluate", str(run_dir), "--episodes", "1", "--trust-config"]) == 2
    assert "returned int, not a PettingZoo ParallelEnv" in error_line(capsys)
    assert marker.exists()


@pytest.mark.parametrize(
    ("env_id", "expected"),
    [
        ("builtins:dict", "builtins:dict returned dict, not a PettingZoo ParallelEnv"),
        ("math:pi", "math.pi is a float, not a callable"),
        ("no_such_module_xyz:make", "cannot import module 'no_such_module_xyz'"),
        ("math:no_such_attr", "module 'math' has no 'no_such_attr'"),
        ("no_such_env_xyz", "unknown env 'no_such_env_xyz'"),
    ],
)
def test_an_env_target_that_is_not_a_parallel_env_factory_is_named(tmp_path, capsys, env_id, expected):
    assert main(["train", "--set", f"env.id={env_id}", *TINY, "--out", str(tmp_path / "x")]) == 2
    assert expected in error_line(capsys)
    assert not (tmp_path / "x").exists()


def test_sweep_workers_trust_what_the_sweep_trusts():
    trust_env_id("some.package:make_env")
    trust_env_id("reach_circle")  # registered: nothing to trust
    assert trusted_env_ids() == {"some.package:make_env"}
    seen = run_jobs(_trusted_in_worker, [0, 1], workers=2)
    assert seen == [["some.package:make_env"]] * 2


def _trusted_in_worker(job: int) -> list[str]:
    return sorted(trusted_env_ids())


# -- 2. the env's own refusals reach the user --------------------------------------------------------
@pytest.mark.parametrize(
    ("sets", "expected"),
    [
        (["env.kwargs.latency=-1"], "env.kwargs: reach_circle: latency must be non-negative, got -1"),
        (["env.kwargs.obs_mode=foo"], "env.kwargs: reach_circle: obs_mode must be one of"),
        (["env.id=free_kick", "env.kwargs.max_steps=0"], "env.kwargs: free_kick: max_steps"),
        (["env.kwargs.latncy=0.1"], "env.kwargs.latncy: reach_circle takes no argument 'latncy'"),
    ],
)
def test_env_values_are_refused_by_the_env_with_the_key_named(tmp_path, capsys, sets, expected):
    args = [item for s in sets for item in ("--set", s)]
    assert main(["train", *args, *TINY, "--out", str(tmp_path / "x")]) == 2
    line = error_line(capsys)
    assert expected in line and "unknown env" not in line
    if "latncy" in expected:
        assert "'latency'" in line and "'max_speed'" in line  # the valid arguments, from the signature


def test_make_env_wraps_the_env_errors():
    with pytest.raises(ValueError, match=r"^env.kwargs: reach_circle: latency"):
        make_env("reach_circle", {"latency": -1})
    with pytest.raises(TypeError, match=r"expected one of .*'length'"):
        make_env(CODE_ENV, {"lenght": 3})
    assert make_env(CODE_ENV, {"length": 3}).length == 3


def test_a_sweep_worker_s_env_error_is_one_line(tmp_path, capsys):
    sets = ["--set", "env.kwargs.latency=-1", "--set", "train.episodes=1"]
    assert main(["sweep", "--seeds", "0-1", "--workers", "2", *sets, "--out", str(tmp_path / "sw")]) == 2
    line = error_line(capsys)
    # Either job may fail first: the two run at once.
    assert re.search(r"job [01] \(seed [01]\) failed: env.kwargs: reach_circle: latency must be non-negative", line)


# -- 3. the CLI: files, names, flags ------------------------------------------------------------------
def test_config_files_that_are_not_configs(tmp_path, capsys):
    cases = {
        "dir": (tmp_path, "is a directory"),
        "binary": (tmp_path / "b.yaml", "not UTF-8 text (byte 0xff at offset 0)"),
        "latin-1": (tmp_path / "l.yaml", "not UTF-8 text (byte 0xe9 at offset 9)"),
        "yaml": (tmp_path / "y.yaml", "not valid YAML: line 2, column 1"),
    }
    (tmp_path / "b.yaml").write_bytes(b"\xff\xfe\x00binary")
    (tmp_path / "l.yaml").write_bytes("name: café\n".encode("latin-1"))
    (tmp_path / "y.yaml").write_text("seed: [1, 2\n")
    for name, (path, expected) in cases.items():
        assert main(["train", str(path)]) == 2, name
        line = error_line(capsys)
        assert f"{path}: " in line and expected in line, line


def test_duplicate_yaml_keys_are_refused_with_the_key_and_line(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text("seed: 1\ntrain:\n  episodes: 5\nseed: 2\n")
    with pytest.raises(ConfigError, match=r"d.yaml: .*line 4 \(first on line 1\): duplicate key 'seed'"):
        read_yaml(path)
    path.write_text("train: {episodes: 5, episodes: 6}\n")
    with pytest.raises(ConfigError, match="duplicate key 'episodes'"):
        read_yaml(path)
    # Merge keys may be overridden: that is what they are for.
    path.write_text("base: &b {episodes: 5, every: 1}\ntrain:\n  <<: *b\n  episodes: 7\n")
    assert read_yaml(path)["train"] == {"episodes": 7, "every": 1}


def test_alias_bombs_are_refused_not_expanded(tmp_path):
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 8)]
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join(lines) + "\n")
    started = time.perf_counter()
    with pytest.raises(ConfigError, match=r"laughs\.yaml: the config expands to more than"):
        read_yaml(path)
    assert time.perf_counter() - started < 30


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("name=../../x", "name: '../../x' is not a run name (it holds a path separator)"),
        ("name=a/b", "it holds a path separator"),
        ("name=..", "it holds '..'"),
        ('name=""', "name: '' is not a run name (it is empty)"),
        ("checkpoint.keep_at=[-5]", "checkpoint.keep_at[0]: expected a training episode >= 1, got -5"),
        ("checkpoint.keep_at=[10, 0]", "checkpoint.keep_at[1]"),
    ],
)
def test_run_names_and_keep_at_are_confined(tmp_path, capsys, monkeypatch, override, expected):
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--set", override, *TINY]) == 2
    assert expected in error_line(capsys)
    assert list(tmp_path.iterdir()) == []  # nothing written, inside runs/ or outside it


def test_out_naming_a_file_is_refused(tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("")
    for command in (["train", *TINY], ["sweep", "--seeds", "0", "--set", "train.episodes=1"]):
        assert main([*command, "--out", str(taken)]) == 2
        assert f"--out {taken}: {taken} is a file" in error_line(capsys)
    assert main(["train", *TINY, "--out", str(taken / "sub")]) == 2
    assert "is a file" in error_line(capsys)
    with pytest.raises(ValueError, match="is a file, not a directory"):
        ckpt.RunLock(taken).acquire()


def test_resume_refuses_a_negative_budget_and_garbage_metrics(tmp_path, capsys):
    run_dir = circle_run(tmp_path)
    assert main(["train", "--resume", str(run_dir), "--episodes", "-5"]) == 2
    assert "--episodes -5: expected a total episode budget >= 0" in error_line(capsys)
    with pytest.raises(ValueError, match="--episodes -5"):
        Trainer.resume(run_dir, episodes=-5)
    metrics = run_dir / "metrics.jsonl"
    lines = metrics.read_text().splitlines(keepends=True)
    lines[1] = "{" + "x" * (len(lines[1]) - 2) + "\n"  # the same length: the checkpoint's sizes still fit
    metrics.write_text("".join(lines))
    assert main(["train", "--resume", str(run_dir), "--episodes", "6", "--progress", "off"]) == 2
    assert f"{metrics}: line 2: not a JSON metrics row" in error_line(capsys)


def test_seed_ranges_parse_in_linear_time_and_have_a_ceiling():
    started = time.perf_counter()
    assert len(parse_seeds("0-99999")) == 100_000
    assert parse_seeds("5-7,0-9") == [5, 6, 7, 0, 1, 2, 3, 4, 8, 9]
    with pytest.raises(ValueError, match="more than 100000 seeds"):
        parse_seeds("0-100000000")
    with pytest.raises(ValueError, match="more than 100000 seeds"):
        parse_seeds(",".join(["0-99999"] * 1000))  # repeats count: no quadratic work hides in them
    assert time.perf_counter() - started < 5


def test_ray_without_a_cluster_is_one_line(tmp_path, capsys, monkeypatch):
    ray = pytest.importorskip("ray")

    def no_cluster(*args, **kwargs):
        raise ConnectionError("Could not find any running Ray instance.\nPlease specify the one to connect to.")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", no_cluster)
    sets = ["--set", "train.episodes=1"]
    out = str(tmp_path / "sw")
    assert main(["sweep", "--seeds", "0", *sets, "--backend", "ray", "--address", "auto", "--out", out]) == 2
    line = error_line(capsys)
    assert "--address auto: no Ray cluster could be reached (Could not find any running Ray instance.)" in line


def test_validate_refuses_a_run_that_is_not_a_free_kick(tmp_path, capsys):
    run_dir = circle_run(tmp_path)
    for extra in ([], ["--history-only"]):
        assert main(["validate", str(run_dir), *extra]) == 2
        line = error_line(capsys)
        assert "trained on env 'reach_circle', not the free kick" in line and "did not converge" not in line


# -- 4. forged checkpoints with a valid checksum ------------------------------------------------------
def forge(tree: str | bytes, arrays: dict[str, np.ndarray] | None = None, compressed: bool = False) -> bytes:
    """A checkpoint file with any tree and arrays, and a correct header and checksum."""
    buffer = io.BytesIO()
    raw = tree.encode() if isinstance(tree, str) else tree
    save = np.savez_compressed if compressed else np.savez
    save(buffer, __tree__=np.frombuffer(raw, dtype=np.uint8), **(arrays or {}))
    payload = buffer.getvalue()
    header = {"version": 1, "sha256": hashlib.sha256(payload).hexdigest(), "payload_bytes": len(payload)}
    return ckpt.MAGIC + json.dumps(header).encode() + b"\n" + payload


@pytest.mark.parametrize(
    ("tree", "arrays", "expected"),
    [
        ('{"w": {"__array__": 0}}', {}, "root.w: refers to array 0, which the file does not hold"),
        ("[" * 100_000 + "]" * 100_000, {}, "nested deeper than 64 levels"),
        ("[" * 70 + "]" * 70, {}, "nested deeper than 64 levels"),
        ('{"t": {"__tensor__": 0, "dtype": "load"}}', {"a0": np.zeros(2)}, "tensor dtype 'load'"),
        ('{"t": {"__tensor__": 0, "dtype": "float32"}}', {"a0": np.zeros(2)}, "a float32 tensor stored as a float64"),
        ('{"s": {"__scalar__": 0}}', {"a0": np.zeros(3)}, "a scalar stored as an array of shape (3,)"),
        ('{"r": {"__array__": 0}}', {"a0": np.zeros(2, dtype=[("x", "f4")])}, "root.r: array of dtype"),
        ('{"e": {"__evil__": 1}}', {}, "root.e: unknown node '__evil__'"),
        ('{"f": {"__float__": "os"}}', {}, "'os' is not a stored float"),
        ('{"d": {"__dict__": [[true, 1]]}}', {}, "entry 0 is not a [str or int key, value] pair"),
        ('{"w": {"__array__": 0}}', {"a0": np.zeros(2), "extra": np.zeros(1)}, "unexpected entry 'extra'"),
    ],
)
def test_forged_trees_are_refused_naming_the_file_and_field(tmp_path, tree, arrays, expected):
    path = tmp_path / "forged.ckpt"
    path.write_bytes(forge(tree, arrays))
    with pytest.raises(ckpt.CheckpointError) as info:
        ckpt.load(path)
    assert str(path) in str(info.value) and expected in str(info.value)


def test_a_tree_within_the_depth_limit_loads():
    nested = "[" * 60 + "]" * 60
    value = ckpt.decode_state(forge(nested), "ok")
    for _ in range(59):
        value = value[0]
    assert value == []


def test_an_archive_that_inflates_is_refused(tmp_path):
    path = tmp_path / "bomb.ckpt"
    path.write_bytes(forge('{"w": {"__array__": 0}}', {"a0": np.zeros(4_000_000)}, compressed=True))
    with pytest.raises(ckpt.CheckpointError, match="inflates to"):
        ckpt.load(path)


def _trainer_state(run_dir: Path) -> tuple[Path, dict]:
    path = sorted((run_dir / "checkpoints").glob("ep_*.ckpt"))[-1]
    return path, ckpt.load(path)


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda s: s.pop("learners"), "learners: missing"),
        (lambda s: s.update(episode="4"), "episode: expected an integer >= 0"),
        (lambda s: s.update(metrics_bytes={"metrics.jsonl": -1}), "metrics_bytes.metrics.jsonl"),
        (lambda s: s.update(csv_columns={"episodes.csv": [1, 2]}), "csv_columns.episodes.csv"),
        (lambda s: s["learners"]["attacker"].pop("rows"), "learners.attacker: the saved state has no 'rows'"),
        (lambda s: s["learners"]["attacker"].update(values=np.zeros((2, 2))), "does not fit this learner"),
    ],
)
def test_a_forged_trainer_checkpoint_is_refused_on_resume_and_evaluate(tmp_path, capsys, change, expected):
    run_dir = circle_run(tmp_path)
    path, state = _trainer_state(run_dir)
    change(state)
    ckpt.save(path, state)  # a valid checksum: ckpt.save writes one
    capsys.readouterr()
    assert main(["train", "--resume", str(run_dir), "--episodes", "6", "--progress", "off"]) == 2
    line = error_line(capsys)
    assert str(path) in line and expected in line, line
    if "learners." in expected or "learners:" in expected:
        assert main(["evaluate", str(run_dir), "--episodes", "1"]) == 2
        line = error_line(capsys)
        assert str(path.resolve()) in line, line


def test_an_init_checkpoint_without_learners_is_refused(tmp_path):
    path = tmp_path / "empty.ckpt"
    ckpt.save(path, {"kind": "marl-trainer"})
    config = load_run_config(None, ["train.progress=off", f"learners.attacker.init={path}"])
    with pytest.raises(ValueError, match="holds no learners"):
        Trainer(config)


def test_the_docs_say_a_code_env_id_runs_code():
    text = (Path(__file__).parents[1] / "docs" / "training.md").read_text()
    assert "this runs code" in text and "--trust-config" in text
