"""The local sweep backend and a tiny end-to-end reproduction."""

import dataclasses
import json
import math

import pytest

from agents.experiments.grawolf import Protocol, run
from agents.sweep import run_jobs


def test_results_come_back_in_job_order_from_worker_processes():
    finished = []
    results = run_jobs(math.sqrt, [16.0, 1.0, 9.0, 4.0], workers=2, on_done=lambda i, job, r, s: finished.append(i))
    assert results == [4.0, 1.0, 3.0, 2.0] and sorted(finished) == [0, 1, 2, 3]
    assert run_jobs(math.sqrt, [4.0], workers=1) == [2.0]


def test_a_failing_job_is_named_and_an_unknown_backend_refused():
    with pytest.raises(RuntimeError, match=r"job 1 \(-1.0\) failed"):
        run_jobs(math.sqrt, [1.0, -1.0], workers=2)
    with pytest.raises(ValueError, match="backend"):
        run_jobs(math.sqrt, [1.0], backend="slurm")


def test_a_tiny_reproduction_writes_the_tables_and_figures(tmp_path):
    protocol = Protocol(
        variants=("wolf",), seeds=1, episodes=8, freeze_at=(6, 8), challenger_episodes=4, eval_episodes=5, workers=1
    )
    summary = run(protocol, tmp_path)
    assert set(summary["variants"]["wolf"]) >= {"LvR", "RvL", "challenger_v_defender", "challenger_v_attacker"}
    assert summary["variants"]["wolf"]["challenger_v_defender"]["n"] == 1
    # One row per table: v random and challengers, exploitability, the winning-rate shares.
    assert (tmp_path / "results.md").read_text().count("| wolf |") == 3
    assert (tmp_path / "figure2.png").exists() and (tmp_path / "figure3.png").exists()
    # A rerun finds everything done and gives the same numbers.
    again = run(protocol, tmp_path)
    assert json.dumps(again["variants"]) == json.dumps(summary["variants"])
    # The second design writes its summary beside the first one's, not over it.
    default_table = (tmp_path / "results.md").read_text()
    run(dataclasses.replace(protocol, challenger_variant="same"), tmp_path)
    assert (tmp_path / "results_challengers_same.md").exists()
    assert (tmp_path / "figure3_challengers_same.png").exists()
    assert (tmp_path / "results.md").read_text() == default_table
