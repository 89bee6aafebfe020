"""Checkpoint files: a state tree stored without pickle, written atomically, checked on load.

A state tree (see :mod:`agents.base`) is split into a JSON skeleton and its arrays; the file is::

    MARL-CHECKPOINT\\n
    {"version": 1, "sha256": "<hex of the payload>", "payload_bytes": N}\\n
    <payload: an .npz archive with the JSON skeleton as "__tree__" and every array as "a0", "a1", ...>

Loading reads the header, checks the payload's length and SHA-256 and only then opens it with
``numpy.load(allow_pickle=False)``: a truncated, damaged or foreign file is refused with a
:class:`CheckpointError` naming it, and nothing is ever unpickled. Torch tensors are stored as numpy
arrays with their dtype and come back as CPU tensors (torch is imported only then), so numpy-only
learners never need torch. Writing goes to a temporary file in the same directory, is flushed to disk,
and is renamed over the target: a reader (or a resume after SIGKILL) sees the old file or the new one,
never half of one.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

MAGIC = b"MARL-CHECKPOINT\n"
FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be read: damaged, truncated, of another format or version."""


# -- the state tree <-> (JSON skeleton, arrays) ----------------------------------------------------
def _encode(value: Any, arrays: list[np.ndarray], where: str) -> Any:
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return {"__float__": repr(value)}  # repr round-trips exactly, nan and inf included
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"state {where}: object arrays cannot be stored without pickle")
        arrays.append(value)
        return {"__array__": len(arrays) - 1}
    if isinstance(value, np.generic):
        arrays.append(np.asarray(value))
        return {"__scalar__": len(arrays) - 1}
    if type(value).__module__.startswith("torch") and type(value).__name__ in ("Tensor", "Parameter"):
        tensor = value.detach().cpu()
        dtype = str(tensor.dtype).removeprefix("torch.")
        try:
            arrays.append(tensor.numpy().copy())
        except TypeError as err:  # bfloat16 and friends have no numpy dtype
            raise TypeError(f"state {where}: torch dtype {dtype} cannot be stored") from err
        return {"__tensor__": len(arrays) - 1, "dtype": dtype}
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        if all(isinstance(k, str) and not k.startswith("__") for k in value):
            return {k: _encode(v, arrays, f"{where}.{k}") for k, v in value.items()}
        items = []
        for k, v in value.items():
            if not isinstance(k, str | int) or isinstance(k, bool):
                raise TypeError(f"state {where}: dict key {k!r} of type {type(k).__name__}; expected str or int")
            items.append([k, _encode(v, arrays, f"{where}[{k!r}]")])
        return {"__dict__": items}
    raise TypeError(
        f"state {where}: {type(value).__name__} cannot be stored; expected dict, list, tuple, str, int, float, "
        "bool, None, numpy arrays or torch tensors"
    )


def _decode(value: Any, arrays: Mapping[str, np.ndarray]) -> Any:
    if isinstance(value, list):
        return [_decode(v, arrays) for v in value]
    if not isinstance(value, dict):
        return value
    if "__float__" in value:
        return float(value["__float__"])
    if "__array__" in value:
        return arrays[f"a{value['__array__']}"]
    if "__scalar__" in value:
        return arrays[f"a{value['__scalar__']}"][()]
    if "__tensor__" in value:
        import torch

        tensor = torch.from_numpy(np.array(arrays[f"a{value['__tensor__']}"]))
        return tensor.to(getattr(torch, value["dtype"]))
    if "__tuple__" in value:
        return tuple(_decode(v, arrays) for v in value["__tuple__"])
    if "__dict__" in value:
        return {k: _decode(v, arrays) for k, v in value["__dict__"]}
    return {k: _decode(v, arrays) for k, v in value.items()}


# -- files ------------------------------------------------------------------------------------------
def encode_state(state: Mapping[str, Any]) -> bytes:
    """The complete checkpoint file content for ``state``."""
    arrays: list[np.ndarray] = []
    skeleton = json.dumps(_encode(state, arrays, "root"), separators=(",", ":"))
    buffer = io.BytesIO()
    payload_arrays = {f"a{i}": array for i, array in enumerate(arrays)}
    np.savez(buffer, __tree__=np.frombuffer(skeleton.encode(), dtype=np.uint8), **payload_arrays)
    payload = buffer.getvalue()
    header = {"version": FORMAT_VERSION, "sha256": hashlib.sha256(payload).hexdigest(), "payload_bytes": len(payload)}
    return MAGIC + json.dumps(header).encode() + b"\n" + payload


def decode_state(data: bytes, name: str) -> dict[str, Any]:
    """The state tree in checkpoint file content ``data``; ``name`` (the file) goes into every error."""
    if not data.startswith(MAGIC):
        raise CheckpointError(f"checkpoint {name} is not a marl checkpoint (no {MAGIC.strip().decode()} header)")
    end = data.find(b"\n", len(MAGIC))
    try:
        header = json.loads(data[len(MAGIC) : end])
        version, digest, size = header["version"], header["sha256"], header["payload_bytes"]
    except (ValueError, KeyError, TypeError) as err:
        raise CheckpointError(f"checkpoint {name} is damaged: unreadable header") from err
    if version != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {name} has format version {version}; this code reads {FORMAT_VERSION}")
    payload = data[end + 1 :]
    if len(payload) != size:
        raise CheckpointError(f"checkpoint {name} is damaged: {len(payload)} payload bytes, header says {size}")
    actual = hashlib.sha256(payload).hexdigest()
    if actual != digest:
        raise CheckpointError(f"checkpoint {name} is damaged: checksum {actual[:12]}... != {digest[:12]}...")
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
        skeleton = json.loads(arrays.pop("__tree__").tobytes().decode())
    except (ValueError, KeyError, OSError) as err:
        raise CheckpointError(f"checkpoint {name} is damaged: {err}") from err
    return _decode(skeleton, arrays)


def save(path: str | os.PathLike, state: Mapping[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically (temporary file, fsync, rename); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = encode_state(state)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as file:
        file.write(data)
        file.flush()
        os.fsync(file.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    return path


def load(path: str | os.PathLike) -> dict[str, Any]:
    """The state tree in the checkpoint file ``path`` (CheckpointError if damaged, FileNotFoundError if absent)."""
    path = Path(path)
    return decode_state(path.read_bytes(), str(path))


def _fsync_dir(directory: Path) -> None:
    # Makes the rename itself durable; not every platform can open a directory.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
