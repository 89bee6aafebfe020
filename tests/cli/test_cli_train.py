"""The CLI in-process: a tiny training, evaluation, challenge and plot; help texts; errors."""

import json

import pytest

from agents.cli import main

TINY = [
    "--set",
    "train.episodes=12",
    "--set",
    "checkpoint.every=6",
    "--set",
    "eval.every=6",
    "--set",
    "eval.episodes=3",
    "--progress",
    "off",
]


def test_train_evaluate_challenge_plot(tmp_path, capsys):
    run_dir = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(run_dir), "--no-plot"]) == 0
    assert {"config.yaml", "metrics.jsonl", "episodes.csv", "evaluations.csv", "checkpoints"} <= {
        p.name for p in run_dir.iterdir()
    }
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["kind"] for r in rows].count("episode") == 12 and [r["kind"] for r in rows].count("eval") == 2
    out = tmp_path / "lvr.json"
    assert main(["evaluate", str(run_dir), "--random", "defender", "--episodes", "5", "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["episodes"] == 5 and 0 < summary["discounted/attacker/mean"] <= 1
    assert "attacker: discounted" in capsys.readouterr().out
    challenge_dir = tmp_path / "challenge"
    assert (
        main(
            [
                "challenge",
                str(run_dir),
                "--challenger",
                "defender",
                "--episodes",
                "4",
                "--eval-episodes",
                "3",
                "--out",
                str(challenge_dir),
                "--progress",
                "off",
            ]
        )
        == 0
    )
    result = json.loads((challenge_dir / "challenge.json").read_text())
    assert result["challengers"] == ["defender"] and result["episodes"] == 3
    assert main(["plot", str(run_dir)]) == 0
    assert (run_dir / "plots" / "learning_curve.png").stat().st_size > 1000


def test_resume_continues_to_a_new_budget(tmp_path):
    run_dir = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(run_dir), "--no-plot"]) == 0
    assert main(["train", "--resume", str(run_dir), "--episodes", "15", "--no-plot", "--progress", "off"]) == 0
    rows = (run_dir / "episodes.csv").read_text().splitlines()
    assert len(rows) == 1 + 15


def test_errors_are_one_line_and_exit_code_2(tmp_path, capsys):
    assert main(["train", "--set", "train.episodes=-1", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "marl train: error:" in err and "train.episodes" in err
    assert main(["evaluate", str(tmp_path / "missing")]) == 2
    assert "config.yaml" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["train", "evaluate", "challenge", "plot", "reproduce"])
def test_every_command_explains_itself(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    assert len(capsys.readouterr().out) > 300


def test_reproduce_grawolf_help_names_the_protocol(capsys):
    with pytest.raises(SystemExit):
        main(["reproduce", "grawolf", "--help"])
    text = capsys.readouterr().out
    assert "--challenger-episodes" in text and "3000" in text
