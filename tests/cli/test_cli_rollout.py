"""`marl envs` and `marl rollout`, called in-process: random, scripted and trained players, GIF and MP4."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from agents.cli import main
from agents.config import load_run_config
from agents.evaluation import evaluate, policy_config
from agents.trainer import Trainer


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory) -> Path:
    """GraWoLF self-play on the circle task, 20 episodes, checkpoints at 10 and 20."""
    run_dir = tmp_path_factory.mktemp("rollout") / "run"
    sets = ["train.episodes=20", "checkpoint.every=10", "checkpoint.keep=all", "eval.every=0", "train.progress=off"]
    Trainer(load_run_config(None, sets), run_dir).run()
    return run_dir


def _returns(printed: str, agent: str) -> list[float]:
    return [float(value) for value in re.findall(rf"{agent} ([+-][0-9.]+)", printed)]


def _is_title(frame: Image.Image) -> bool:
    """A title card: the dark background nearly everywhere (the field is green)."""
    pixels = np.asarray(frame.convert("RGB"), dtype=float)
    return pixels.mean() < 40 and pixels[..., 1].mean() < 40


def test_envs_lists_registered_envs_with_spaces(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "reach_circle" in out and "marl_envs/reach_circle-v0" in out
    assert "attacker: action Discrete(7)" in out


def test_rollout_writes_a_gif_with_a_title_card_per_episode(tmp_path, capsys):
    out_file = tmp_path / "play.gif"
    assert main(["rollout", "reach_circle", "--episodes", "2", "--seed", "3", "--render", "gif", str(out_file)]) == 0
    printed = capsys.readouterr().out
    assert printed.count("episode ") == 2
    assert "players: attacker: random, defender: random" in printed
    with Image.open(out_file) as gif:
        assert gif.n_frames > 4
        assert gif.size == (588, 444)  # the field and the header strip with the legend and the clock
        titles = [index for index, frame in enumerate(ImageSequence.Iterator(gif)) if _is_title(frame)]
    assert len(titles) == 2 and titles[0] == 0  # each episode starts with its card


def test_no_title_leaves_the_cards_out(tmp_path, capsys):
    out_file = tmp_path / "play.gif"
    argv = ["rollout", "reach_circle", "--episodes", "2", "--no-title", "--render", "gif", str(out_file)]
    assert main(argv) == 0
    with Image.open(out_file) as gif:
        assert not any(_is_title(frame) for frame in ImageSequence.Iterator(gif))


def test_rollout_is_seeded(capsys):
    main(["rollout", "reach_circle", "--episodes", "3", "--seed", "5"])
    first = capsys.readouterr().out
    main(["rollout", "reach_circle", "--episodes", "3", "--seed", "5"])
    assert capsys.readouterr().out == first


def test_a_trained_run_plays_as_marl_evaluate(circle_run, capsys):
    assert main(["rollout", "reach_circle", "--policy", str(circle_run), "--episodes", "4", "--seed", "2000000"]) == 0
    printed = capsys.readouterr().out
    assert "attacker: grawolf (run@20)" in printed and "defender: grawolf (run@20)" in printed
    config, _ = policy_config(circle_run)
    summary = evaluate(config, 4, 2_000_000)
    assert np.mean(_returns(printed, "attacker")) == pytest.approx(summary["return/attacker/mean"])


def test_an_older_checkpoint_and_a_random_defender(circle_run, capsys):
    argv = ["rollout", "reach_circle", "--policy", f"{circle_run}@10", "--random", "defender", "--episodes", "3"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "attacker: grawolf (run@10)" in printed and "defender: random" in printed
    config, _ = policy_config(circle_run, 10, random=["defender"])
    summary = evaluate(config, 3, 0)
    assert np.mean(_returns(printed, "attacker")) == pytest.approx(summary["return/attacker/mean"])


def test_scripted_players_by_name_beside_a_run_or_alone(circle_run, capsys):
    argv = ["rollout", "reach_circle", "--policy", str(circle_run), "--scripted", "defender=block"]
    assert main(argv) == 0
    assert "defender: scripted block" in capsys.readouterr().out
    argv = ["rollout", "reach_circle", "--scripted", "attacker=feint", "--scripted", "defender=lead", "--episodes", "2"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "attacker: scripted feint, defender: scripted lead" in printed


def test_rollout_writes_an_mp4(tmp_path, capsys):
    imageio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    out_file = tmp_path / "play.mp4"
    assert main(["rollout", "reach_circle", "--episodes", "2", "--render", "mp4", str(out_file)]) == 0
    frames = int(re.search(r"wrote (\d+) frames", capsys.readouterr().out).group(1))
    reader = imageio.get_reader(out_file)
    try:
        first = reader.get_data(0)
        assert first.shape == (444, 588, 3)
        assert reader.count_frames() == frames
    finally:
        reader.close()


def test_mp4_without_the_video_extra_names_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as on a machine without it
    assert main(["rollout", "reach_circle", "--render", "mp4", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert "[video]" in err and "imageio-ffmpeg" in err
    assert not (tmp_path / "x.mp4").exists()


def test_rollout_bad_input_is_a_clear_error(capsys, tmp_path, circle_run):
    assert main(["rollout", "no_such_env"]) == 2
    assert "unknown env 'no_such_env'" in capsys.readouterr().err
    assert main(["rollout", "reach_circle", "--render", "avi", str(tmp_path / "x.avi")]) == 2
    assert "--render format must be 'gif' or 'mp4'" in capsys.readouterr().err
    assert main(["rollout", "reach_circle", "--episodes", "0"]) == 2
    cases = [
        (["--policy", str(tmp_path)], "expected random, scripted or a run directory"),
        (["--policy", f"{circle_run}@15"], "no checkpoint at episode 15"),
        (["--scripted", "defender"], "--scripted expects AGENT=NAME"),
        (["--scripted", "keeper=block"], "'keeper' is not an agent"),
        (["--scripted", "attacker=block"], "plays defender, not 'attacker'"),
        (["--scripted", "defender=wall"], "unknown reach_circle scripted policy 'wall'"),
        (["--random", "defender", "--scripted", "defender=block"], "both --random and --scripted"),
        (["--random", "keeper"], "not agents of reach_circle"),
        (["--policy", str(circle_run), "--random", "keeper"], "neither a learner"),
        (["--fps", "0"], "--fps must be a positive number"),
    ]
    for extra, message in cases:
        assert main(["rollout", "reach_circle", *extra]) == 2, extra
        assert message in capsys.readouterr().err, extra
    assert main(["rollout", "free_kick", "--policy", str(circle_run)]) == 2
    assert "was trained on env 'reach_circle', not 'free_kick'" in capsys.readouterr().err


def test_every_episode_is_played_by_the_runner(circle_run, monkeypatch, capsys):
    """One env loop: rollout's episodes, trained or not, are Runner.play's."""
    from agents.runner import Runner

    played = []
    play = Runner.play

    def counted(self, seed, learn, *args, **kwargs):
        played.append((seed, learn))
        return play(self, seed, learn, *args, **kwargs)

    monkeypatch.setattr(Runner, "play", counted)
    assert main(["rollout", "reach_circle", "--episodes", "2", "--seed", "4", "--scripted", "defender=block"]) == 0
    assert main(["rollout", "reach_circle", "--policy", str(circle_run), "--episodes", "2"]) == 0
    assert played == [(4, False), (5, False), (0, False), (1, False)]


def test_an_env_without_frames_plays_but_refuses_to_render(tmp_path, capsys):
    assert main(["rollout", "matrix_game", "--episodes", "2"]) == 0
    printed = capsys.readouterr().out
    assert "players: row: random, column: random" in printed and printed.count("1 steps") == 2
    assert main(["rollout", "matrix_game", "--render", "gif", str(tmp_path / "x.gif")]) == 2
    assert "env 'matrix_game' draws no frames" in capsys.readouterr().err
    assert not (tmp_path / "x.gif").exists()


def test_marl_evaluate_renders_its_first_episodes(circle_run, tmp_path, capsys):
    out = tmp_path / "eval.gif"
    argv = ["evaluate", str(circle_run), "--random", "defender", "--episodes", "5", "--render", "gif", str(out)]
    assert main([*argv, "--render-episodes", "2"]) == 0
    printed = capsys.readouterr().out
    assert "5 episodes" in printed and out.exists() and "defender: random" in printed
    # The video's episodes are the evaluation's first two: same seeds, same players, same returns.
    config, _ = policy_config(circle_run, random=["defender"])
    first_two = evaluate(config, 2, 2_000_000)
    assert np.mean(_returns(printed, "attacker")) == pytest.approx(first_two["return/attacker/mean"])
    assert main([*argv, "--render-episodes", "0"]) == 2
    assert "--render-episodes must be at least 1, got 0" in capsys.readouterr().err
