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

The module also holds the other file safety of a run directory: :class:`RunLock`, the advisory lock
(``fcntl.flock`` on ``RUN_DIR/run.lock``) that makes one process at a time its writer;
:func:`fsync_file`, which the trainer calls on the metrics files before every checkpoint that records
their sizes; and :func:`remove_stale_temporaries`, which clears the ``.NAME.tmp-PID`` files an atomic
write leaves behind when it is killed between writing and renaming.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

try:
    import fcntl
except ImportError:  # not on a POSIX system: the lock is not available (see RunLock)
    fcntl = None  # type: ignore[assignment]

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
    return write_atomic(path, data)


def write_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through ``.NAME.tmp-PID`` beside it (fsync, rename): old file or new one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as file:
        file.write(data)
        file.flush()
        os.fsync(file.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    return path


TEMPORARY = re.compile(r"^\..+\.tmp-\d+$")  # what write_atomic (and the trainer's CSV rewrite) names its temporaries


def remove_stale_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Delete the ``.NAME.tmp-PID`` files in ``directory``; the paths removed.

    Only call this while holding the directory's :class:`RunLock`: then no writer is alive that could
    still rename one of them, and each is the leftover of a write that was killed half-way.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    removed = []
    for path in sorted(directory.iterdir()):
        if TEMPORARY.match(path.name) and path.is_file():
            path.unlink()
            removed.append(path)
    return removed


def fsync_file(path: str | os.PathLike) -> None:
    """Flush a file's data to disk (the file was written and closed by ordinary appends)."""
    fd = os.open(path, os.O_RDWR)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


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


# -- one writer per run directory -------------------------------------------------------------------
LOCK_FILE = "run.lock"


class RunLockedError(ValueError):
    """The run directory is being written by another process (the message names its PID)."""


class RunLock:
    """The advisory write lock of a run directory: ``fcntl.flock`` on ``RUN_DIR/run.lock``.

    Train, resume, challenge and the sweep's workers hold it while they write a run directory; a second
    writer gets a :class:`RunLockedError` naming the holder's PID (written into the file while it is
    held). The lock belongs to the open file, so the kernel drops it when the holder dies, ``kill -9``
    included: a stale lock file never blocks anybody. It is not reentrant: a second ``RunLock`` on the
    same directory is refused in the same process too. On release the file is emptied but kept
    (deleting it would let two processes lock two different files of the same name), so an idle run
    directory's ``run.lock`` is empty and two equal runs leave equal directories. Without ``fcntl`` (not
    POSIX) the lock does nothing.

    Use it as a context manager, or :meth:`acquire` and :meth:`release`.
    """

    def __init__(self, run_dir: str | os.PathLike) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_FILE
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def acquire(self) -> RunLock:
        """Take the lock (creating the run directory if needed), or raise :class:`RunLockedError`."""
        if self._fd is not None or fcntl is None:
            return self
        self.run_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            os.close(fd)
            raise RunLockedError(
                f"run directory {self.run_dir} is being written by another process (PID {holder or 'unknown'}); "
                "wait for it to finish or stop it (the lock is its open file; it goes when the process does)"
            ) from err
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock (nothing if not held)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            os.ftruncate(fd, 0)  # emptied while still held: nobody reads a PID that no longer writes
            fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc_info: Any) -> None:
        self.release()

    def __del__(self) -> None:
        # A forgotten lock goes with its object; the kernel would drop it at exit anyway.
        with contextlib.suppress(OSError, AttributeError):
            self.release()
