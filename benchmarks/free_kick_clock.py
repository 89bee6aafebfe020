"""Whether a trained free-kick policy lines up its kick by the clock or by the geometry.

The free kick's observation ends with the time step (0-20 s) as five bits. A policy can use them to
play a fixed sequence, "walk at 0 s, kick at 1 s", whatever the walk left the kicker facing. This
script replays a run's validation episodes (the run's ``eval.seed`` on, exploration off, the newest
checkpoint, as ``benchmarks/free_kick_starts.py``) and, at each decision of attacker_0 while the ball
still lies on its free-kick spot (the kicker lining up its first kick), asks the policy again on the same
observation with its clock one second earlier and one second later. A decision is *clock-keyed* when
one of those changes turns the walk into a kick or the kick into a walk. The table counts the
decisions, the kicks and the walks, and the clock-keyed ones among them, per start band: the kicker
angle ``b`` below 12° (the kicker nearly straight behind the ball, where one walk around it does not
line up the pass) and from 12° on.

    python benchmarks/free_kick_clock.py runs/fk/repro_sac_macro_budget/jal/seed_1

A policy trained with ``observation_features: free_kick_no_time`` never reads the bits, so all its
decisions come out clock-free. Nothing is trained and nothing is timed: a diagnostic, one core, about
a second per run.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import agents
from agents.ddpg.features import FREE_KICK_OBS_SIZE, FREE_KICK_TIME_BITS
from agents.experiments.free_kick_validation import check_free_kick

sys.path.insert(0, str(Path(__file__).resolve().parent))  # benchmarks/ is scripts, not a package
from free_kick_starts import kicker_angle, parse_replay_args, replay_parser

# the observation's clock, most significant bit first
TIME_BITS = slice(FREE_KICK_OBS_SIZE - FREE_KICK_TIME_BITS, FREE_KICK_OBS_SIZE)
HARD_ANGLE = 12.0  # degrees: below it, one walk around the ball does not line up the pass


def with_clock(observation: np.ndarray, second: int) -> np.ndarray:
    """``observation`` with its five time bits set to ``second``."""
    changed = np.array(observation, copy=True)
    changed[TIME_BITS] = [(second >> (4 - i)) & 1 for i in range(5)]
    return changed


def is_kick(action: np.ndarray) -> bool:
    """The macro action an attacker's five values select (the larger selector; ties walk)."""
    return bool(action[1] > action[0])


def kicker_choice(policies: Any, observations: dict[str, np.ndarray], second: int) -> bool:
    """Whether attacker_0's learner kicks on the current observations with the clock read as ``second``.

    Asks the learner directly, so the episode's own decision (already taken) is left as it was."""
    for slot in policies.runner.slots:
        if "attacker_0" not in slot.members:
            continue
        view = observations[slot.members[0]] if slot.joint else observations["attacker_0"]
        action = np.asarray(slot.learner.act(slot.id, with_clock(view, second), False))
        offset = 5 * slot.members.index("attacker_0") if slot.joint else 0
        return is_kick(action[offset : offset + 5])
    raise ValueError("no learner plays attacker_0 in this run")


def replay(run_dir: str, episodes: int, seed: int | None = None) -> list[tuple[float, int, bool, bool]]:
    """``(b in degrees, second, kicked, clock-keyed)`` of every lining-up decision of attacker_0."""
    policies = agents.load(run_dir)
    check_free_kick(policies.env_id, run_dir)
    return decisions(policies, episodes, policies.config.eval.seed if seed is None else seed)


def decisions(policies: Any, episodes: int, seed: int) -> list[tuple[float, int, bool, bool]]:
    """:func:`replay` on loaded ``policies`` (``agents.load``), episode ``k`` reset with ``seed + k``."""
    env = policies.make_env()
    spot = np.asarray(env.unwrapped.ball_start if hasattr(env, "unwrapped") else env.ball_start)
    rows = []
    for k in range(episodes):
        observations, infos = env.reset(seed=seed + k)
        policies.reset()
        b = kicker_angle(observations["attacker_0"])
        second = 0
        while env.agents:
            obs = observations["attacker_0"]
            lining_up = np.allclose(obs[6:8], spot) and not np.any(obs[8:10])
            actions = policies.act(observations, infos)
            if lining_up and infos["attacker_0"].get("ready", True):
                kicked = is_kick(actions["attacker_0"])
                keyed = any(
                    kicker_choice(policies, observations, other) != kicked
                    for other in (second - 1, second + 1)
                    if 0 <= other <= 20
                )
                rows.append((b, second, kicked, keyed))
            observations, _, _, _, infos = env.step(actions)
            second += 1
    return rows


def table(runs: dict[str, list[tuple[float, int, bool, bool]]]) -> str:
    """Markdown: per run and start band, the lining-up decisions, then the kicks and the walks among
    them, each with how many of them are clock-keyed in brackets."""
    lines = [
        "| run | b < 12°: decisions | kicks (clock-keyed) | walks (clock-keyed) "
        "| b ≥ 12°: decisions | kicks (clock-keyed) | walks (clock-keyed) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, rows in runs.items():
        cells = []
        for inside in (lambda b: b < HARD_ANGLE, lambda b: b >= HARD_ANGLE):
            band = [r for r in rows if inside(r[0])]
            cells.append(str(len(band)))
            for kicks in (True, False):
                chosen = [r for r in band if r[2] == kicks]
                cells.append(f"{len(chosen)} ({sum(r[3] for r in chosen)})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_replay_args(replay_parser(__doc__.split("\n\n")[0]), argv)
    runs = {"/".join(Path(run).parts[-2:]): replay(run, args.episodes, args.seed) for run in args.runs}
    print(table(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
