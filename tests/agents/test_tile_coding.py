"""The tile coder: generalisation between neighbours, the action dimension, determinism across processes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from agents.tile_coding import OneHot, TileCoder

WIDTHS = [0.8, 1.6, 1.6, 0.8, 0.8, 1.6, 1.6]  # the circle task's: metres and metres per second


@pytest.fixture
def coder() -> TileCoder:
    return TileCoder(WIDTHS, num_actions=7, num_tilings=16, table_size=2**16)


def shared(coder: TileCoder, a, b, action_a: int = 3, action_b: int = 3) -> int:
    rows_a = set(coder.action_indices(np.asarray(a, dtype=np.float32), action_a).tolist())
    rows_b = set(coder.action_indices(np.asarray(b, dtype=np.float32), action_b).tolist())
    return len(rows_a & rows_b)


def test_neighbouring_points_share_most_tiles_and_far_ones_none(coder):
    point = np.array([1.2, 0.3, -0.4, 0.5, 0.1, 0.2, -0.3])
    assert shared(coder, point, point) == 16
    near = point + np.array([0.05, 0, 0, 0, 0, 0, 0])  # 5 cm along one distance dimension
    assert shared(coder, point, near) >= 14
    half_width = point + np.array([0.4, 0, 0, 0, 0, 0, 0])  # half a tile: about half the tilings
    assert 4 <= shared(coder, point, half_width) <= 12
    far = point + np.array([0.0, 0, 0, 2.0, 0, 0, 0])  # 2 m away: more than a tile in every tiling
    assert shared(coder, point, far) == 0


def test_generalisation_falls_with_distance(coder):
    point = np.zeros(7)
    counts = [shared(coder, point, point + np.array([0.0, 0, 0, d, 0, 0, 0])) for d in (0.0, 0.1, 0.3, 0.6, 0.85)]
    assert counts == sorted(counts, reverse=True)
    assert counts[0] == 16 and counts[-1] == 0  # beyond one width (0.8 m) nothing is shared


def test_adjacent_actions_share_most_tiles_and_the_extremes_none(coder):
    obs = np.array([1.0, 0.0, 0.2, 0.4, 0.0, 0.0, 0.1])
    for action in range(6):
        assert shared(coder, obs, obs, action, action + 1) >= 12
    assert shared(coder, obs, obs, 0, 6) == 0


def test_every_gap_between_neighbouring_actions_holds_a_tile_boundary(coder):
    # slot[t, a] is the action tile of action a in tiling t; a boundary between a and a+1 in some tiling
    # means the two actions are told apart there.
    for action in range(6):
        assert np.any(coder.slot[:, action] != coder.slot[:, action + 1])
    assert np.all(coder.slot[:, 0] != coder.slot[:, 6])


def test_rows_of_one_observation_are_distinct_and_in_the_table(coder):
    rng = np.random.default_rng(0)
    for obs in rng.uniform(-3, 3, (200, 7)):
        cells = coder.cells(obs)
        assert cells.shape == (16,) and cells.dtype == np.intp
        # Tiling t's cell lies in its own part of the table, so the 16 cells (32 rows) are distinct.
        assert np.array_equal(cells // (coder.num_cells // 16), np.arange(16))
        rows = np.concatenate([coder.action_indices(obs, a) for a in range(7)])
        assert len(set(rows.tolist())) == 32
        assert rows.min() >= 0 and rows.max() < coder.table_size


def test_cells_change_exactly_when_an_observation_crosses_a_tile_boundary(coder):
    """The cells are the decision rule's key: equal exactly when every tiling's cell is the same."""
    obs = np.array([1.0, 0.0, 0.2, 0.4, 0.0, 0.0, 0.1])
    assert np.array_equal(coder.cells(obs.copy()), coder.cells(obs))
    width = WIDTHS[0]
    offsets = np.arange(16) / 16  # dimension 0's displacement: t * 1 / 16 of a width
    rng = np.random.default_rng(1)
    changed = 0
    for x in rng.uniform(0.5, 2.5, 300):
        step = rng.uniform(0, width / 8)
        here, there = obs.copy(), obs.copy()
        here[0], there[0] = x, x + step
        same_cells = np.array_equal(np.floor(x / width + offsets), np.floor((x + step) / width + offsets))
        assert np.array_equal(coder.cells(here), coder.cells(there)) == same_cells
        changed += not same_cells
    assert 0 < changed < 300


def test_indices_are_stable_across_processes(coder):
    points = [[1.2, 0.3, -0.4, 0.5, 0.1, 0.2, -0.3], [0.26, -2.0, 2.0, -2.9, 2.9, 0.0, 1.5]]
    here = [coder.cells(np.asarray(p)).tolist() for p in points]
    script = (
        "import json, sys, numpy as np; from agents.tile_coding import TileCoder; "
        f"c = TileCoder({WIDTHS}, 7, 16, 2**16); "
        f"print(json.dumps([c.cells(np.asarray(p)).tolist() for p in {points}]))"
    )
    for hash_seed in ("0", "12345"):
        out = subprocess.run(
            [sys.executable, "-c", script],
            capture_output=True,
            text=True,
            check=True,
            env={"PYTHONHASHSEED": hash_seed, "PATH": "/usr/bin:/bin"},
        )
        assert json.loads(out.stdout) == here


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="widths"):
        TileCoder([0.8, -1.0], 7)
    with pytest.raises(ValueError, match="num_actions"):
        TileCoder([0.8], 1)
    with pytest.raises(ValueError, match="table_size"):
        TileCoder([0.8], 7, num_tilings=16, table_size=8)


def test_one_hot_is_the_tabular_case():
    features = OneHot(3, 2)
    assert features.cells(2).tolist() == [2]  # the rows 4, 5 of (2, a)
    assert features.action_indices(1, 1).tolist() == [3]
    with pytest.raises(ValueError, match="outside Discrete"):
        features.cells(3)
