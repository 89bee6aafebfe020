"""`marl rollout free_kick` (scripted team, GIF, plot) and the trajectory plot."""

import pytest
from PIL import Image

from agents.cli import main
from marl_envs import free_kick_v0
from marl_envs.free_kick.scripted import ScriptedAttackers


def test_rollout_scripted_free_kick_writes_a_gif_and_a_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    gif, png = tmp_path / "kick.gif", tmp_path / "kick.png"
    argv = ["rollout", "free_kick", "--policy", "scripted", "--render", "gif", str(gif), "--plot", str(png)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "outcome goal" in out and f"trajectory plot of episode 0 to {png}" in out
    with Image.open(gif) as animation:
        assert animation.n_frames > 20  # render_fps frames per game second, not one per step
    with Image.open(png) as picture:
        assert picture.size[0] > 300


def test_rollout_random_free_kick_is_seeded(capsys):
    main(["rollout", "free_kick", "--episodes", "3", "--seed", "2"])
    first = capsys.readouterr().out
    assert first.count("outcome ") == 3
    main(["rollout", "free_kick", "--episodes", "3", "--seed", "2"])
    assert capsys.readouterr().out == first


def test_rollout_says_when_an_env_has_no_scripted_team_or_plot(capsys, tmp_path):
    assert main(["rollout", "reach_circle", "--policy", "scripted"]) == 2
    err = capsys.readouterr().err
    assert "env 'reach_circle' has no scripted policy" in err and "free_kick" in err
    assert main(["rollout", "reach_circle", "--plot", str(tmp_path / "x.png")]) == 2
    assert "env 'reach_circle' has no trajectory plot" in capsys.readouterr().err


def test_envs_lists_the_gymnasium_view(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "free_kick" in out and "gymnasium view: marl_envs/FreeKickJAL-v0" in out


def test_plot_episode_marks_kicks_and_accepts_a_record(tmp_path):
    pytest.importorskip("matplotlib")
    env = free_kick_v0.parallel_env(trace_hz=10)
    team = ScriptedAttackers(env)
    obs, infos = env.reset(seed=1)
    while env.agents:
        obs, _, _, _, infos = env.step(team(obs, infos))
    record = env.episode_record()
    assert [k.agent for k in record.kicks] == ["attacker_0", "attacker_1"] and all(k.hit for k in record.kicks)
    assert record.outcome == "goal" and len(record.states) == len(record.times) == len(record.macros) + 1
    fig = free_kick_v0.plot_episode(env, tmp_path / "a.png")
    assert (tmp_path / "a.png").stat().st_size > 10_000
    scatter_points = sum(len(c.get_offsets()) for c in fig.axes[0].collections)
    assert scatter_points > 20  # chevrons, kicks, ball-at-rest circles
    free_kick_v0.plot_episode(record, tmp_path / "b.png", title="from a record")
    with pytest.raises(TypeError, match="EpisodeRecord or a FreeKickEnv"):
        free_kick_v0.plot_episode("episode.json")
