"""`marl bench` runs the checkout's benchmark scripts in-process, all with the same common flags, and a peer
that fails is recorded as failed while the run goes on."""

import json
import sys
from pathlib import Path

import pytest

from agents.cli import main
from agents.commands import bench


@pytest.mark.parametrize("name", sorted(bench.BENCHMARKS))
def test_every_benchmark_takes_the_common_flags(name, tmp_path, capsys):
    # The script's own parser (built, not run): --quick, --seconds and --out mean the same everywhere.
    parser = bench.load(name).build_parser()
    args = parser.parse_args(["--quick", "--seconds", "2.5", "--out", str(tmp_path / name)])
    assert (args.quick, args.seconds, args.out) == (True, 2.5, tmp_path / name)
    defaults = parser.parse_args([])
    assert (defaults.quick, defaults.seconds, defaults.out) == (False, None, None)
    for bad in ("0", "-1", "soon"):
        with pytest.raises(SystemExit):
            parser.parse_args(["--seconds", bad])
    capsys.readouterr()
    # ... and `marl bench NAME --help` reaches that parser and lists them.
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", name, "--help"])
    assert exit_info.value.code == 0
    shown = capsys.readouterr().out
    assert all(flag in shown for flag in ("--quick", "--seconds S", "--out PATH"))


def test_bench_help_names_every_benchmark_and_the_common_flags(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    shown = capsys.readouterr().out
    assert all(name in shown for name in bench.BENCHMARKS)
    assert all(text in shown for text in ("--quick", "--seconds S", "--out PATH", "recorded as failed"))


def test_bench_runs_a_script_with_its_arguments(capsys, tmp_path):
    # --out keeps the tiny runs' tables out of benchmarks/results (the measured ones live there).
    out = tmp_path / "matchups"
    assert main(["bench", "matchups", "--episodes", "5", "--out", str(out)]) == 0
    assert "random v random" in capsys.readouterr().out
    assert json.loads(out.with_suffix(".json").read_text())["episodes"] == 5
    assert "random v random" in out.with_suffix(".md").read_text()
    out = tmp_path / "env_speed"
    assert main(["bench", "env-speed", "--only", "circle", "--seconds", "0.2", "--rounds", "1", "--out", str(out)]) == 0
    assert "ratio vs mpe2 simple_push_v3" in capsys.readouterr().out
    result = json.loads(out.with_suffix(".json").read_text())
    assert result["circle"]["failed"] == {}
    assert result["circle"]["ratio_vs"]["mpe2 simple_push_v3"] > 0
    assert "| reach_circle_v0 |" in out.with_suffix(".md").read_text()


def test_a_peer_that_cannot_be_imported_is_recorded_as_failed(monkeypatch, tmp_path):
    # None in sys.modules makes `import mpe2` raise ImportError, as if the extra were not installed.
    monkeypatch.setitem(sys.modules, "mpe2", None)
    out = tmp_path / "env_speed"
    assert main(["bench", "env-speed", "--only", "circle", "--seconds", "0.2", "--rounds", "1", "--out", str(out)]) == 0
    result = json.loads(out.with_suffix(".json").read_text())["circle"]
    error = result["failed"]["mpe2 simple_push_v3"]
    assert error.startswith("ModuleNotFoundError: import of mpe2 halted") and "pip install" in error
    assert result["figures"]["reach_circle_v0"] > 0  # ours was still measured
    assert result["figures"]["mpe2 simple_push_v3"] is None and result["meets_target"] is None
    assert f"| mpe2 simple_push_v3 | failed: {error} |" in out.with_suffix(".md").read_text()


def test_a_peer_raising_at_construction_is_recorded_and_ours_still_runs(monkeypatch, tmp_path):
    stable_baselines3 = pytest.importorskip("stable_baselines3")

    def changed_api(*args, **kwargs):
        raise RuntimeError("DDPG() got an unexpected keyword argument\nsecond line, not recorded")

    monkeypatch.setattr(stable_baselines3, "DDPG", changed_api)
    out = tmp_path / "free_kick"
    argv = ["--views", "jal", "--only", "ddpg_jal", "sb3_ddpg", "--seeds", "0", "--episodes", "3"]
    argv += ["--validate-every", "0", "--validation-episodes", "2", "--out", str(out)]
    assert main(["bench", "free-kick", *argv]) == 0
    views = json.loads(out.with_suffix(".json").read_text())["views"]["jal"]
    assert views["SB3 DDPG"] == {"failed": "RuntimeError: DDPG() got an unexpected keyword argument"}
    assert views["DDPG-JAL (ours)"]["per_seed"][0]["train_episodes"] == 3
    assert "| SB3 DDPG | failed: RuntimeError: DDPG() got an unexpected keyword argument |" in (
        out.with_suffix(".md").read_text()
    )


def test_our_own_side_failing_exits_1_after_the_peers_ran(monkeypatch, tmp_path):
    env_speed = bench.load("env-speed")

    def broken(seconds):
        raise ValueError("our env broke")

    monkeypatch.setattr(env_speed.COMPARISONS["circle"], "ours", ("reach_circle_v0", broken))
    out = tmp_path / "env_speed"
    assert env_speed.main(["--only", "circle", "--seconds", "0.2", "--rounds", "1", "--out", str(out)]) == 1
    result = json.loads(out.with_suffix(".json").read_text())["circle"]
    assert result["failed"] == {"reach_circle_v0": "ValueError: our env broke"}
    assert result["figures"]["mpe2 simple_push_v3"] > 0 and result["ratio_vs"]["mpe2 simple_push_v3"] is None


def test_benchmarl_missing_is_recorded_with_how_to_install_it(monkeypatch, tmp_path, capsys):
    # Blocked even where BenchMARL is installed, so this never starts a training run.
    monkeypatch.setitem(sys.modules, "benchmarl", None)
    monkeypatch.delitem(sys.modules, "_benchmarl_task", raising=False)
    out = tmp_path / "benchmarl"
    assert main(["bench", "benchmarl", "--quick", "--out", str(out)]) == 0
    learners = json.loads(out.with_suffix(".json").read_text())["learners"]
    assert set(learners) == {
        "BenchMARL IDDPG (shared actor, per-agent critic)",
        "BenchMARL MADDPG (shared actor, centralised critic)",
    }
    for entry in learners.values():
        # (Blocked this way Python names the first submodule imported: "No module named 'benchmarl.algorithms'".)
        assert entry["failed"].startswith("ModuleNotFoundError: No module named 'benchmarl")
        assert (
            "python -m venv .venv-benchmarl" in entry["failed"]
            and "pip install torch==2.13.0 benchmarl" in (entry["failed"])
        )
    assert "failed: ModuleNotFoundError" in out.with_suffix(".md").read_text()


def test_sides_records_failures_and_exits_1_only_for_ours():
    bench.load("matchups")  # puts benchmarks/ on sys.path, where the shared helpers live
    from _results import Failed, Sides

    sides = Sides()
    assert sides.run("fine", lambda: 42) == 42

    def missing():
        raise ModuleNotFoundError("No module named 'peerlib'")

    assert sides.run("peer", missing, install="pip install peerlib") == Failed(
        "ModuleNotFoundError: No module named 'peerlib' (to install: pip install peerlib)"
    )
    # The install hint is for missing libraries only; other errors keep their own first line.
    assert sides.run("peer2", lambda: 1 / 0, install="pip install peerlib") == Failed(
        "ZeroDivisionError: division by zero"
    )
    assert sides.exit_code() == 0
    assert isinstance(sides.run("ours", lambda: [][0], ours=True), Failed)
    assert sides.exit_code() == 1

    def interrupted():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # Ctrl-C still stops the benchmark
        sides.run("peer3", interrupted)


def test_out_defaults_and_the_deprecated_json_alias(tmp_path, capsys):
    bench.load("matchups")
    from _cli import RESULTS, out_path

    parser = bench.load("env-speed").build_parser()
    assert out_path(parser.parse_args([])) == RESULTS / "env_speed"
    assert out_path(parser.parse_args(["--quick"])) == RESULTS / "env_speed_quick"
    assert out_path(parser.parse_args(["--json", str(tmp_path / "x.json")])) == tmp_path / "x"
    assert "--json is deprecated" in capsys.readouterr().err
    with pytest.raises(ValueError, match="expected one"):
        out_path(parser.parse_args(["--json", "a.json", "--out", "b"]))
    assert Path(RESULTS).name == "results"
