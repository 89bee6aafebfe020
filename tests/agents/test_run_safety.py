"""Nothing lost or silently wrong: late CSV columns, one writer per run directory, sweeps that end with
their parent, resume that checks before it writes, metrics that stay on disk, table labels from configs."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import ParallelEnv

from agents import checkpoint
from agents.checkpoint import RunLock, RunLockedError
from agents.cli import main
from agents.config import load_run_config
from agents.sweep import run_sweep
from agents.trainer import RunHistory, Trainer, episode_seed


# -- a tiny env whose outcome shows up only late ----------------------------------------------------
class OutcomeEnv(ParallelEnv):
    """One agent, two steps an episode; ``infos["a"]["outcome"]`` only for ``late_seeds`` (or ``always``)."""

    metadata = {"name": "outcome"}

    def __init__(self, late_seeds=(), always=False):
        self.possible_agents = ["a"]
        self.late_seeds, self.always = set(late_seeds), always

    def observation_space(self, agent):
        return spaces.Box(0, 10, (1,), np.float32)

    def action_space(self, agent):
        return spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        self.k, self.seed, self.agents = 0, seed, ["a"]
        return {"a": np.zeros(1, np.float32)}, {"a": {}}

    def step(self, actions):
        self.k += 1
        done = self.k >= 2
        info = {}
        if done and (self.always or self.seed in self.late_seeds):
            info["outcome"] = "goal"
        if done:
            self.agents = []
        obs = {"a": np.full(1, self.k, np.float32)}
        return obs, {"a": float(actions["a"])}, {"a": done}, {"a": False}, {"a": info}


def outcome_config(episodes, late_seeds=(), **sections):
    data = {
        "env": {"id": f"{__name__}:OutcomeEnv", "kwargs": {"late_seeds": list(late_seeds)}},
        "learners": {"a": {"type": "random", "agents": ["a"]}},
        "train": {"episodes": episodes, "progress": "off"},
        "eval": {"every": 0, "episodes": 3},
        **sections,
    }
    return load_run_config(data=data)


def csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as file:
        return list(csv.DictReader(file))


def jsonl_rows(run_dir: Path, kind: str) -> list[dict]:
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [r for r in rows if r["kind"] == kind]


def as_csv(row: dict, columns: list[str]) -> dict[str, str]:
    return {k: (repr(row[k]) if isinstance(row.get(k), float) else str(row.get(k, ""))) for k in columns}


# -- 2. every CSV carries every key any row has -----------------------------------------------------
def test_an_outcome_first_seen_in_a_late_row_gets_its_csv_column(tmp_path):
    run_dir = tmp_path / "run"
    trainer = Trainer(outcome_config(3), run_dir)
    trainer.run()
    trainer.evaluate_now()  # no outcome yet
    trainer.runner.env.always = True
    trainer.evaluate_now()  # outcome/goal first appears here
    trainer.config.train.episodes = 5
    trainer.run()  # and "outcome" in the episode rows
    for name, kind, key in (("evaluations.csv", "eval", "outcome/goal"), ("episodes.csv", "episode", "outcome")):
        header = (run_dir / name).read_text().splitlines()[0].split(",")
        assert key in header, name
        rows = jsonl_rows(run_dir, kind)
        assert key not in rows[0] and key in rows[-1]
        assert csv_rows(run_dir / name) == [as_csv(row, header) for row in rows], name


def test_a_resume_behind_a_widened_csv_ends_as_the_uninterrupted_run(tmp_path):
    # Episode 5 (seed index 4) is the first with an outcome; the newest checkpoint left is the one at 4,
    # so the resume must give episodes.csv back its narrower header before it goes on.
    late = [episode_seed(0, 4)]
    sections = {"checkpoint": {"every": 2, "keep": "all"}}
    Trainer(outcome_config(8, late, **sections), tmp_path / "whole").run()
    cut = tmp_path / "cut"
    Trainer(outcome_config(8, late, **sections), cut).run()
    for episode in (6, 8):
        (cut / "checkpoints" / f"ep_{episode:08d}.ckpt").unlink()
    assert "outcome" in (cut / "episodes.csv").read_text().splitlines()[0]  # widened after episode 4
    Trainer.resume(cut, progress=False).run()
    for name in ("metrics.jsonl", "episodes.csv", "evaluations.csv"):
        assert (cut / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name


# -- 3. one writer per run directory ----------------------------------------------------------------
def test_a_second_writer_of_a_run_directory_is_refused_naming_the_holder(tmp_path, capsys):
    run_dir = tmp_path / "run"
    sets = ["train.episodes=1000000", "checkpoint.every=20", "eval.every=0", "train.progress=off"]
    command = [sys.executable, "-m", "agents.cli", "train", "--out", str(run_dir), "--no-plot"]
    writer = subprocess.Popen([*command, *[x for s in sets for x in ("--set", s)]], stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not any((run_dir / "checkpoints").glob("ep_*.ckpt")):
            assert writer.poll() is None and time.monotonic() < deadline, "the first writer never got going"
            time.sleep(0.05)
        assert (run_dir / "run.lock").read_text().strip() == str(writer.pid)
        before = (run_dir / "metrics.jsonl").stat().st_size
        assert main(["train", "--resume", str(run_dir), "--no-plot", "--progress", "off"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and f"PID {writer.pid}" in err and "marl train: error:" in err
        with pytest.raises(RunLockedError, match=f"PID {writer.pid}"):
            Trainer(load_run_config(None, ["train.progress=off"]), run_dir)
        assert (run_dir / "metrics.jsonl").stat().st_size >= before  # the refused writers cut nothing
    finally:
        writer.kill()
        writer.wait()
    # The kernel drops the lock with its holder, kill -9 included: the run resumes.
    trainer = Trainer.resume(run_dir, episodes=None, progress=False)
    assert trainer.episode > 0
    trainer.close()


def test_two_writers_in_one_process_and_the_lock_after_a_run(tmp_path):
    run_dir = tmp_path / "run"
    first = Trainer(outcome_config(4), run_dir)
    with pytest.raises(RunLockedError, match=f"PID {os.getpid()}"):
        Trainer.resume(run_dir, progress=False)
    first.run()  # releases the lock at its end
    assert (run_dir / "run.lock").read_text() == ""  # an idle run directory's lock file is empty
    with RunLock(run_dir) as lock:
        with pytest.raises(RunLockedError):
            Trainer.resume(run_dir, progress=False)
        resumed = Trainer.resume(run_dir, episodes=6, progress=False, lock=lock)  # writes under the caller's lock
        resumed.run()
        assert lock.held  # the trainer does not release a lock it was given
    assert resumed.episode == 6


def test_a_sweep_job_on_a_locked_run_directory_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    sets = ["train.episodes=6", "eval.every=0", "checkpoint.every=3", "train.progress=off"]
    argv = ["sweep", "--seeds", "0-1", "--workers", "2", "--out", str(out), *[x for s in sets for x in ("--set", s)]]
    with RunLock(out / "seed_1"):
        assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "seed 1" in err and f"(PID {os.getpid()})" in err
    assert not (out / "seed_1" / "metrics.jsonl").exists()


# -- 4. a killed sweep leaves no workers ------------------------------------------------------------
def living_members(group: int) -> list[int]:
    """The processes of a process group that still run (a zombie waiting for its reaper has ended)."""
    if not Path("/proc/self/stat").exists():  # no /proc: ask the kernel whether the group has anyone
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return []
        return [group]
    living = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()  # after "pid (command)"
        except (OSError, IndexError):
            continue  # gone while we looked
        if int(fields[2]) == group and fields[0] not in ("Z", "X"):
            living.append(int(stat.parent.name))
    return living


def wait_for_a_checkpoint_per_seed(sweep: subprocess.Popen, out: Path) -> None:
    """Until both seeds' runs of a sweep into ``out`` have written a checkpoint (60 s at most)."""
    deadline = time.monotonic() + 60
    while not all(any((out / f"seed_{s}" / "checkpoints").glob("ep_*.ckpt")) for s in (0, 1)):
        assert sweep.poll() is None and time.monotonic() < deadline, "the sweep never got going"
        time.sleep(0.02)


def test_a_killed_sweep_ends_its_workers_and_its_rerun_equals_an_uninterrupted_one(tmp_path):
    sets = ["train.episodes=1500", "eval.every=500", "eval.episodes=3", "checkpoint.every=100", "train.progress=off"]
    args = ["sweep", "--seeds", "0-1", *[x for s in sets for x in ("--set", s)]]
    killed = tmp_path / "killed"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "agents.cli", *args, "--workers", "2", "--out", str(killed)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        wait_for_a_checkpoint_per_seed(sweep, killed)
        os.kill(sweep.pid, signal.SIGKILL)  # the parent only: its workers must go by themselves
        sweep.wait()
        deadline = time.monotonic() + 3
        while living_members(sweep.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not living_members(sweep.pid), "sweep workers outlived the sweep"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sweep.pid, signal.SIGKILL)
    assert not (killed / "summary.json").exists()
    assert main([*args, "--workers", "2", "--out", str(killed)]) == 0
    assert main([*args, "--workers", "1", "--out", str(tmp_path / "whole")]) == 0
    for seed in (0, 1):
        for name in ("metrics.jsonl", "episodes.csv", "evaluations.csv"):
            whole = (tmp_path / "whole" / f"seed_{seed}" / name).read_bytes()
            assert (killed / f"seed_{seed}" / name).read_bytes() == whole, (seed, name)


def test_ctrl_c_stops_a_sweep_and_its_workers_with_a_checkpoint_each(tmp_path):
    sets = ["train.episodes=100000", "eval.every=0", "checkpoint.every=50", "train.progress=off"]
    out = tmp_path / "out"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "agents.cli", "sweep", "--seeds", "0-1", "--workers", "2", "--out", str(out),
         *[x for s in sets for x in ("--set", s)]],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    try:
        wait_for_a_checkpoint_per_seed(sweep, out)
        os.killpg(sweep.pid, signal.SIGINT)  # what Ctrl-C at a terminal does: the whole foreground group
        _, err = sweep.communicate(timeout=30)
        assert sweep.returncode == 130 and b"rerun the same command" in err
        deadline = time.monotonic() + 3
        while living_members(sweep.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not living_members(sweep.pid)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sweep.pid, signal.SIGKILL)
    # each worker's run stopped after its episode with a checkpoint, and let go of its lock
    assert err.count(b"interrupted after episode") == 2
    for seed in (0, 1):
        assert (out / f"seed_{seed}" / "run.lock").read_text() == ""


# -- 5. resume checks before it writes --------------------------------------------------------------
SMALL = ["train.episodes=12", "checkpoint.every=4", "eval.every=6", "eval.episodes=2", "train.progress=off"]


def trained(run_dir: Path, overrides=SMALL) -> Path:
    Trainer(load_run_config(None, overrides), run_dir).run()
    return run_dir


def test_resume_refuses_a_config_yaml_that_is_not_the_checkpoints(tmp_path):
    run_dir = trained(tmp_path / "run")
    before = {name: (run_dir / name).read_bytes() for name in ("metrics.jsonl", "episodes.csv")}
    text = (run_dir / "config.yaml").read_text()
    (run_dir / "config.yaml").write_text(text.replace("beta: 0.5", "beta: 0.25", 1).replace("seed: 0", "seed: 3", 1))
    with pytest.raises(ValueError, match=r"differ in learners\.attacker\.config\.beta, seed"):
        Trainer.resume(run_dir, progress=False)
    assert {name: (run_dir / name).read_bytes() for name in before} == before  # nothing was written
    # the budget and the display are no part of the check: --episodes changes the budget
    (run_dir / "config.yaml").write_text(text.replace("progress: false", "progress: lines"))
    Trainer.resume(run_dir, episodes=14, progress=False).run()
    assert load_run_config(run_dir / "config.yaml").train.episodes == 14  # the directory says what it holds
    with pytest.raises(ValueError, match="already trained 14 episodes"):
        Trainer.resume(run_dir, episodes=10, progress=False)


def test_resume_refuses_metrics_shorter_than_the_checkpoint_and_cuts_longer_ones(tmp_path):
    run_dir = trained(tmp_path / "run")
    whole = (run_dir / "metrics.jsonl").read_bytes()
    with open(run_dir / "metrics.jsonl", "ab") as file:
        file.write(b'{"kind": "episode", "episode": 13')  # a row cut off by a kill: dropped
    trainer = Trainer.resume(run_dir, progress=False)
    assert (run_dir / "metrics.jsonl").read_bytes() == whole
    trainer.close()
    lines = (run_dir / "episodes.csv").read_text().splitlines(keepends=True)
    (run_dir / "episodes.csv").write_text("".join(lines[:-2]))
    with pytest.raises(ValueError, match=r"episodes\.csv holds \d+ bytes, fewer than the \d+"):
        Trainer.resume(run_dir, progress=False)


def test_resume_removes_stale_temporaries_and_checkpoints_fsync_the_metrics(tmp_path, monkeypatch):
    synced = []
    real_fsync = checkpoint.fsync_file
    monkeypatch.setattr(checkpoint, "fsync_file", lambda path: (synced.append(Path(path).name), real_fsync(path)))
    run_dir = trained(tmp_path / "run")
    assert synced == ["metrics.jsonl", "episodes.csv", "evaluations.csv"] * 3  # checkpoints at 4, 8, 12
    stale = [run_dir / "checkpoints" / ".ep_00000016.ckpt.tmp-99999", run_dir / ".episodes.csv.tmp-4242"]
    for path in stale:
        path.write_bytes(b"half a write")
    keep = run_dir / "checkpoints" / "notes.tmp"  # not a temporary of ours
    keep.write_text("mine")
    Trainer.resume(run_dir, progress=False).close()
    assert not any(path.exists() for path in stale) and keep.exists()


def test_a_sweep_rerun_with_another_config_is_refused_or_extended_never_reused(tmp_path, capsys):
    tiny = ["eval.every=6", "eval.episodes=2", "checkpoint.every=6", "train.progress=off"]
    args = ["sweep", "--seeds", "0", "--workers", "1", "--out", str(tmp_path / "out")]
    sets = [x for s in tiny for x in ("--set", s)]
    assert main([*args, *sets, "--set", "train.episodes=12"]) == 0
    run_dir = tmp_path / "out" / "seed_0"
    finished = (run_dir / "metrics.jsonl").read_bytes()
    capsys.readouterr()
    # another hyperparameter: refused before any run starts, naming the key
    assert main([*args, *sets, "--set", "train.episodes=12", "--set", "learners.*.config.beta=0.3"]) == 2
    err = capsys.readouterr().err
    assert "learners.attacker.config.beta" in err and str(run_dir) in err
    assert (run_dir / "metrics.jsonl").read_bytes() == finished
    # fewer episodes than it has: refused; more: the run goes on, as a fresh run of that budget would
    assert main([*args, *sets, "--set", "train.episodes=6"]) == 2
    assert "more than the planned train.episodes=6" in capsys.readouterr().err
    assert main([*args, *sets, "--set", "train.episodes=18"]) == 0
    assert "seed 0: resumed" in capsys.readouterr().out
    fresh = tmp_path / "fresh"
    run_sweep(None, [0], [], fresh, workers=1, overrides=[*tiny, "train.episodes=18"])
    for name in ("metrics.jsonl", "episodes.csv", "evaluations.csv"):
        assert (run_dir / name).read_bytes() == (fresh / "seed_0" / name).read_bytes(), name
    assert load_run_config(run_dir / "config.yaml").train.episodes == 18


# -- 6. metrics stream from the files ---------------------------------------------------------------
def test_resuming_a_long_run_keeps_a_bounded_window_not_every_row(tmp_path):
    def resume_memory(episodes: int) -> tuple[int, Trainer]:
        run_dir = tmp_path / f"run_{episodes}"
        sets = [f"train.episodes={episodes}", "checkpoint.every=0", "eval.every=0", "train.progress=off"]
        Trainer(load_run_config(None, sets), run_dir).run()
        tracemalloc.start()
        try:
            trainer = Trainer.resume(run_dir, progress=False)
            held = tracemalloc.get_traced_memory()[0]  # what the resumed trainer keeps (not the load's peak)
        finally:
            tracemalloc.stop()
        trainer.close()
        return held, trainer

    short_held, _ = resume_memory(50)
    long_held, trainer = resume_memory(1000)
    assert isinstance(trainer.history, RunHistory) and len(trainer.history) == 1000
    assert len(trainer.recent.tail) <= 5 and len(trainer.recent.headline) == 100  # the display's window, nothing more
    # Holding 950 more rows (about 1 kB each as dicts) would add about 1 MB; the window adds nothing.
    assert long_held - short_held < 200_000, (short_held, long_held)
    rows = [json.loads(line) for line in (tmp_path / "run_1000" / "metrics.jsonl").read_text().splitlines()]
    assert trainer.history == rows and rows == trainer.history  # the rows are all there, read from the file
    assert trainer.history[-1] == rows[-1] and trainer.history[10:13] == rows[10:13]
    assert trainer.history[::-400] == rows[::-400]


# -- 7. table labels from the runs' configs ---------------------------------------------------------
def test_reduced_ddpg_table_labels_runs_by_their_configured_episodes(tmp_path, capsys):
    pytest.importorskip("torch")
    tiny = [
        "seeds=[0]",
        "approaches=[jal]",
        "episodes=3",  # validated at 2 only: the last validation is not the run's length
        "checkpoint_every=3",
        "return_window=2",
        "run_overrides=[eval.every=2, eval.episodes=2, 'learners.*.config.batch_size=32', "
        "'learners.*.config.learning_starts=32', 'learners.*.config.buffer_size=1000']",
    ]
    out = tmp_path / "repro"
    assert main(["reproduce", "ddpg", "--out", str(out), "--no-plots", *[x for s in tiny for x in ("--set", s)]]) == 0
    assert "| JAL | 1 x 3 |" in (out / "table.md").read_text()


def test_run_history_is_a_sequence_of_the_written_rows(tmp_path):
    path = tmp_path / "metrics.jsonl"
    rows = [{"kind": "episode", "episode": i} for i in range(6)]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows) + '{"kind": "episode", "episode": 6}\n')
    history = RunHistory(path, 6)  # the seventh line is not (yet) part of it
    assert list(history) == rows and history == rows and len(history) == 6
    assert history[-2] == rows[-2] and history[1:4] == rows[1:4] and history[::-2] == rows[::-2]
    with pytest.raises(IndexError):
        history[6]
    assert history != rows[:5] and RunHistory(path, 0) == []
