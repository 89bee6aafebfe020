"""`marl reproduce ddpg` end to end on a tiny budget: runs, resume, table, curves and trajectory plots."""

import dataclasses
import json

import numpy as np
import pytest

from agents.cli import main
from agents.config import ConfigError, load_run_config
from agents.experiments.ddpg import (
    PAPER,
    PRESETS,
    add_arguments,
    best_run,
    config_from_args,
    format_run_table,
    format_table,
    load_config,
    milestone_cell,
    summarise_approach,
    training_goals,
)
from agents.experiments.free_kick_validation import RunValidation, Validation, first_reaching

TINY = [
    "seeds=[0,1]",
    "episodes=4",
    "jobs=1",
    "checkpoint_every=2",
    "return_window=2",
    "run_overrides=[eval.every=2, eval.episodes=2, 'learners.*.config.batch_size=32', "
    "'learners.*.config.learning_starts=32', 'learners.*.config.buffer_size=1000']",
]


def test_reproduce_ddpg_runs_every_seed_and_writes_table_curves_and_trajectories(tmp_path, capsys):
    out = tmp_path / "repro"
    argv = ["reproduce", "ddpg", "--out", str(out)] + [arg for item in TINY for arg in ("--set", item)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| IL | 2 x 4 | 0/2 |" in printed and "| JAL | 2 x 4 |" in printed
    # the per-run table: no training goal in 4 episodes, no validation at 0.8
    assert "| JAL seed 1 | - | 0 | - | 0 of 2 |" in printed and "JAL: 0 of 2 runs reach 0.8." in printed
    results = json.loads((out / "results.json").read_text())
    assert set(results["runs"]) == {"il/seed_0", "il/seed_1", "jal/seed_0", "jal/seed_1"}
    for run in results["runs"].values():
        assert [episode for episode, _ in run["goal_rates"]] == [2, 4]
    jal = results["approaches"]["jal"]
    assert jal["runs"] == 2 and sum(jal["final_outcomes"].values()) == 2 * 50  # final policies, team reward
    assert results["runs"]["il/seed_0"]["final_team_validation"]["return_kind"] == "team"
    for name in ("table.md", "goal_rate.png", "training_return.png", "trajectory_il.png", "trajectory_jal.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "il" / "seed_0" / "checkpoints" / "ep_00000004.ckpt").exists()
    # a larger budget resumes the runs that are there instead of starting over
    more = [*TINY[:1], "episodes=6", *TINY[2:]]
    argv = ["reproduce", "ddpg", "--out", str(out), "--no-plots"] + [arg for item in more for arg in ("--set", item)]
    assert main(argv) == 0
    assert "2 new" in capsys.readouterr().out
    results = json.loads((out / "results.json").read_text())
    assert [e for e, _ in results["runs"]["jal/seed_1"]["goal_rates"]] == [2, 4, 6]


def test_best_run_prefers_success_then_goal_rate():
    def verdict(success, final, best, converged, final_return=0.0):
        return RunValidation(success, converged, final, best, None, 10, 2000, final_return)

    runs = {0: verdict(False, 0.4, 0.6, None), 1: verdict(True, 1.0, 1.0, 1800), 2: verdict(True, 1.0, 1.0, 1200)}
    assert best_run(runs) == 2  # both perfect: the earlier convergence
    assert best_run({0: verdict(False, 0.0, 0.0, None), 3: verdict(False, 0.1, 0.1, None)}) == 3
    no_goals = {0: verdict(False, 0.0, 0.0, None, 1.0), 1: verdict(False, 0.0, 0.0, None, 3.5)}
    assert best_run(no_goals) == 1  # nobody scores: the highest return
    assert best_run({}) is None
    assert PAPER["il"]["successes"] == 2 and PAPER["jal"]["successes"] == 6


def test_reproduce_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="approaches"):
        load_config(None, ["approaches=[vdn]"])
    with pytest.raises(ConfigError, match="seeds"):
        load_config(None, ["seeds=[1,1]"])
    with pytest.raises(ConfigError, match=r"episodes: expected a value >= 1"):
        load_config(None, ["episodes=0"])
    with pytest.raises(ConfigError, match="unknown key"):
        load_config(None, ["budget=5"])
    with pytest.raises(ConfigError, match=r"unknown key 'budget'.*'episodes'.*'learners'"):
        load_config(None, ["budget.more=5"])  # neither a reproduce key nor a run-config one
    # A run-config key goes to run_overrides, after the file's own.
    config = load_config(None, ["run_overrides=[eval.episodes=2]", "train.progress=off", "episodes=9"])
    assert config.run_overrides == ["eval.episodes=2", "train.progress=off"] and config.episodes == 9


def _parse(argv):
    import argparse

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(argv)


def test_the_approach_flag_picks_the_efficient_configs_with_or_without_their_file(tmp_path, monkeypatch):
    paper, efficient = config_from_args(_parse([])), config_from_args(_parse(["--approach", "efficient"]))
    assert paper.jal_config == "configs/free_kick/ddpg_jal.yaml" and paper.jobs == 2  # the file's jobs
    assert efficient.il_config == "configs/free_kick/ddpg_il_efficient.yaml"
    assert efficient.jal_config == "configs/free_kick/ddpg_jal_efficient.yaml"
    assert (efficient.seeds, efficient.episodes) == (list(range(10)), 50_000)
    # Flags are the keys' short spellings and win over --set: --workers is jobs, --full the paper's budget.
    args = _parse(["--approach", "efficient", "--set", "jobs=3", "--workers", "4", "--full"])
    assert (config_from_args(args).jobs, config_from_args(args).episodes) == (4, 400_000)
    assert config_from_args(_parse(["--config", "configs/free_kick/reproduce_ddpg_efficient.yaml"])) == efficient
    # Outside a clone (no configs/ here) the built-in keys stand in for the file.
    monkeypatch.chdir(tmp_path)
    built_in = config_from_args(_parse(["--approach", "efficient"]))
    assert built_in.jal_config == efficient.jal_config and built_in.jobs == 1  # the dataclass's default
    assert PRESETS["efficient"].out == "runs/reproduce_ddpg_efficient"


# -- the summary table's milestones, on synthetic validation histories ----------------------------------
def _history(rates, every=200):
    return [Validation((k + 1) * every, 50, rate) for k, rate in enumerate(rates)]


def test_milestones_median_range_and_not_reached():
    histories = {
        0: _history([0.0, 0.1, 0.6, 1.0, 1.0]),  # first goal 400, 0.5 at 600, perfect at 800
        1: _history([0.0, 0.0, 0.02, 0.5, 0.9]),  # first goal 600, 0.5 at 800, never perfect
        2: _history([0.0, 0.04, 0.0, 0.0, 0.0]),  # one goal at 400, then none
        3: _history([0.0, 0.0, 0.0, 0.0, 0.0]),  # no goal at all
    }
    summary = summarise_approach(histories, episodes={seed: 1000 for seed in histories})
    assert summary.first_goal_episodes == [400, 600, 400, None]
    assert summary.half_goal_rate_episodes == [600, 800, None, None]
    assert summary.perfect_episodes == [800, None, None, None] and summary.successes == 1
    assert summary.final_goal_rate_mean == pytest.approx(np.mean([1.0, 0.9, 0.0, 0.0]))
    assert summary.final_goal_rate_std == pytest.approx(np.std([1.0, 0.9, 0.0, 0.0]))
    assert milestone_cell(summary.first_goal_episodes) == "400 (400-600); not reached (1 of 4)"
    assert milestone_cell(summary.half_goal_rate_episodes) == "700 (600-800); not reached (2 of 4)"
    assert milestone_cell(summary.perfect_episodes) == "800; not reached (3 of 4)"
    assert milestone_cell([None, None]) == "not reached (2 of 2)"
    assert milestone_cell([1200, 200, 400]) == "400 (200-1200)"  # all reached: no "not reached"
    assert milestone_cell([]) == "-"

    table = format_table({"approaches": {"jal": dataclasses.asdict(summary)}})
    row = next(line for line in table.splitlines() if line.startswith("| JAL |"))
    assert row == (
        "| JAL | 4 x 1000 | 1/4 | 400 (400-600); not reached (1 of 4) | 700 (600-800); not reached (2 of 4) "
        "| 800; not reached (3 of 4) | 0.47 ± 0.48 | - | - |"
    )
    paper = next(line for line in table.splitlines() if line.startswith("| JAL, paper |"))
    assert "| 6/10 |" in paper and "about 300K" in paper
    assert "goal rate ≥ 0.5" in table.splitlines()[0]


def test_the_run_table_counts_the_validations_at_the_bar_and_the_runs_that_reach_it():
    rates = [0.0, 0.5, 0.82, 0.7, 0.84, 0.84] + [0.6] * 9  # 15 validations, every 200 episodes
    runs = {
        "jal/seed_3": {
            "goal_rates": [[200 * (k + 1), r] for k, r in enumerate(rates)],
            "final_team_validation": {"mean_return": 21.5},
            "first_training_goal": 4396,
            "early_training_goals": 47,
        },
        # never at 0.8, no team validation, written before the training goals were recorded
        "jal/seed_4": {"goal_rates": [[200, 0.0], [400, 0.78]]},
        "jal/seed_5": {"goal_rates": [[200, 0.0]], "first_training_goal": None, "early_training_goals": 0},
    }
    table = format_run_table({"runs": runs}).splitlines()
    assert table[0].startswith(
        "| run | first training goal | training goals in the first 10000 episodes | first validation ≥ 0.8 "
        "| validations ≥ 0.8 | best validation (episode) |"
    )
    # first at 600; 3 of 15 at or above 0.8; best 0.84 first at 1000; the last ten average 0.624
    assert table[2] == "| JAL seed 3 | 4396 | 47 | 600 | 3 of 15 | 0.84 (1000) | 0.62 | 0.60 | 21.50 |"
    assert table[3] == "| JAL seed 4 | - | - | - | 0 of 2 | 0.78 (400) | 0.39 | 0.78 | - |"
    assert table[4] == "| JAL seed 5 | - | 0 | - | 0 of 1 | 0.00 (200) | 0.00 | 0.00 | - |"
    assert table[-1] == "JAL: 1 of 3 runs reach 0.8."
    assert "| JAL seed 4 | - | - | 400 |" in format_run_table({"runs": runs}, high=0.75)
    with pytest.raises(ValueError, match=r"goal_rate: expected a number in \(0, 1\], got 0"):
        format_run_table({"runs": runs}, high=0)


def test_training_goals_are_the_first_scoring_episode_and_the_early_count():
    outcomes = {3: "goal", 5: "out", 8: "goal", 11: "goal", 12: "goal"}
    rows = [{"kind": "episode", "episode": k, "outcome": outcomes.get(k, "out")} for k in range(1, 14)]
    rows.insert(4, {"kind": "eval", "episode": 4, "outcome/goal": 50})  # validations are not training goals
    assert training_goals(rows, early=10) == (3, 2)  # goals at 3 and 8 in the first 10; 11 and 12 after
    assert training_goals(rows, early=11) == (3, 3)  # the window's last episode counts
    assert training_goals([r for r in rows if r.get("outcome") != "goal"]) == (None, 0)


def test_first_reaching_takes_a_goal_rate_in_the_unit_interval():
    history = _history([0.0, 0.5, 1.0])
    assert first_reaching(history, 0.5) == 400 and first_reaching(history, 1.0) == 600
    assert first_reaching(history[:1], 0.5) is None
    with pytest.raises(ValueError, match=r"goal_rate: expected a number in \(0, 1\], got 0"):
        first_reaching(history, 0)
    with pytest.raises(ValueError, match="goal_rate"):
        first_reaching(history, 1.5)
    with pytest.raises(ValueError, match="histories"):
        summarise_approach({})


def test_reproduce_ddpg_efficient_end_to_end_on_a_tiny_budget(tmp_path, capsys):
    out = tmp_path / "efficient"
    sets = [arg for item in ["seeds=[0]", *TINY[1:]] for arg in ("--set", item)]
    assert main(["reproduce", "ddpg", "--approach", "efficient", "--out", str(out), "--no-plots", *sets]) == 0
    printed = capsys.readouterr().out
    assert "| IL | 1 x 4 | 0/1 | not reached (1 of 1) | not reached (1 of 1) | not reached (1 of 1) |" in printed
    assert "| JAL, paper | 10 x 400000 | 6/10 |" in printed
    results = json.loads((out / "results.json").read_text())
    assert results["config"]["jal_config"] == "configs/free_kick/ddpg_jal_efficient.yaml"
    assert results["approaches"]["jal"]["perfect_episodes"] == [None]
    assert (out / "results.md").read_text() == (out / "table.md").read_text()
    recorded = load_run_config(out / "jal" / "seed_0" / "config.yaml")
    assert recorded.learners["team"].config.n_step == 3  # the efficient config ran, not the paper's


def test_the_sac_approach_trains_the_soft_actor_critic_configs(tmp_path, capsys):
    sac = config_from_args(_parse(["--approach", "sac"]))
    assert (sac.il_config, sac.jal_config) == (
        "configs/free_kick/sac_il_efficient.yaml",
        "configs/free_kick/sac_jal_efficient.yaml",
    )
    assert (sac.seeds, sac.episodes, PRESETS["sac"].out) == (list(range(10)), 20_000, "runs/reproduce_sac_efficient")
    out = tmp_path / "sac"
    sets = [arg for item in ["seeds=[0]", *TINY[1:]] for arg in ("--set", item)]
    assert main(["reproduce", "ddpg", "--approach", "sac", "--out", str(out), "--no-plots", *sets]) == 0
    assert "| JAL | 1 x 4 | 0/1 |" in capsys.readouterr().out
    for approach in ("il", "jal"):
        recorded = load_run_config(out / approach / "seed_0" / "config.yaml")
        assert next(iter(recorded.learners.values())).type == "sac"


def test_the_sac_macro_approach_trains_the_macro_head_configs(tmp_path, capsys):
    macro = config_from_args(_parse(["--approach", "sac_macro"]))
    assert (macro.il_config, macro.jal_config) == (
        "configs/free_kick/sac_il_macro.yaml",
        "configs/free_kick/sac_jal_macro.yaml",
    )
    assert (macro.seeds, macro.episodes, PRESETS["sac_macro"].out) == (
        list(range(10)),
        20_000,
        "runs/reproduce_sac_macro",
    )
    out = tmp_path / "sac_macro"
    sets = [arg for item in ["seeds=[0]", "approaches=[jal]", *TINY[1:]] for arg in ("--set", item)]
    assert main(["reproduce", "ddpg", "--approach", "sac_macro", "--out", str(out), "--no-plots", *sets]) == 0
    assert "| JAL | 1 x 4 | 0/1 |" in capsys.readouterr().out
    recorded = load_run_config(out / "jal" / "seed_0" / "config.yaml")
    assert recorded.learners["team"].config.policy == "macro"


# The schedule that fits the budget, key by key: what sac_*_macro_budget.yaml changes in sac_*_macro.yaml.
BUDGET_SCHEDULE = {
    "updates_per_episode": 1,
    "update_impl": "fused",
    "actor_lr": 0.004,
    "critic_lr": 0.004,
    "lr_decay_updates": 50_000,
    "lr_final_fraction": 0.25,
    "tau": 0.02,
}


# What both budget configs change on top: their networks read the observation without the clock.
BUDGET_INPUTS = {"observation_features": "free_kick_no_time"}


@pytest.mark.parametrize("approach", ["il", "jal"])
def test_the_budget_configs_are_the_macro_configs_on_the_one_update_schedule(approach):
    macro = load_run_config(f"configs/free_kick/sac_{approach}_macro.yaml")
    budget = load_run_config(f"configs/free_kick/sac_{approach}_macro_budget.yaml")
    (name, learner), (budget_name, budget_learner) = *macro.learners.items(), *budget.learners.items()
    assert budget_name == name
    changed = {**BUDGET_SCHEDULE, **BUDGET_INPUTS}
    assert budget_learner.config == dataclasses.replace(learner.config, **changed)
    assert dataclasses.replace(budget_learner, config=learner.config) == learner
    assert (budget.env, budget.train, budget.eval) == (macro.env, macro.train, macro.eval)


def test_the_sac_macro_budget_approach_trains_jal_on_the_budget_schedule(tmp_path, capsys, monkeypatch):
    budget = config_from_args(_parse(["--approach", "sac_macro_budget"]))
    assert (budget.il_config, budget.jal_config) == (
        "configs/free_kick/sac_il_macro_budget.yaml",
        "configs/free_kick/sac_jal_macro_budget.yaml",
    )
    assert (budget.approaches, budget.seeds, budget.episodes, budget.jobs) == (["jal"], list(range(10)), 50_000, 2)
    assert PRESETS["sac_macro_budget"].out == "runs/reproduce_sac_macro_budget"
    out = tmp_path / "budget"
    sets = [arg for item in ["seeds=[0]", *TINY[1:]] for arg in ("--set", item)]
    assert main(["reproduce", "ddpg", "--approach", "sac_macro_budget", "--out", str(out), "--no-plots", *sets]) == 0
    assert "| JAL | 1 x 4 | 0/1 |" in capsys.readouterr().out
    assert not (out / "il").exists()  # JAL only unless approaches says otherwise
    recorded = load_run_config(out / "jal" / "seed_0" / "config.yaml").learners["team"].config
    expected = {**BUDGET_SCHEDULE, **BUDGET_INPUTS}
    assert {key: getattr(recorded, key) for key in expected} == expected
    # Outside a clone the built-in keys stand in for the file (jobs: the dataclass's default).
    monkeypatch.chdir(tmp_path)
    built_in = config_from_args(_parse(["--approach", "sac_macro_budget"]))
    assert built_in == dataclasses.replace(budget, jobs=1)
