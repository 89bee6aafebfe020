"""``marl rollout``: watch an env played by random, scripted or trained policies; GIF, MP4 or a plot.

Who plays each agent:

* ``--policy random`` (the default): uniformly random actions, seeded by ``--seed``;
* ``--policy scripted``: the env's scripted team (free_kick);
* ``--policy RUN_DIR[@EPISODE]``: the frozen policies of a run written by ``marl train``, at its newest
  checkpoint or the one of training episode ``EPISODE`` (:func:`agents.load`, so the same actions
  ``marl evaluate`` takes: ``--seed 2000000`` replays its first episodes);
* and, for any subset of agents, ``--random AGENT`` (with a run, a learner or agent of the run, replaced as
  ``marl evaluate --random`` does) and ``--scripted AGENT=NAME`` (one of the env's scripted policies, as
  ``docs/agents/scripted.md`` lists them).

Episode ``k`` is reset with ``SEED + k``. ``--render gif OUT`` or ``--render mp4 OUT`` writes every frame;
before each episode a title card names the episode, its seed and who plays whom (``--no-title`` leaves
it out), and each episode's last frame, with its outcome, is held for a second. ``--plot OUT.png`` writes
the trajectory plot of the first episode where the env has one (its :class:`~marl_envs.registration.PlotHook`).

Every episode is :meth:`agents.runner.Runner.play`, the env loop the trainer and ``marl evaluate`` use:
a run's policies decide through their Runner, and the players given here act for their agents inside the
env the Runner steps (:class:`_RolloutEnv`), which also collects the frames.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from agents.config import EnvConfig, LearnerEntry, RunConfig
from agents.load import FunctionPolicy, Policies, load
from agents.random_learner import Config as RandomConfig
from agents.runner import Runner
from marl_envs.registration import ENVS, EnvEntry, find_env, load_entry_point

POLICIES = ("random", "scripted")
FORMATS = ("gif", "mp4")
HOLD_SECONDS = 1.0  # how long a title card and each episode's last frame stay on screen


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "rollout",
        help="watch random, scripted or trained policies play; write a GIF, an MP4 or a trajectory plot",
        description=(
            "Play N episodes of an env, print each episode's length, returns and outcome, and with --render "
            "write every frame to a GIF or an MP4 (a title card before each episode), with --plot the "
            "trajectory plot of the first episode. --policy says who plays: random actions, the env's "
            "scripted team, or a run directory's trained policies (RUN_DIR@EPISODE for an older "
            "checkpoint); --random and --scripted change single agents."
        ),
        epilog=(
            "examples:\n"
            "  marl rollout reach_circle --policy runs/grawolf_reach_circle --render gif play.gif\n"
            "  marl rollout reach_circle --policy runs/grawolf_reach_circle@3000 --random defender\n"
            "  marl rollout reach_circle --scripted attacker=feint --scripted defender=block --render mp4 feint.mp4\n"
            "  marl rollout free_kick --policy scripted --render gif kick.gif --plot kick.png"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("env", help="env name (see `marl envs`), e.g. reach_circle")
    parser.add_argument("--episodes", type=int, default=1, help="number of episodes (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="episode k is reset with SEED + k; seeds random play too")
    parser.add_argument(
        "--policy",
        default="random",
        metavar="random|scripted|RUN_DIR[@EPISODE]",
        help=(
            "random: uniform actions (default); scripted: the env's scripted team (free_kick); RUN_DIR: a "
            "trained run's policies at its newest checkpoint, RUN_DIR@EPISODE at that training episode's"
        ),
    )
    parser.add_argument(
        "--random",
        nargs="+",
        default=[],
        metavar="NAME",
        help="these agents play uniformly at random (with a run: learners or agents of it, as marl evaluate)",
    )
    parser.add_argument(
        "--scripted",
        action="append",
        default=[],
        metavar="AGENT=NAME",
        help="AGENT plays the env's scripted policy NAME (e.g. defender=block); repeat for more agents",
    )
    parser.add_argument(
        "--render",
        nargs=2,
        metavar=("FORMAT", "OUT"),
        help="write the episodes as FORMAT ('gif', or 'mp4' with the [video] extra) to the file OUT",
    )
    parser.add_argument("--fps", type=float, default=None, help="frame rate of the GIF or MP4 (default: real time)")
    parser.add_argument("--no-title", action="store_true", help="no title card before each episode")
    parser.add_argument(
        "--plot", metavar="OUT.png", help="write the trajectory plot of the first episode (envs that have one)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Play ``args.episodes`` episodes through the Runner; print each, write the video and the plot."""
    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    if args.fps is not None and not args.fps > 0:
        raise ValueError(f"--fps must be a positive number, got {args.fps}")
    fmt, out_path = render_target(args.render)
    if fmt == "mp4":
        try:
            check_video_extra()
        except ImportError as err:  # a missing optional package: one line naming the extra, not a traceback
            print(f"marl rollout: error: {err}", file=sys.stderr)
            return 2
    entry = find_env(args.env)
    run_dir, checkpoint = _run_spec(args.policy)
    plot_hook = None
    if args.plot is not None:
        plot_hook = entry.plot
        if plot_hook is None:
            raise ValueError(f"env {entry.name!r} has no trajectory plot (--plot); envs with one: {_having('plot')}")
    plot = None if plot_hook is None else load_entry_point(plot_hook.entry_point)
    kwargs: dict[str, Any] = {}
    if run_dir is not None:
        kwargs.update(_run_env_kwargs(run_dir, entry))
    kwargs["render_mode"] = "rgb_array" if out_path else None
    if plot_hook is not None:
        kwargs.update(plot_hook.env_kwargs)  # what the env records for its plot
    make = load_entry_point(entry.parallel_env)
    if out_path is not None:
        # Asked before the env is built with render_mode="rgb_array", which an env without frames refuses.
        probe = make()
        modes = list(probe.metadata.get("render_modes", ()))
        probe.close()
        if "rgb_array" not in modes:
            raise ValueError(f"--render: env {entry.name!r} draws no frames (render modes {modes}, not 'rgb_array')")
    env = make(**kwargs)
    played = _RolloutEnv(env)
    rng = np.random.default_rng(args.seed)
    loaded, players = _players(args, entry, env, played, run_dir, checkpoint, rng)
    played.players = players
    runner = loaded.runner if loaded is not None else Runner(_stand_ins(entry, env), env=played)
    labels = _labels(env, loaded, players)
    print("players: " + ", ".join(f"{agent}: {label}" for agent, label in labels.items()))
    frames: list[np.ndarray] = []
    fps, hold = 0.0, 0
    if out_path is not None:
        fps = float(args.fps or getattr(env, "render_fps", None) or env.metadata["render_fps"])
        hold = max(1, round(HOLD_SECONDS * fps))
    outcomes: Counter[str] = Counter()
    for episode in range(args.episodes):
        seed = args.seed + episode
        played.frames = [] if out_path else None
        result = runner.play(seed, learn=False)
        episode_frames = played.frames
        summary = ", ".join(f"{agent} {value:+.3f}" for agent, value in result.returns.items())
        outcome = f", outcome {result.outcome}" if result.outcome else ""
        print(f"episode {episode}: {result.steps} steps, {result.time:.2f} s, returns {summary}{outcome}")
        if result.outcome:
            outcomes[result.outcome] += 1
        if episode_frames:
            if not args.no_title:
                lines = [f"seed {seed}", *(f"{agent}: {label}" for agent, label in labels.items())]
                title = _title(episode_frames[0].shape, f"episode {episode + 1} of {args.episodes}", lines)
                frames.extend([title] * hold)
            frames.extend(episode_frames)
            frames.extend([episode_frames[-1]] * (hold - 1))  # the outcome stays on screen a moment
        if episode == 0 and plot is not None:
            plot_path = Path(args.plot)
            plot_path.parent.mkdir(parents=True, exist_ok=True)
            plot(env, plot_path)
            print(f"wrote the trajectory plot of episode 0 to {plot_path}")
    if outcomes:
        counts = ", ".join(f"{name} {count}" for name, count in outcomes.most_common())
        print(f"outcomes over {args.episodes} episodes: {counts}")
    if out_path is not None:
        from marl_envs.core.rendering import write_gif, write_video

        out_path.parent.mkdir(parents=True, exist_ok=True)
        (write_gif if fmt == "gif" else write_video)(frames, out_path, fps)
        print(f"wrote {len(frames)} frames to {out_path}")
    env.close()
    return 0


# -- the env the Runner plays ----------------------------------------------------------------------------
class _RolloutEnv(BaseParallelWrapper):
    """The env as rollout hands it to the :class:`~agents.runner.Runner`, whose ``play`` is the env loop.

    The Runner decides for every agent (the run's policies, or stand-ins without a run); for the agents in
    :attr:`players` the env gets the player's action instead, chosen on that agent's observation and info
    of the same step (a busy agent's player repeats its action). The players act here rather than as
    learners of the Runner so that they keep their own seeds (``--seed``), and so that one agent of a
    run's shared or joint learner can be replaced while the learner still decides as it did. With a list
    in :attr:`frames`, every frame of the episode is appended to it.
    """

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self.players: dict[str, FunctionPolicy] = {}
        self.frames: list[np.ndarray] | None = None
        # Envs whose steps are long (free_kick: 1 s) hand over the frames in between for a smooth video.
        self._step_frames = getattr(env, "render_step_frames", None)
        self._observations: dict[str, Any] = {}
        self._infos: dict[str, Any] = {}

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        observations, infos = self.env.reset(seed=seed, options=options)
        for player in self.players.values():
            player.reset()
        self._observations, self._infos = observations, infos
        self._record()
        return observations, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        actions = dict(actions)
        for agent in self.env.agents:
            if agent in self.players:
                actions[agent] = self.players[agent].act(self._observations[agent], self._infos.get(agent))
        result = self.env.step(actions)
        self._observations, self._infos = result[0], result[4]
        self._record()
        return result

    def _record(self) -> None:
        if self.frames is not None:
            self.frames.extend(self._step_frames() if self._step_frames else [self.env.render()])


def _stand_ins(entry: EnvEntry, env: Any) -> RunConfig:
    """Without a run, rollout's players act for every agent; the Runner still needs a learner for each:
    a frozen ``random`` one, whose actions the env never gets."""
    learners = {
        agent: LearnerEntry(type="random", agents=[agent], frozen=True, config=RandomConfig())
        for agent in env.possible_agents
    }
    return RunConfig(name=f"rollout_{entry.name}", env=EnvConfig(id=entry.name), learners=learners)


# -- who plays ------------------------------------------------------------------------------------------
def _players(
    args: argparse.Namespace,
    entry: EnvEntry,
    env: Any,
    played: _RolloutEnv,
    run_dir: Path | None,
    checkpoint: int | None,
    rng: np.random.Generator,
) -> tuple[Policies | None, dict[str, FunctionPolicy]]:
    """The run's policies (or None), built for ``played``, and the per-agent players that replace or
    stand in for them, built for ``env``."""
    agents = list(env.possible_agents)
    scripted = _scripted_choices(args.scripted, agents)
    both = sorted(set(scripted) & set(args.random))
    if both:
        raise ValueError(f"agents {both} are given both --random and --scripted; choose one for each")
    players: dict[str, FunctionPolicy] = {}
    loaded = None
    if run_dir is not None:
        loaded = load(run_dir, checkpoint, random=args.random, env=played)
    else:
        unknown = [name for name in args.random if name not in agents]
        if unknown:
            raise ValueError(f"--random {unknown}: not agents of {entry.name}; its agents are {agents}")
        if args.policy == "scripted":
            if entry.scripted_team is None:
                raise ValueError(
                    f"env {entry.name!r} has no scripted policy; use --policy random (envs with a scripted team: "
                    f"{_having('scripted_team')}), or give agents scripted policies by name: "
                    f"--scripted AGENT=NAME{_scripted_names(entry)}"
                )
            team = load_entry_point(entry.scripted_team)(env)
            players = {agent: FunctionPolicy(agent, team.act, "scripted team") for agent in agents}
        else:
            players = {agent: _random_player(env, agent, rng) for agent in agents}
        for agent in args.random:
            players[agent] = _random_player(env, agent, rng)
    if scripted:
        if entry.scripted is None:
            raise ValueError(f"env {entry.name!r} has no scripted policies (--scripted)")
        policies = importlib.import_module(entry.scripted)
        for index, (agent, name) in enumerate(scripted.items()):
            try:
                function = policies.policy(name, args.seed + index, agent=agent, env=env)
            except ValueError as err:
                raise ValueError(f"--scripted {agent}={name}: {err}") from err
            players[agent] = FunctionPolicy(agent, function, f"scripted {name}")
    return loaded, players


def _random_player(env: Any, agent: str, rng: np.random.Generator) -> FunctionPolicy:
    space = env.action_space(agent)

    def reseed() -> None:  # every episode from the rollout's generator: --seed fixes the whole rollout
        space.seed(int(rng.integers(2**31)))

    return FunctionPolicy(agent, lambda observation: space.sample(), "random", reset=reseed)


def _scripted_choices(given: list[str], agents: list[str]) -> dict[str, str]:
    choices: dict[str, str] = {}
    for item in given:
        agent, sep, name = item.partition("=")
        if not sep or not agent or not name:
            raise ValueError(f"--scripted expects AGENT=NAME (e.g. defender=block), got {item!r}")
        if agent not in agents:
            raise ValueError(f"--scripted {item}: {agent!r} is not an agent of the env; its agents are {agents}")
        if agent in choices:
            raise ValueError(f"--scripted names {agent!r} twice ({choices[agent]!r} and {name!r})")
        choices[agent] = name
    return choices


def _scripted_names(entry: EnvEntry) -> str:
    if entry.scripted is None:
        return ""
    names = importlib.import_module(entry.scripted).POLICIES
    return f" (its scripted policies: {', '.join(names)})"


def _labels(env: Any, loaded: Policies | None, players: dict[str, Any]) -> dict[str, str]:
    labels = {}
    for agent in env.possible_agents:
        if agent in players:
            labels[agent] = players[agent].label
        elif loaded is not None:
            policy = loaded[agent]
            where = f"{loaded.run_dir.name}@{loaded.episode}" if loaded.episode is not None else loaded.run_dir.name
            team = f", team {policy.learner_name}" if policy.joint else ""
            labels[agent] = f"{policy.learner_type} ({where}{team})"
    return labels


# -- arguments ------------------------------------------------------------------------------------------
def render_target(render: list[str] | None) -> tuple[str | None, Path | None]:
    if render is None:
        return None, None
    fmt, out = render
    if fmt not in FORMATS:
        raise ValueError(f"--render format must be 'gif' or 'mp4', got {fmt!r}")
    return fmt, Path(out)


def check_video_extra() -> None:
    """ImportError naming the [video] extra when imageio or its ffmpeg plugin is missing."""
    from marl_envs.core.rendering import VIDEO_EXTRA

    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError as err:
        raise ImportError(
            f"--render mp4 needs imageio and imageio-ffmpeg ({err.name} is missing): install the [{VIDEO_EXTRA}] "
            f"extra, in a clone: pip install -e '.[{VIDEO_EXTRA}]'; or write a GIF with --render gif OUT.gif"
        ) from err


def _run_spec(policy: str) -> tuple[Path | None, int | None]:
    """``--policy``: None for random / scripted, else the run directory and the checkpoint episode."""
    if policy in POLICIES:
        return None, None
    text, episode = policy, None
    head, sep, tail = policy.rpartition("@")
    if sep and tail.isdigit():
        text, episode = head, int(tail)
    run_dir = Path(text)
    if not (run_dir / "config.yaml").is_file():
        raise ValueError(
            f"--policy {policy!r}: expected random, scripted or a run directory RUN_DIR[@EPISODE] (written by "
            f"marl train); {run_dir} has no config.yaml"
        )
    return run_dir, episode


def _run_env_kwargs(run_dir: Path, entry: EnvEntry) -> dict[str, Any]:
    """The run's env kwargs, once the run is known to be of this env."""
    from agents.config import load_run_config

    config = load_run_config(run_dir / "config.yaml")
    try:
        trained = find_env(config.env.id)
    except ValueError:
        trained = None
    if trained is None or trained.name != entry.name:
        raise ValueError(f"run {run_dir} was trained on env {config.env.id!r}, not {entry.name!r}")
    return dict(config.env.kwargs)


def _title(shape: tuple[int, ...], title: str, lines: list[str]) -> np.ndarray:
    from marl_envs.core.rendering import title_frame

    return title_frame((shape[1], shape[0]), title, lines)


def _having(field: str) -> str:
    """The registered envs that declare ``field`` (an :class:`EnvEntry` field such as ``plot``)."""
    names = [e.name for e in ENVS if getattr(e, field) is not None]
    return ", ".join(names) or "none"
