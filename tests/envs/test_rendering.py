"""Frames that explain themselves: legend, clock, step and outcome; title cards; GIF and MP4 writers."""

import numpy as np
import pytest

from marl_envs import free_kick_v0, reach_circle_v0
from marl_envs.core import rendering
from marl_envs.core.geometry import Field
from marl_envs.free_kick.scripted import ScriptedAttackers


def _header(frame: np.ndarray, rows: int) -> np.ndarray:
    return frame[:rows]


def _has_colour(pixels: np.ndarray, colour: tuple[int, int, int]) -> bool:
    return bool(np.any(np.all(pixels.reshape(-1, 3) == colour, axis=1)))


def test_circle_frames_have_a_legend_a_clock_and_the_outcome():
    env = reach_circle_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=1)
    start = env.render()
    assert start.shape == (444, 588, 3)  # 4.9 m x 3.4 m at 120 px/m, and a 0.3 m header
    header = _header(start, 36)
    for agent in ("attacker", "defender"):
        assert _has_colour(header, _colours("reach_circle")[agent]), agent
    env.step({"attacker": 3, "defender": 3})
    after_one = env.render()
    assert not np.array_equal(_header(after_one, 36), header)  # the clock and the step moved on
    while env.agents:
        env.step({"attacker": 3, "defender": 0})
    end = env.render()
    band = end[int(0.8 * 444) - 5 : int(0.8 * 444) + 5]
    assert band.mean() < start[int(0.8 * 444) - 5 : int(0.8 * 444) + 5].mean()  # the outcome's dark band
    env.close()


def test_free_kick_frames_have_a_legend_a_clock_and_the_outcome():
    env = free_kick_v0.parallel_env(render_mode="rgb_array")
    observations, infos = env.reset(seed=0)
    team = ScriptedAttackers(env)
    first = env.render_step_frames()[0]
    colours = _colours("free_kick")
    for name in ("attacker_0", "attacker_1", "defender", "goalkeeper"):
        assert _has_colour(first[:36], colours[name]), name
    frames = []
    while env.agents:
        observations, _, _, _, infos = env.step(team(observations, infos))
        frames += env.render_step_frames()
    assert infos["attacker_0"]["outcome"] == "goal"
    row = int(0.85 * first.shape[0])
    assert frames[-1][row - 5 : row + 5].mean() < frames[-2][row - 5 : row + 5].mean()  # the banner
    assert not np.array_equal(frames[0][:20], frames[len(frames) // 2][:20])  # the clock runs
    env.close()


def _colours(env_name: str) -> dict:
    if env_name == "reach_circle":
        from marl_envs.reach_circle.rendering import COLOURS
    else:
        from marl_envs.free_kick.rendering import COLOURS
    return COLOURS


def test_human_rendering_runs_headless():
    env = reach_circle_v0.parallel_env(render_mode="human", render_fps=1000)
    env.reset(seed=0)
    env.step({"attacker": 3, "defender": 3})  # draws into SDL's dummy window
    assert env.render() is None
    env.close()


def test_title_frame_and_bad_sizes():
    card = rendering.title_frame((200, 100), "episode 1 of 2", ["seed 0", "attacker: random"])
    assert card.shape == (100, 200, 3) and card.dtype == np.uint8
    assert len(np.unique(card.reshape(-1, 3), axis=0)) > 2  # text on the background
    with pytest.raises(ValueError, match="size must be"):
        rendering.title_frame((0, 100), "x")


def test_overlays_and_their_checks():
    r = rendering.Renderer(Field(0.0, 2.0, 0.0, 1.0), "rgb_array", pixels_per_metre=100)
    r.clear((0, 128, 0))
    right = r.legend([("a", (255, 0, 0)), ("b", (0, 0, 255))], 5, 10)
    assert right > 30
    r.banner("goal", "after 3 s", at=0.5)
    frame = r.finish()
    assert frame[50, 100].sum() < 128  # the band darkened the middle
    with pytest.raises(ValueError, match="at must be"):
        r.banner("x", at=1.5)


def test_writers(tmp_path):
    frames = [np.full((11, 13, 3), v, dtype=np.uint8) for v in (0, 128, 255)]
    rendering.write_gif(frames, tmp_path / "x.gif", fps=10)
    assert (tmp_path / "x.gif").stat().st_size > 0
    with pytest.raises(ValueError, match="no frames"):
        rendering.write_gif([], tmp_path / "y.gif", fps=10)
    pytest.importorskip("imageio_ffmpeg")
    rendering.write_video(frames, tmp_path / "x.mp4", fps=10)  # odd sizes are padded to even ones
    import imageio.v2 as imageio

    reader = imageio.get_reader(tmp_path / "x.mp4")
    try:
        assert reader.get_data(0).shape == (12, 14, 3)
    finally:
        reader.close()
    with pytest.raises(ValueError, match="fps must be"):
        rendering.write_video(frames, tmp_path / "z.mp4", fps=0)
