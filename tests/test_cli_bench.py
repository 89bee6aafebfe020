"""`marl bench` runs the checkout's benchmark scripts in-process."""

from agents.cli import main


def test_bench_runs_a_script_with_its_arguments(capsys, tmp_path):
    # --out keeps the tiny run's table out of benchmarks/results (the measured one lives there).
    assert main(["bench", "matchups", "--episodes", "5", "--out", str(tmp_path / "matchups")]) == 0
    assert "random v random" in capsys.readouterr().out
    assert main(["bench", "env-speed", "--only", "circle", "--seconds", "0.2", "--rounds", "1"]) == 0
    assert "ratio vs mpe2 simple_push_v3" in capsys.readouterr().out
