"""`marl envs` and `marl rollout`, called in-process."""

from PIL import Image

from agents.cli import main


def test_envs_lists_registered_envs_with_spaces(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "reach_circle" in out and "marl_envs/reach_circle-v0" in out
    assert "attacker: action Discrete(7)" in out


def test_rollout_writes_a_gif(tmp_path, capsys):
    out_file = tmp_path / "play.gif"
    assert main(["rollout", "reach_circle", "--episodes", "2", "--seed", "3", "--render", "gif", str(out_file)]) == 0
    printed = capsys.readouterr().out
    assert printed.count("episode ") == 2
    with Image.open(out_file) as gif:
        assert gif.n_frames > 4
        assert gif.size == (588, 408)


def test_rollout_is_seeded(capsys):
    main(["rollout", "reach_circle", "--episodes", "3", "--seed", "5"])
    first = capsys.readouterr().out
    main(["rollout", "reach_circle", "--episodes", "3", "--seed", "5"])
    assert capsys.readouterr().out == first


def test_rollout_bad_input_is_a_clear_error(capsys, tmp_path):
    assert main(["rollout", "no_such_env"]) == 2
    assert "unknown env 'no_such_env'" in capsys.readouterr().err
    assert main(["rollout", "reach_circle", "--render", "mp4", str(tmp_path / "x.mp4")]) == 2
    assert "--render format must be 'gif'" in capsys.readouterr().err
    assert main(["rollout", "reach_circle", "--episodes", "0"]) == 2
