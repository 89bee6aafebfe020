"""Checkpoint files: a state tree stored without pickle, written atomically, checked on load.

A state tree (see :mod:`agents.base`) is split into a JSON skeleton and its arrays; the file is::

    MARL-CHECKPOINT\\n
    {"version": 1, "sha256": "<hex of the payload>", "payload_bytes": N}\\n
    <payload: an .npz archive with the JSON skeleton as "__tree__" and every array as "a0", "a1", ...>

Loading reads the header, checks the payload's length and SHA-256 and only then opens it with
``numpy.load(allow_pickle=False)``: a truncated, damaged or foreign file is refused with a
:class:`CheckpointError` naming it, and nothing is ever unpickled. The checksum proves the file intact,
not who wrote it, so the tree is also checked before it is rebuilt (:func:`check_tree`): only the
node forms the encoder writes, arrays that exist and have allowed dtypes, nesting at most
:data:`MAX_DEPTH` deep; :func:`check_trainer_state` then checks a trainer checkpoint's own keys.
Torch tensors are stored as numpy arrays with their dtype and come back as CPU tensors (torch is
imported only then), so numpy-only learners never need torch. Writing goes to a temporary file in the
same directory, is flushed to disk, and is renamed over the target: a reader (or a resume after
SIGKILL) sees the old file or the new one, never half of one.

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
    except (ValueError, KeyError, TypeError, RecursionError) as err:
        raise CheckpointError(f"checkpoint {name} is damaged: unreadable header") from err
    if version != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {name} has format version {version}; this code reads {FORMAT_VERSION}")
    payload = data[end + 1 :]
    if len(payload) != size:
        raise CheckpointError(f"checkpoint {name} is damaged: {len(payload)} payload bytes, header says {size}")
    actual = hashlib.sha256(payload).hexdigest()
    if actual != digest:
        raise CheckpointError(f"checkpoint {name} is damaged: checksum {actual[:12]}... != {digest[:12]}...")
    _check_archive_sizes(payload, name)
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
        tree = arrays.pop("__tree__")
        if tree.dtype != np.uint8 or tree.ndim != 1:
            raise ValueError(f"its __tree__ is {tree.dtype} of shape {tree.shape}, not the bytes of a JSON text")
        skeleton = json.loads(tree.tobytes().decode())
    except RecursionError:  # json.loads recurses once per level: a forged tree can be nested 100 000 deep
        raise CheckpointError(f"checkpoint {name}: its tree is nested deeper than {MAX_DEPTH} levels") from None
    except (ValueError, KeyError, OSError) as err:
        raise CheckpointError(f"checkpoint {name} is damaged: {err}") from err
    check_tree(skeleton, arrays, name)
    return _decode(skeleton, arrays)


MAX_DEPTH = 64  # nesting of a state tree; the learners' trees are about ten deep
# numpy dtype kinds an array may have: booleans, integers and floats (no objects, records or datetimes).
ARRAY_KINDS = frozenset("biufc")
# torch dtypes a tensor may be rebuilt as, each with the numpy dtype its array must then have.
TENSOR_DTYPES = {
    "float16": "float16",
    "float32": "float32",
    "float64": "float64",
    "complex64": "complex64",
    "complex128": "complex128",
    "int8": "int8",
    "int16": "int16",
    "int32": "int32",
    "int64": "int64",
    "uint8": "uint8",
    "bool": "bool",
}
_WRAPPERS = {
    "__float__": (),
    "__array__": (),
    "__scalar__": (),
    "__tensor__": ("dtype",),
    "__tuple__": (),
    "__dict__": (),
}


def check_tree(skeleton: Any, arrays: Mapping[str, np.ndarray], name: str) -> None:
    """Refuse a state tree the encoder could not have written: a :class:`CheckpointError` naming the field.

    Checked without recursion (a stack), so a deep forgery cannot exhaust Python's stack: at most
    :data:`MAX_DEPTH` levels, only the node forms of :func:`_encode`, array references that exist in the
    archive with a dtype of :data:`ARRAY_KINDS`, ``__scalar__`` arrays of shape ``()``, tensors of a dtype
    in :data:`TENSOR_DTYPES` whose array has the matching numpy dtype, and no archive entries but
    ``a<N>``.
    """
    for key in arrays:
        if not re.fullmatch(r"a\d+", key):
            raise CheckpointError(f"checkpoint {name}: unexpected entry {key!r} in its archive")
    stack: list[tuple[Any, str, int]] = [(skeleton, "root", 0)]
    while stack:
        node, where, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise CheckpointError(f"checkpoint {name}: {where}: nested deeper than {MAX_DEPTH} levels")
        if node is None or isinstance(node, bool | int | str):
            continue
        if isinstance(node, float):  # the encoder writes floats as {"__float__": repr}
            raise CheckpointError(f"checkpoint {name}: {where}: a bare JSON number {node!r}, not a stored float")
        if isinstance(node, list):
            stack.extend((v, f"{where}[{i}]", depth + 1) for i, v in enumerate(node))
            continue
        if not isinstance(node, dict):  # json.loads gives nothing else; kept for callers with other trees
            raise CheckpointError(f"checkpoint {name}: {where}: unexpected {type(node).__name__}")
        tags = [key for key in node if key in _WRAPPERS]
        if not tags:
            bad = next((key for key in node if key.startswith("__")), None)
            if bad is not None:
                raise CheckpointError(f"checkpoint {name}: {where}: unknown node {bad!r}")
            stack.extend((v, f"{where}.{k}", depth + 1) for k, v in node.items())
            continue
        tag = tags[0]
        if set(node) != {tag, *_WRAPPERS[tag]}:
            raise CheckpointError(f"checkpoint {name}: {where}: a {tag} node with keys {sorted(node)}")
        value = node[tag]
        if tag == "__float__":
            try:
                float(value)
            except (TypeError, ValueError):
                raise CheckpointError(f"checkpoint {name}: {where}: {value!r} is not a stored float") from None
        elif tag in ("__array__", "__scalar__", "__tensor__"):
            array = _referenced_array(value, arrays, name, where)
            if tag == "__scalar__" and array.shape != ():
                raise CheckpointError(f"checkpoint {name}: {where}: a scalar stored as an array of shape {array.shape}")
            if tag == "__tensor__":
                dtype = node["dtype"]
                if not isinstance(dtype, str) or dtype not in TENSOR_DTYPES:
                    raise CheckpointError(
                        f"checkpoint {name}: {where}: tensor dtype {dtype!r}; expected one of {sorted(TENSOR_DTYPES)}"
                    )
                if array.dtype != np.dtype(TENSOR_DTYPES[dtype]):
                    raise CheckpointError(
                        f"checkpoint {name}: {where}: a {dtype} tensor stored as a {array.dtype} array"
                    )
        elif tag == "__tuple__":
            if not isinstance(value, list):
                raise CheckpointError(f"checkpoint {name}: {where}: a tuple node holding {type(value).__name__}")
            stack.extend((v, f"{where}[{i}]", depth + 1) for i, v in enumerate(value))
        else:  # __dict__: [key, value] pairs
            if not isinstance(value, list):
                raise CheckpointError(f"checkpoint {name}: {where}: a dict node holding {type(value).__name__}")
            for i, item in enumerate(value):
                if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str | int)) or isinstance(
                    item[0], bool
                ):
                    raise CheckpointError(
                        f"checkpoint {name}: {where}: entry {i} is not a [str or int key, value] pair"
                    )
                stack.append((item[1], f"{where}[{item[0]!r}]", depth + 1))


def _referenced_array(index: Any, arrays: Mapping[str, np.ndarray], name: str, where: str) -> np.ndarray:
    if isinstance(index, bool) or not isinstance(index, int) or f"a{index}" not in arrays:
        raise CheckpointError(f"checkpoint {name}: {where}: refers to array {index!r}, which the file does not hold")
    array = arrays[f"a{index}"]
    if array.dtype.kind not in ARRAY_KINDS:
        raise CheckpointError(
            f"checkpoint {name}: {where}: array of dtype {array.dtype}; expected booleans, integers or floats"
        )
    return array


def _check_archive_sizes(payload: bytes, name: str) -> None:
    """Refuse an archive whose members would inflate far beyond the file (the encoder stores them raw)."""
    import zipfile

    try:
        with zipfile.ZipFile(io.BytesIO(payload)) as archive:
            inflated = sum(info.file_size for info in archive.infolist())
    except (zipfile.BadZipFile, ValueError, OSError) as err:
        raise CheckpointError(f"checkpoint {name} is damaged: {err}") from err
    if inflated > 2 * len(payload) + (1 << 20):
        raise CheckpointError(
            f"checkpoint {name}: its archive inflates to {inflated} bytes from {len(payload)}; this code writes "
            "uncompressed archives only"
        )


def check_trainer_state(state: Any, name: str | os.PathLike) -> dict[str, Any]:
    """``state`` if it has the keys and value types of a trainer checkpoint, else a CheckpointError naming
    the file and the key (``kind``, ``episode``, ``config``, ``learners``, ``metrics_bytes``, ``csv_columns``)."""

    def refuse(key: str, expected: str, value: Any) -> CheckpointError:
        return CheckpointError(f"checkpoint {name}: {key}: expected {expected}, got {_shown(value)}")

    if not isinstance(state, dict) or state.get("kind") != "marl-trainer":
        raise CheckpointError(f"checkpoint {name} is not a trainer checkpoint (no kind: marl-trainer)")
    missing = [k for k in ("episode", "learners", "metrics_bytes", "csv_columns") if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint {name}: {missing[0]}: missing; a trainer checkpoint has it")
    episode = state["episode"]
    if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
        raise refuse("episode", "an integer >= 0", episode)
    if state.get("config") is not None and not isinstance(state["config"], dict):
        raise refuse("config", "a mapping", state["config"])
    learners = state["learners"]
    if not isinstance(learners, dict):
        raise refuse("learners", "a mapping of learner name to state", learners)
    for key, value in learners.items():
        if not isinstance(key, str) or not isinstance(value, dict):
            raise refuse(f"learners.{key}", "a mapping of learner state", value)
    sizes = state["metrics_bytes"]
    if not isinstance(sizes, dict):
        raise refuse("metrics_bytes", "a mapping of file name to size", sizes)
    for key, value in sizes.items():
        if not isinstance(key, str) or isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise refuse(f"metrics_bytes.{key}", "a size in bytes >= 0", value)
    columns = state["csv_columns"]
    if not isinstance(columns, dict):
        raise refuse("csv_columns", "a mapping of file name to columns", columns)
    for key, value in columns.items():
        if not isinstance(value, list) or not all(isinstance(c, str) for c in value):
            raise refuse(f"csv_columns.{key}", "a list of column names", value)
    return state


def _shown(value: Any) -> str:
    text = repr(value)
    return f"{text[:60]}... ({type(value).__name__})" if len(text) > 60 else f"{text} ({type(value).__name__})"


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
        if self.run_dir.exists() and not self.run_dir.is_dir():
            raise ValueError(f"run directory {self.run_dir} is a file, not a directory; choose another --out")
        try:
            self.run_dir.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError) as err:  # a parent is a file
            raise ValueError(f"run directory {self.run_dir} cannot be created: {err.strerror}") from err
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
