"""The local sweep backend, the one training job, and the GraWoLF reproduction: its config and a tiny run."""

import dataclasses
import json
import math

import pytest

from agents.experiments.grawolf import VARIANTS, ReproduceConfig, run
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
    protocol = ReproduceConfig(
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


# -- the reproduce config (configs/reach_circle/reproduce_grawolf.yaml) ------------------------------
def test_the_grawolf_yaml_holds_the_built_in_paper_protocol():
    from agents.experiments.grawolf import DEFAULT_CONFIG, load_config

    from_file = load_config(DEFAULT_CONFIG)
    assert from_file == load_config(None)
    assert from_file.freeze_at == (3000, 3500, 4000) and from_file.seeds == 9 and from_file.variants == VARIANTS
    # freeze_at: null keeps the paper's shape (75 %, 87.5 %, 100 %) on a smaller budget, as --episodes did.
    assert load_config(DEFAULT_CONFIG, ["episodes=60"]).freeze_at == (45, 52, 60)


def test_grawolf_config_errors_name_the_key_and_the_value():
    from agents.experiments.grawolf import load_config

    with pytest.raises(ValueError, match=r"unknown key 'seedz'.*'seeds'.*'learners'"):
        load_config(None, ["seedz=3"])
    with pytest.raises(ValueError, match=r"variants: expected distinct values .*got \['wolf', 'vdn'\]"):
        load_config(None, ["variants=[wolf, vdn]"])
    with pytest.raises(ValueError, match=r"episodes: expected an integer, got 'many'"):
        load_config(None, ["episodes=many"])
    with pytest.raises(ValueError, match=r"freeze_at: expected trials in 1..5 .*got \[10\]"):
        load_config(None, ["episodes=5", "freeze_at=[10]"])
    with pytest.raises(ValueError, match=r"challenger_variant: expected one of .*got 'vdn'"):
        load_config(None, ["challenger_variant=vdn"])
    with pytest.raises(ValueError, match=r"seeds: expected a value >= 1, got 0"):
        run(ReproduceConfig(seeds=0), "unused")  # a config built in Python is checked too


def test_grawolf_flags_are_aliases_of_config_keys_and_set_reaches_the_run_config(tmp_path):
    import argparse

    from agents.experiments.grawolf import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(
        ["--reproduce-config", "configs/reach_circle/reproduce_grawolf.yaml", "--set", "seeds=2", "--set",
         "episodes=100", "--episodes", "60", "--set", "learners.*.config.beta=0.3", "--variants", "wolf"]
    )  # fmt: skip
    config = config_from_args(args)
    assert config.seeds == 2 and config.episodes == 60  # the named flag wins over --set
    assert config.variants == ("wolf",) and config.freeze_at == (45, 52, 60)
    assert config.overrides == ("learners.*.config.beta=0.3",)  # a run-config key: the base config's override


# -- the one training job (agents/experiments/jobs.py) -----------------------------------------------
def test_the_training_job_trains_resumes_skips_and_refuses_another_config(tmp_path):
    from agents.experiments.jobs import check_jobs, train_job, train_run

    run_dir, log = tmp_path / "run", tmp_path / "run.log"
    tiny = ["checkpoint.every=5", "eval.every=0"]
    first = train_run(train_job(run_dir, overrides=tiny, episodes=10, log=log, label="a run", seed=7))
    assert first["status"] == "trained" and first["episodes"] == 10 and first["new"] == 10
    assert first["label"] == "a run" and first["seed"] == 7  # the caller's keys come back
    assert first["wall"] > 0 and first["cpu"] > 0 and "train/discounted/attacker" in first["final"]
    assert "episode 10/10" in log.read_text()  # progress lines go to the log file
    more = train_run(train_job(run_dir, overrides=tiny, episodes=15))
    assert more["status"] == "resumed" and (more["episodes"], more["new"]) == (15, 5)
    again = train_run(train_job(run_dir, overrides=tiny, episodes=15))
    assert again["status"] == "skipped (finished)" and again["new"] == 0 and again["final"] == more["final"]
    other = train_job(run_dir, overrides=[*tiny, "learners.attacker.config.beta=0.2"], episodes=15)
    with pytest.raises(ValueError, match=r"learners\.attacker\.config\.beta"):
        check_jobs([other])
    with pytest.raises(ValueError, match=r"learners\.attacker\.config\.beta"):
        train_run(other)
    with pytest.raises(TypeError, match="overrides"):
        train_job(run_dir, overrides="train.episodes=3")
    with pytest.raises(ValueError, match="episodes: expected an integer >= 0"):
        train_job(run_dir, episodes=-1)
