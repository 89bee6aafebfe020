"""The fast GraWoLF against its reference, the paper's equations on dense arrays (agents/grawolf_reference.py).

Both are trained side by side on reach_circle_v0, through the same calls with the same transitions: every
learner of the run is a :class:`SideBySide` that hands each call to both and compares them after it. The
actions, the update counts and the WoLF rate choices must be equal; the tables equal to rounding. They
cannot be bit-equal: the fast learner keeps the critic in a lazy form (``w = W + D E - F``, ``e = C E``,
agents/grawolf.py) that rounds differently from the dense ``w += beta delta e``, and its sums over the
features are matrix products in another order. So the tables are compared with ``assert_allclose`` to a
tolerance relative to each table's largest entry (near-zero entries are sums that cancel: their own
relative error means nothing). With time in seconds (the paper's setup) the differences stay near 1e-13
of that over hundreds of episodes, not growing. With time in steps they reach about 5e-10: the trace
decays to ``C`` = 1e-8 within an episode there (gamma lambda = 0.72 a step) before the fast learner
renormalises it, and ``D E`` and ``F``, about ``1 / C`` times larger than the ``w`` they give, carry
their rounding into it (at most about 2e-16 / 1e-8 of the weights).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from functools import partial
from typing import Any

import numpy as np
import pytest

from agents import grawolf
from agents.base import Learner, LearnerSpec, Stats, Transition
from agents.config import load_run_config
from agents.grawolf import AVG, COUNT, THETA, Config, GraWoLF, W
from agents.grawolf_reference import GraWoLFReference
from agents.trainer import Trainer

SECONDS_TOLERANCE = 1e-12  # of a table's largest entry; observed about 1e-13
STEPS_TOLERANCE = 1e-8  # observed about 5e-10; the lazy trace's bound about 2e-8


def close(fast: np.ndarray, reference: np.ndarray, tolerance: float) -> None:
    """assert_allclose to ``tolerance`` of the table's largest entry, with a cheap test first (it runs
    after every transition)."""
    atol = tolerance * float(np.abs(reference).max())
    if not (np.abs(fast - reference) <= atol + tolerance * np.abs(reference)).all():
        np.testing.assert_allclose(fast, reference, rtol=tolerance, atol=atol)


class SideBySide(Learner):
    """The fast learner and the reference, built from one spec (one seed), driven by the same calls."""

    def __init__(self, spec: LearnerSpec, config: Config, tolerance: float = SECONDS_TOLERANCE) -> None:
        self.tolerance = tolerance
        self.fast, self.reference = GraWoLF(spec, config), GraWoLFReference(spec, copy.deepcopy(config))
        self.gamma, self.time_unit = self.fast.gamma, self.fast.time_unit
        self.decisions = 0  # act() calls: each one compared

    def act(self, agent: str, obs: Any, explore: bool = True) -> int:
        action = self.fast.act(agent, obs, explore)
        assert self.reference.act(agent, obs, explore) == action, f"{agent}: decision {self.decisions} differs"
        self.decisions += 1
        return action

    def observe(self, transition: Transition) -> Stats:
        self.fast.observe(transition)
        self.reference.observe(transition)
        self.compare()
        return {}

    def compare(self) -> None:
        """The tables, the traces and the counters; mid-episode the fast critic is ``W + sum_j D_j E_j - F_j``."""
        fast, reference = self.fast, self.reference
        table = fast.table
        w = table[:, W].copy()
        for agent, column in fast._agent_column.items():
            memory = fast._memory[agent]
            w += memory.delta_sum * table[:, column] - table[:, column + 1]
            close(memory.decay_product * table[:, column], reference.memory[agent].e, self.tolerance)  # e = C E
        close(table[:, THETA], reference.theta, self.tolerance)
        close(table[:, AVG], reference.theta_avg, self.tolerance)
        close(w, reference.w, self.tolerance)
        assert np.array_equal(table[:, COUNT], reference.count)
        counters = ("updates", "win_rate_updates", "winning_updates")  # every WoLF choice the same
        fast_counts, reference_counts = ([getattr(x, name) for name in counters] for x in (fast, reference))
        assert fast_counts == reference_counts, f"(updates, win rate, winning): {fast_counts} v {reference_counts}"

    def start_episode(self, agents: Sequence[str]) -> None:
        self.fast.start_episode(agents)
        self.reference.start_episode(agents)

    def end_episode(self) -> Stats:
        stats = self.fast.end_episode()
        assert self.reference.end_episode() == stats
        self.compare()  # the fast trace now folded into W
        return stats

    def state_dict(self) -> dict[str, Any]:
        return {"fast": self.fast.state_dict(), "reference": self.reference.state_dict()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.fast.load_state_dict(state["fast"])
        self.reference.load_state_dict(state["reference"])


def train_side_by_side(
    monkeypatch: pytest.MonkeyPatch, episodes: int, *overrides: str, tolerance: float = SECONDS_TOLERANCE
) -> list[SideBySide]:
    """The project's default run (GraWoLF self-play on reach_circle_v0) with every learner a SideBySide."""
    # The runner builds its learners through the module's build().
    monkeypatch.setattr(grawolf, "build", partial(SideBySide, tolerance=tolerance))
    # A 4096-row table: the dense reference's every step is O(rows), and the hashing then shares many rows.
    settings = [f"train.episodes={episodes}", "train.progress=off", "learners.*.config.table_log2=12", *overrides]
    trainer = Trainer(load_run_config(overrides=settings))
    trainer.run()
    learners = [controller.learner for controller in trainer.runner.controllers]
    for learner in learners:
        assert isinstance(learner, SideBySide)
        # The same uniform draws consumed: the next one either would use is the same.
        fast, reference = learner.fast, learner.reference
        upcoming = fast._uniforms[-1] if fast._uniforms else copy.deepcopy(fast.rng).random()
        assert copy.deepcopy(reference.rng).random() == upcoming
    return learners


def test_the_reference_makes_the_fast_learners_decisions_in_self_play(monkeypatch):
    """The default run, 300 episodes: the same actions at every decision, the same tables to rounding."""
    attacker, defender = train_side_by_side(monkeypatch, 300)
    for learner in (attacker, defender):
        assert learner.decisions > 3000
        fast = learner.fast
        # WoLF did switch: some updates used each rate.
        assert 0 < fast.win_rate_updates < fast.updates
        assert np.abs(fast.table[:, THETA]).max() > 0.1  # the policies moved away from random


@pytest.mark.parametrize(
    ("overrides", "tolerance"),
    [
        (["learners.*.config.variant=slow", "learners.*.config.rate_decay=20"], SECONDS_TOLERANCE),
        (["learners.*.config.variant=fast", "learners.*.config.decision_rule=false"], SECONDS_TOLERANCE),
        (["learners.*.config.time_unit=steps", "train.reward_at=start"], STEPS_TOLERANCE),
    ],
    ids=["slow, decaying rates", "fast, a decision every step", "time in steps"],
)
def test_the_options_give_the_same_learning(monkeypatch, overrides, tolerance):
    for learner in train_side_by_side(monkeypatch, 60, *overrides, tolerance=tolerance):
        assert learner.decisions > 500


def test_a_shared_learner_gives_the_same_learning(monkeypatch):
    """One learner for both robots: shared weights, a trace each, updates interleaved."""
    data = {"learners": {"both": {"type": "grawolf", "agents": ["attacker", "defender"], "config": {}}}}
    monkeypatch.setattr(grawolf, "build", SideBySide)
    config = load_run_config(
        data=data | {"train": {"episodes": 60, "progress": "off"}},
        overrides=["learners.both.config.table_log2=12"],
    )
    trainer = Trainer(config)
    trainer.run()
    (learner,) = [controller.learner for controller in trainer.runner.controllers]
    assert learner.decisions > 1000
