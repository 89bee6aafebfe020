"""`marl sweep`: seed/grid sweeps of a training config, on the local process pool or on Ray."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.cli import main
from agents.config import ConfigError
from agents.sweep import parse_grid, parse_seeds, plan_sweep, run_jobs, run_sweep

TINY = ["train.episodes=24", "eval.every=12", "eval.episodes=3", "checkpoint.every=6", "train.progress=lines"]


def run_files(run_dir: Path) -> dict[str, bytes]:
    """Every file of a run directory by relative path (checkpoints included)."""
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}


def test_seed_and_grid_syntax():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("0-2,7,1") == [0, 1, 2, 7]
    with pytest.raises(ValueError, match="not a seed or a range"):
        parse_seeds("a-b")
    assert parse_grid(["learners.attacker.config.beta=0.2,0.5"]) == [("learners.attacker.config.beta", ["0.2", "0.5"])]
    with pytest.raises(ValueError, match="key=value1,value2"):
        parse_grid(["beta"])
    with pytest.raises(ValueError, match="--seeds"):
        parse_grid(["seed=1,2"])


def test_plan_is_the_grid_times_the_seeds_and_checks_the_config(tmp_path):
    grid = parse_grid(["learners.attacker.config.beta=0.2,0.5"])
    jobs = plan_sweep(None, [0, 1], grid, tmp_path, overrides=TINY)
    assert [Path(j["run_dir"]).relative_to(tmp_path).as_posix() for j in jobs] == [
        "learners.attacker.config.beta=0.2/seed_0",
        "learners.attacker.config.beta=0.2/seed_1",
        "learners.attacker.config.beta=0.5/seed_0",
        "learners.attacker.config.beta=0.5/seed_1",
    ]
    with pytest.raises(ConfigError, match="no_such_key"):
        plan_sweep(None, [0], parse_grid(["train.no_such_key=1,2"]), tmp_path)


def test_a_grid_over_both_learners_gives_one_distinct_config_per_point(tmp_path):
    # Both circle learners share one YAML anchor; each grid point must still be its own config.
    from agents.config import load_run_config, to_dict

    grid = parse_grid(["learners.attacker.config.beta=0.2,0.5", "learners.defender.config.beta=0.2,0.5"])
    jobs = plan_sweep(None, [0], grid, tmp_path, overrides=TINY)
    configs = [load_run_config(j["config"], overrides=j["overrides"]) for j in jobs]
    betas = [(c.learners["attacker"].config.beta, c.learners["defender"].config.beta) for c in configs]
    assert betas == [(0.2, 0.2), (0.2, 0.5), (0.5, 0.2), (0.5, 0.5)]
    assert len({str(to_dict(c)) for c in configs}) == len(jobs) == 4


def test_local_and_ray_backends_give_identical_run_directories(tmp_path):
    pytest.importorskip("ray")
    local = run_sweep(None, [0, 1], [], tmp_path / "local", backend="local", workers=2, overrides=TINY)
    on_ray = run_sweep(None, [0, 1], [], tmp_path / "ray", backend="ray", workers=2, overrides=TINY)
    for seed in (0, 1):
        a, b = run_files(tmp_path / "local" / f"seed_{seed}"), run_files(tmp_path / "ray" / f"seed_{seed}")
        assert a.keys() == b.keys() and "metrics.jsonl" in a
        assert a == b, [name for name in a if a[name] != b[name]]
    strip = lambda s: {k: {**v, "run_dirs": None} for k, v in s["points"].items()}  # noqa: E731
    assert strip(local) == strip(on_ray)
    assert (tmp_path / "ray" / "summary.md").read_text() == (tmp_path / "local" / "summary.md").read_text()


def test_ray_backend_without_ray_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` fail
    with pytest.raises(RuntimeError, match=r"pip install 'marl-envs\[ray\]'"):
        run_jobs(abs, [1], backend="ray")


def test_a_killed_sweep_resumes_and_ends_as_an_uninterrupted_one(tmp_path):
    overrides = ["train.episodes=400", "eval.every=100", "eval.episodes=3", "checkpoint.every=50"]
    args = ["sweep", "--seeds", "0-1", "--workers", "1", *[x for o in overrides for x in ("--set", o)]]
    main([*args, "--out", str(tmp_path / "whole")])

    killed_out = tmp_path / "killed"
    command = [sys.executable, "-m", "agents.cli", *args, "--out", str(killed_out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    first_checkpoint = killed_out / "seed_0" / "checkpoints"
    deadline = time.monotonic() + 120
    while not any(first_checkpoint.glob("ep_*.ckpt")) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert not (killed_out / "summary.json").exists()  # it really died mid-way

    assert main([*args, "--out", str(killed_out)]) == 0
    for seed in (0, 1):
        whole = run_files(tmp_path / "whole" / f"seed_{seed}")
        resumed = run_files(killed_out / f"seed_{seed}")
        assert whole["metrics.jsonl"] == resumed["metrics.jsonl"]
        assert whole["episodes.csv"] == resumed["episodes.csv"]


def test_cli_sweep_writes_a_summary_and_skips_finished_runs(tmp_path, capsys):
    args = ["sweep", "--seeds", "0-1", "--out", str(tmp_path), *[x for o in TINY for x in ("--set", o)]]
    assert main(args) == 0
    first = (tmp_path / "summary.json").read_text()
    assert "eval/discounted/attacker/mean" in first
    assert (tmp_path / "summary.md").exists()
    capsys.readouterr()
    assert main(args) == 0
    assert "skipped (finished)" in capsys.readouterr().out
    assert (tmp_path / "summary.json").read_text() == first


def test_reproduce_ddpg_takes_the_ray_backend_and_gives_the_local_results(tmp_path):
    pytest.importorskip("ray")
    pytest.importorskip("torch")
    tiny = [
        "seeds=[0]",
        "episodes=4",
        "checkpoint_every=2",
        "return_window=2",
        "run_overrides=[eval.every=2, eval.episodes=2, 'learners.*.config.batch_size=32', "
        "'learners.*.config.learning_starts=32', 'learners.*.config.buffer_size=1000']",
    ]
    sets = [arg for item in tiny for arg in ("--set", item)]
    for backend in ("local", "ray"):
        out = tmp_path / backend
        assert main(["reproduce", "ddpg", "--out", str(out), "--no-plots", "--backend", backend, *sets]) == 0
    for run in ("il/seed_0", "jal/seed_0"):
        assert (
            run_files(tmp_path / "local" / run)["metrics.jsonl"] == run_files(tmp_path / "ray" / run)["metrics.jsonl"]
        )
