"""`marl bench` runs the checkout's benchmark scripts in-process."""

from agents.cli import main


def test_bench_runs_a_script_with_its_arguments(capsys):
    assert main(["bench", "matchups", "--episodes", "5"]) == 0
    assert "random v random" in capsys.readouterr().out
    assert main(["bench", "env-speed", "--only", "circle", "--seconds", "0.2", "--rounds", "1"]) == 0
    assert "ratio vs mpe2 simple_push_v3" in capsys.readouterr().out
