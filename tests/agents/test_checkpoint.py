"""Checkpoint files: every state type round-trips exactly, without pickle; damage is detected."""

import numpy as np
import pytest

from agents import checkpoint


def test_round_trip_of_every_state_type(tmp_path):
    rng = np.random.default_rng(3)
    state = {
        "array": rng.normal(size=(3, 4)),
        "ints": np.arange(5, dtype=np.int32),
        "scalar": np.float32(1.5),
        "nested": {"list": [1, 2.5, "x", None, True], "tuple": (1, (2, 3)), 7: "int key"},
        "float": 0.1 + 0.2,
        "nan": float("nan"),
        "big": 2**100,
        "rng": dict(rng.bit_generator.state),
        "__odd": "a key that looks like a tag",
    }
    path = checkpoint.save(tmp_path / "a.ckpt", state)
    loaded = checkpoint.load(path)
    assert np.array_equal(loaded["array"], state["array"]) and loaded["array"].dtype == np.float64
    assert loaded["ints"].dtype == np.int32 and loaded["scalar"] == np.float32(1.5)
    assert loaded["nested"] == state["nested"]
    assert loaded["float"] == state["float"] and np.isnan(loaded["nan"]) and loaded["big"] == 2**100
    assert loaded["__odd"] == "a key that looks like a tag"
    restored = np.random.default_rng()
    restored.bit_generator.state = loaded["rng"]
    assert restored.random() == rng.random()
    assert [p.name for p in tmp_path.iterdir()] == ["a.ckpt"]  # no temporary file left behind


def test_torch_tensors_come_back_as_tensors(tmp_path):
    torch = pytest.importorskip("torch")
    generator = torch.Generator().manual_seed(0)
    state = {"weights": {"w": torch.randn(2, 3, generator=generator)}, "gen": generator.get_state()}
    loaded = checkpoint.load(checkpoint.save(tmp_path / "t.ckpt", state))
    assert torch.equal(loaded["weights"]["w"], state["weights"]["w"])
    other = torch.Generator()
    other.set_state(loaded["gen"])
    assert torch.equal(torch.rand(3, generator=other), torch.rand(3, generator=generator))


def test_objects_that_need_pickle_are_refused(tmp_path):
    with pytest.raises(TypeError, match="object arrays"):
        checkpoint.save(tmp_path / "x.ckpt", {"a": np.array([{}, 1], dtype=object)})
    with pytest.raises(TypeError, match="cannot be stored"):
        checkpoint.save(tmp_path / "x.ckpt", {"a": object()})


def test_damage_and_foreign_files_are_refused_by_name(tmp_path):
    path = checkpoint.save(tmp_path / "c.ckpt", {"a": np.zeros(100)})
    data = path.read_bytes()
    path.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    with pytest.raises(checkpoint.CheckpointError, match=f"checkpoint {path} is damaged: checksum"):
        checkpoint.load(path)
    path.write_bytes(data.replace(b'"version": 1', b'"version": 9'))
    with pytest.raises(checkpoint.CheckpointError, match="format version 9"):
        checkpoint.load(path)
    path.write_bytes(b"\x80\x04pickle")
    with pytest.raises(checkpoint.CheckpointError, match="not a marl checkpoint"):
        checkpoint.load(path)
