"""DDPG training speed on the free kick, one core, side by side with Stable-Baselines3's ``DDPG``.

    python benchmarks/ddpg_speed.py                      # the comparison (about 2 minutes)
    python benchmarks/ddpg_speed.py --episodes 600 --rounds 4 --out /tmp/ddpg_speed
    python benchmarks/ddpg_speed.py --update-only        # the batch-4000 update alone, fused vs autograd vs SB3
    python benchmarks/ddpg_speed.py --quick              # 50 episodes, one round (plus the warm-ups)

Ours: the DDPG joint-action learner through the trainer on ``free_kick_v0`` (``configs/free_kick/ddpg_jal.yaml``:
the paper's networks, batch 4000, one update after each episode). The peer: SB3's ``DDPG`` on the
joint-action view ``marl_envs/FreeKickJAL-v0`` configured the same way (``net_arch=[64, 48, 32]``, ReLU,
replay 100 000, batch 4000, gamma 0.9, tau 0.01, Adam 1e-3 for both networks, ``learning_starts=4000``,
one gradient step per episode). Both explore with Gaussian noise of 0.1 action-Box widths (SB3 has no
macro-epsilon scheme), so both play the same kind of episodes; each side first trains a warm-up until
its updates run, then the two alternate rounds of training episodes and the rates of the rounds are
compared. A third side trains ours with the paper's macro-epsilon exploration (no peer has it): its
rate gives the projection of a 400 000-episode run. Everything runs on one thread
(``torch.set_num_threads(1)``). Episodes get longer as a policy improves (up to 20 steps), so rates early
in training are higher than late in a run that learns; ``docs/results/ddpg.md`` has whole-run rates.
If SB3 is missing or raises, its side is recorded as failed and ours is still measured. Writes OUT.json
and OUT.md (``--out``).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the shared helpers (_cli, _results)
from _cli import Deadline, add_common_arguments, out_path, pick  # noqa: E402
from _results import INSTALL_BENCH, Failed, Sides, write_results  # noqa: E402

TARGET_RATIO = 1.5
FULL_RUN_EPISODES = 400_000
TARGET_FULL_RUN_HOURS = 2.0
JAL_CONFIG = "configs/free_kick/ddpg_jal.yaml"


@dataclass
class Side:
    name: str
    episodes: int = 0
    steps: int = 0  # env time steps (1 s each) played in measured rounds
    simulated: float = 0.0  # simulated seconds played
    seconds: float = 0.0  # wall-clock
    cpu_seconds: float = 0.0  # this process's CPU time: what a shared machine's load does not inflate
    rates: list | None = None

    def add(self, played: tuple[int, int, float], seconds: float, cpu_seconds: float) -> None:
        episodes, steps, simulated = played
        self.episodes += episodes
        self.steps += steps
        self.simulated += simulated
        self.seconds += seconds
        self.cpu_seconds += cpu_seconds
        self.rates = [*(self.rates or []), episodes / seconds]


# -- ours -------------------------------------------------------------------------------------------
class Ours:
    """The DDPG-JAL config through our trainer; ``train(n)`` plays n more training episodes.

    ``resume_from``: continue a copy of that JAL run directory from its newest checkpoint instead of
    starting afresh (the rate of a policy later in training, whose episodes are longer).
    """

    def __init__(self, seed: int, paper_exploration: bool = False, resume_from: str | None = None) -> None:
        from agents.config import load_run_config
        from agents.trainer import Trainer

        if resume_from is not None:
            self._copy = tempfile.TemporaryDirectory(prefix="ddpg_speed_")
            run_dir = shutil.copytree(resume_from, os.path.join(self._copy.name, "run"))
            self.trainer = Trainer.resume(run_dir, progress=False)
            self.trainer.config.eval.every = 0
            self.trainer.config.checkpoint.every = 0
            self.trainer.config.train.episodes = self.trainer.episode
            self.learner = self.trainer.runner.learner("team")
            return
        overrides = [f"seed={seed}", "train.episodes=0", "eval.every=0"]
        if not paper_exploration:
            overrides += ["learners.team.config.exploration=gaussian", "learners.team.config.gaussian_sigma=0.1"]
        config = load_run_config(JAL_CONFIG, overrides)
        self.trainer = Trainer(config, progress=False)
        self.learner = self.trainer.runner.learner("team")

    def train(self, episodes: int) -> tuple[int, int, float]:
        """Train ``episodes`` more; returns (episodes, env steps, simulated seconds)."""
        before = len(self.trainer.history)
        self.trainer.config.train.episodes += episodes
        self.trainer.run()
        rows = self.trainer.history[before:]
        return len(rows), sum(row["steps"] for row in rows), sum(row["time"] for row in rows)

    def warm_up(self) -> int:
        played = 0
        while self.learner.updates < 20:
            played += self.train(100)[0]
        return played


# -- Stable-Baselines3 ------------------------------------------------------------------------------
class Peer:
    """SB3's DDPG on FreeKickJAL-v0 with the same settings."""

    def __init__(self, seed: int) -> None:
        import gymnasium
        from stable_baselines3 import DDPG
        from stable_baselines3.common.noise import NormalActionNoise

        import marl_envs  # noqa: F401 (registers FreeKickJAL-v0)

        env = gymnasium.make("marl_envs/FreeKickJAL-v0", gamma=0.9)
        n = env.action_space.shape[0]
        # SB3 squashes to [-1, 1] before rescaling: 0.1 Box widths is sigma 0.2 there.
        noise = NormalActionNoise(mean=np.zeros(n), sigma=np.full(n, 0.2))
        self.model = DDPG(
            "MlpPolicy",
            env,
            learning_rate=1e-3,
            buffer_size=100_000,
            learning_starts=4000,
            batch_size=4000,
            tau=0.01,
            gamma=0.9,
            train_freq=(1, "episode"),
            gradient_steps=1,
            action_noise=noise,
            policy_kwargs={"net_arch": [64, 48, 32]},
            device="cpu",
            seed=seed,
            verbose=0,
        )
        self._started = False

    def train(self, episodes: int) -> tuple[int, int, float]:
        """Train ``episodes`` more; returns (episodes, env steps, simulated seconds) like :meth:`Ours.train`."""
        from stable_baselines3.common.callbacks import BaseCallback, StopTrainingOnMaxEpisodes

        class Played(BaseCallback):
            # The view's info["duration"] is the env time steps one decision covered.
            steps, simulated = 0, 0.0

            def _on_step(self) -> bool:
                for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
                    self.steps += info.get("duration", 1)
                    self.simulated += info.get("time", 0.0) if done else 0.0
                return True

        played = Played()
        self.model.learn(
            total_timesteps=10**9,
            callback=[StopTrainingOnMaxEpisodes(max_episodes=episodes), played],
            reset_num_timesteps=not self._started,
        )
        self._started = True
        return episodes, played.steps, played.simulated

    def warm_up(self) -> int:
        played = 0
        while self.model.num_timesteps < 4000 + 20 * 10 or self.model._n_updates < 20:
            played += self.train(100)[0]
        return played


# -- the update alone -------------------------------------------------------------------------------
def update_only(repeats: int, seconds: float | None = None, sides: Sides | None = None) -> dict:
    """Milliseconds per batch-4000 update: ours fused, ours autograd, SB3's DDPG.train(1 step).

    ``seconds`` bounds the timing loop: no new repeat starts once it has passed (at least one runs).
    A side that raises (SB3 missing, say) is recorded by ``sides`` and its entry is ``{"failed": ...}``.
    """
    sides = sides if sides is not None else Sides()
    from gymnasium import spaces

    from agents.base import LearnerSpec, Transition
    from agents.ddpg import Config, build

    obs_space = spaces.Box(-10, 10, (18,), np.float32)
    low = np.array([0, 0, -1, -1, -1] * 2, np.float32)
    act_space = spaces.Box(low, np.ones(10, np.float32))
    rng = np.random.default_rng(0)
    rows = [
        (rng.normal(size=18).astype(np.float32), rng.uniform(low, 1).astype(np.float32), float(rng.normal()),
         rng.normal(size=18).astype(np.float32), float(rng.integers(1, 6)), bool(rng.random() < 0.1))
        for _ in range(20_000)
    ]  # fmt: skip

    def ours(impl: str):
        spec = LearnerSpec("ddpg", ("team",), obs_space, act_space, np.random.SeedSequence(0), ("a", "b"))
        learner = build(spec, Config(update_impl=impl))
        for obs, action, reward, next_obs, elapsed, done in rows:
            learner.observe(Transition("team", obs, action, reward, next_obs, elapsed, done, False))
        return learner.end_episode

    def sb3():
        peer = Peer(0).model
        peer.learn(total_timesteps=5000)  # fills its buffer past learning_starts
        return lambda: peer.train(gradient_steps=1, batch_size=4000)

    makers = {"fused": lambda: ours("fused"), "autograd": lambda: ours("autograd"), "sb3": sb3}
    updates, failed = {}, {}
    for name, make in makers.items():
        update = sides.run(name, make, ours=name != "sb3", install=INSTALL_BENCH)
        if isinstance(update, Failed):
            failed[name] = update.record()
        else:
            updates[name] = update
    samples: dict[str, list[float]] = {name: [] for name in updates}
    deadline = Deadline(seconds)
    for _ in range(repeats):
        for name in list(samples):
            start = time.perf_counter()
            outcome = sides.run(name, lambda name=name: [updates[name]() for _ in range(20)], ours=name != "sb3")
            if isinstance(outcome, Failed):
                failed[name] = outcome.record()
                del samples[name]
                continue
            samples[name].append((time.perf_counter() - start) / 20 * 1e3)
        if deadline.passed():
            break
    return {**{name: min(values) for name, values in samples.items()}, **failed}


def train_round(
    runner: Ours | Peer, episodes: int, seconds: float | None
) -> tuple[tuple[int, int, float], float, float]:
    """One measured round: ``episodes`` training episodes, or fewer if ``seconds`` pass first.

    With a time budget the round trains 20 episodes at a time and reads the clock between them.
    Returns ((episodes, env steps, simulated seconds), wall seconds, CPU seconds).
    """
    chunk = episodes if seconds is None else min(episodes, 20)
    deadline = Deadline(seconds)
    start, cpu_start = time.perf_counter(), time.process_time()
    played, steps, simulated = 0, 0, 0.0
    while played < episodes:
        more, more_steps, more_simulated = runner.train(min(chunk, episodes - played))
        played, steps, simulated = played + more, steps + more_steps, simulated + more_simulated
        if deadline.passed():
            break
    return (played, steps, simulated), time.perf_counter() - start, time.process_time() - cpu_start


def compare(
    episodes: int,
    rounds: int,
    seed: int = 0,
    later: str | None = None,
    seconds: float | None = None,
    sides: Sides | None = None,
) -> dict:
    """The side-by-side training comparison (see the module docstring); the figures and the sides.

    ``seconds`` caps each measured round of each side (see :func:`train_round`). A side that raises is
    recorded by ``sides`` under ``"failed"`` and left out; figures that need it (the ratio needs ours and
    SB3, the projection the paper-exploration side) are None.
    """
    sides = sides if sides is not None else Sides()
    torch.set_num_threads(1)
    names = {
        "ours": "ours: marl DDPG-JAL on free_kick_v0",
        "sb3": "SB3 DDPG on FreeKickJAL-v0",
        "paper": "ours, paper's exploration",
    }
    makers = {
        "ours": lambda: Ours(seed),
        "sb3": lambda: Peer(seed),
        "paper": lambda: Ours(seed, paper_exploration=True, resume_from=later),
    }
    runners: dict[str, Ours | Peer] = {}
    warm: dict[str, int] = {}
    failed: dict[str, str] = {}
    for key, make in makers.items():
        # Built and warmed up together: a peer whose constructor or first updates raise fails here.
        built = sides.run(
            names[key], lambda make=make: _built_and_warm(make()), ours=key != "sb3", install=INSTALL_BENCH
        )
        if isinstance(built, Failed):
            failed[key] = built.error
        else:
            runners[key], warm[key] = built
    if later and "paper" in runners:
        names["paper"] += f", from episode {runners['paper'].trainer.episode}"
    measured = {key: Side(names[key]) for key in runners}
    for _ in range(rounds):
        for key, runner in list(runners.items()):
            outcome = sides.run(
                names[key], lambda runner=runner: train_round(runner, episodes, seconds), ours=key != "sb3"
            )
            if isinstance(outcome, Failed):
                failed[key] = outcome.error
                del runners[key], measured[key]
                continue
            measured[key].add(*outcome)
    rate = {k: s.episodes / s.seconds for k, s in measured.items()}
    cpu_rate = {k: s.episodes / s.cpu_seconds for k, s in measured.items()}
    both = "ours" in rate and "sb3" in rate
    try:
        import stable_baselines3

        sb3_version = stable_baselines3.__version__
    except ImportError:
        sb3_version = None
    return {
        "sides": measured,
        "names": names,
        "failed": failed,
        "episodes_per_second": rate,
        "episodes_per_cpu_second": cpu_rate,
        "ratio": rate["ours"] / rate["sb3"] if both else None,
        "cpu_ratio": cpu_rate["ours"] / cpu_rate["sb3"] if both else None,
        "round_rates": {k: s.rates for k, s in measured.items()},
        "steps_per_episode": {k: s.steps / s.episodes for k, s in measured.items()},
        "warm_up_episodes": warm,
        "projected_400k_hours": FULL_RUN_EPISODES / cpu_rate["paper"] / 3600 if "paper" in cpu_rate else None,
        "stable_baselines3": sb3_version,
    }


def _built_and_warm(runner: Ours | Peer) -> tuple[Ours | Peer, int]:
    return runner, runner.warm_up()


def build_parser() -> argparse.ArgumentParser:
    """The script's options (``marl bench ddpg-speed --help``)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=None, help="training episodes per round (400; --quick 50)")
    parser.add_argument("--rounds", type=int, default=None, help="alternating rounds per side (3; --quick 1)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--update-only", action="store_true", help="time the batch-4000 update alone")
    parser.add_argument(
        "--later", metavar="RUN_DIR",
        help="the paper-exploration side continues a copy of this JAL run (e.g. one of marl reproduce ddpg's)",
    )  # fmt: skip
    add_common_arguments(
        parser,
        "ddpg_speed",
        quick="50 episodes per round, one round (each side's warm-up still runs until its updates do); "
        "--update-only: one repeat",
        seconds="caps each side's measured round: it stops after --episodes episodes or S seconds, whichever "
        "comes first (the clock is read every 20 episodes; warm-ups are not capped). With --update-only: no "
        "new repeat of the timing starts after S seconds",
        json_alias=True,
    )
    return parser


def markdown(result: dict, command: str) -> str:
    """The figures as a table: one row per side (``result["sides"]`` as dicts), failed sides with their error."""
    lines = [f"DDPG training speed, `{command}`:", ""]
    if "update_ms" in result:
        lines += ["| update | ms per batch-4000 update |", "|---|---|"]
        for name, ms in result["update_ms"].items():
            lines.append(f"| {name} | failed: {ms['failed']} |" if isinstance(ms, dict) else f"| {name} | {ms:.2f} |")
        return "\n".join([*lines, ""])
    lines += ["| side | episodes / s | per CPU s | env steps / episode |", "|---|---|---|---|"]
    for key, side in result["sides"].items():
        lines.append(
            f"| {side['name']} | {result['episodes_per_second'][key]:.1f} | "
            f"{result['episodes_per_cpu_second'][key]:.1f} | {result['steps_per_episode'][key]:.2f} |"
        )
    for key, error in result["failed"].items():
        lines.append(f"| {result['names'][key]} | failed: {error} | | |")
    ratio, hours = result["ratio"], result["projected_400k_hours"]
    lines += [
        "",
        f"Ratio ours / SB3: {'not measured' if ratio is None else f'{ratio:.2f}x'} (target {TARGET_RATIO}x); "
        f"{FULL_RUN_EPISODES} episodes at the paper-exploration rate: "
        f"{'not measured' if hours is None else f'{hours:.2f} h'} (target < {TARGET_FULL_RUN_HOURS} h).",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.episodes = pick(args.episodes, args.quick, 50, 400)
    args.rounds = pick(args.rounds, args.quick, 1, 3)
    for flag, value in (("--episodes", args.episodes), ("--rounds", args.rounds)):
        if value < 1:
            parser.error(f"{flag} must be at least 1, got {value}")
    out = out_path(args)
    command = " ".join(["python", "benchmarks/ddpg_speed.py", *(sys.argv[1:] if argv is None else argv)])
    sides = Sides()
    torch.set_num_threads(1)
    info = {"python": platform.python_version(), "torch": torch.__version__, "threads": torch.get_num_threads()}
    if args.update_only:
        result = {"update_ms": update_only(1 if args.quick else 5, args.seconds, sides), **info}
        timed = {name: ms for name, ms in result["update_ms"].items() if not isinstance(ms, dict)}
        for name, ms in timed.items():
            print(f"{name:9s} {ms:6.2f} ms per batch-4000 update")
        if "sb3" in timed and "fused" in timed:
            print(f"SB3 / fused: {timed['sb3'] / timed['fused']:.2f}x")
    else:
        result = {**compare(args.episodes, args.rounds, args.seed, args.later, args.seconds, sides), **info}
        rate, cpu_rate = result["episodes_per_second"], result["episodes_per_cpu_second"]
        for key, side in result["sides"].items():
            rounds = ", ".join(f"{r:.1f}" for r in side.rates)
            median = statistics.median(side.rates)
            print(
                f"{side.name:45s} {rate[key]:7.1f} episodes/s (rounds: {rounds}; median {median:.1f}; "
                f"{cpu_rate[key]:.1f} per CPU second), "
                f"{result['steps_per_episode'][key]:.2f} env steps per episode"
            )
        ratio, hours = result["ratio"], result["projected_400k_hours"]
        if ratio is not None:
            verdict = "meets" if ratio >= TARGET_RATIO else "misses"
            print(
                f"ratio ours / SB3: {ratio:.2f}x wall-clock, {result['cpu_ratio']:.2f}x CPU time "
                f"({verdict} the {TARGET_RATIO}x target)"
            )
        if hours is not None:
            verdict = "meets" if hours < TARGET_FULL_RUN_HOURS else "misses"
            print(
                f"projected {FULL_RUN_EPISODES} episodes at the paper-exploration rate: {hours:.2f} h of one core's "
                f"time ({verdict} < {TARGET_FULL_RUN_HOURS} h)"
            )
        # The json keeps every figure of a side (the dataclass as a dict) under the side's key.
        result["sides"] = {key: vars(side) for key, side in result["sides"].items()}
    result["command"] = command
    write_results(out, result, markdown(result, command))
    return sides.exit_code()


if __name__ == "__main__":
    main()
