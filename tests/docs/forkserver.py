"""A fork server that runs the docs snippets' ``marl ...`` and ``python SCRIPT.py ...`` commands.

Why: a docs command is a fresh interpreter that spends about 8 s of its 10 importing torch, then
torch._dynamo (which ``torch.optim`` imports when the first optimizer is made) and matplotlib, before its
20 quick episodes; with ~120 such commands the docs pages were more than half of the default test run.
The server imports those libraries once, then forks one child per command. The child takes the
command's argument list, working directory, environment and standard streams and runs it as
``python -m agents.cli ARGS`` / ``python SCRIPT ARGS`` would: through :mod:`runpy`, with the
``sys.path`` that command would have (its own directory first, then its ``PYTHONPATH``), the exit status
a fresh interpreter would give, and the global NumPy and torch generators reseeded as a new process's
are. Nothing of this repository is imported before the fork, so each child imports ``agents`` and
``marl_envs`` from the scratch copy its ``PYTHONPATH`` names. The server never runs a torch operation,
so no child inherits a started OpenMP pool (which is not fork-safe).

Protocol, one Unix-socket connection per command: the client (``python -IS forkserver.py client KIND
...``, what the snippets' ``marl`` and ``python`` shims run) sends its file descriptors 0-2 with the
first bytes (SCM_RIGHTS) and a JSON request ``{"kind", "target", "argv", "cwd", "env"}``, then shuts its
side; the server answers with the child's exit status once the child has ended. A client that finds no
server (none started, or it is gone) runs the command in a fresh interpreter instead, so the shims work
without one, only slower.

The module imports nothing but the standard library at the top: the client runs with ``-I -S``.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
from typing import Any

SOCKET_ENV = "MARL_SNIPPET_FORKSERVER"
# Imported once by the server, before any fork: the libraries a docs command spends its start-up on.
PRELOAD = (
    "numpy", "yaml", "pymunk", "gymnasium", "pettingzoo", "matplotlib.pyplot", "torch", "torch._dynamo",
    "torch.optim", "stable_baselines3",
)  # fmt: skip
_FIRST_CHUNK = 1 << 16


# -- the server -------------------------------------------------------------------------------------
def serve(path: str) -> None:
    """Preload :data:`PRELOAD`, listen on ``path`` and fork a child per request until the parent process
    (the pytest worker that started this) is gone or sends SIGTERM."""
    import importlib

    for name in PRELOAD:
        # An optional library this environment lacks: the commands that need it fail on their own.
        with contextlib.suppress(ImportError):
            importlib.import_module(name)
    parent = os.getppid()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path + ".binding")
    listener.listen(64)
    os.rename(path + ".binding", path)  # the socket appears under its name only once it accepts
    listener.settimeout(0.05)
    children: dict[int, socket.socket] = {}  # pid -> the connection waiting for its exit status
    while os.getppid() == parent:
        try:
            connection, _ = listener.accept()
        except TimeoutError:
            connection = None
        if connection is not None:
            connection.settimeout(None)
            request, fds = _receive(connection)
            pid = os.fork()
            if pid == 0:
                listener.close()
                for other in (connection, *children.values()):
                    other.close()
                _run_child(request, fds)  # never returns
            for fd in fds:
                os.close(fd)
            children[pid] = connection
        # Single-threaded on purpose: forking a process that runs other threads can copy a held lock.
        while children:
            pid, status = os.waitpid(-1, os.WNOHANG)
            if pid == 0:
                break
            done = children.pop(pid)
            with contextlib.suppress(OSError):  # the client was killed while its command ran: nobody to tell
                done.sendall(str(os.waitstatus_to_exitcode(status)).encode())
            done.close()


def _receive(connection: socket.socket) -> tuple[dict[str, Any], list[int]]:
    data, fds, _, _ = socket.recv_fds(connection, _FIRST_CHUNK, 3)
    chunks = [data]
    while chunk := connection.recv(_FIRST_CHUNK):
        chunks.append(chunk)
    return json.loads(b"".join(chunks)), fds


def _run_child(request: dict[str, Any], fds: list[int]) -> None:
    """Run one command in this forked child as a fresh interpreter would, then exit with its status."""
    import atexit
    import runpy
    import traceback

    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        if fd > 2:
            os.close(fd)
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    extra = [entry for entry in request["env"].get("PYTHONPATH", "").split(os.pathsep) if entry]
    site = sys.path[1:]  # the server's own first entry is this file's directory
    _reseed_global_generators()
    code = 0
    try:
        if request["kind"] == "module":
            sys.path[:] = [os.getcwd(), *extra, *site]
            sys.argv[:] = [request["target"], *request["argv"]]  # runpy puts the module's file first
            runpy.run_module(request["target"], run_name="__main__", alter_sys=True)
        else:
            script = request["target"]
            sys.path[:] = [os.path.dirname(os.path.abspath(script)), *extra, *site]
            sys.argv[:] = [script, *request["argv"]]
            runpy.run_path(script, run_name="__main__")
    except SystemExit as stop:
        code = _exit_code(stop.code)
    except BaseException:  # as the interpreter does for an uncaught exception: the traceback, status 1
        traceback.print_exc()
        code = 1
    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
        os._exit(code)


def _exit_code(code: object) -> int:
    """The status ``sys.exit(code)`` gives a fresh interpreter: None is 0, an int itself, else printed and 1."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code & 0xFF
    print(code, file=sys.stderr)
    return 1


def _reseed_global_generators() -> None:
    # A fresh process draws new global seeds; forked children would otherwise all share the server's.
    numpy = sys.modules.get("numpy")
    if numpy is not None:
        numpy.random.seed()
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.seed()


# -- the client -------------------------------------------------------------------------------------
def client(kind: str, argv: list[str]) -> None:
    """Run ``marl ARGV`` (``kind == "marl"``) or ``python ARGV`` through the server named by
    :data:`SOCKET_ENV` and exit with its status; without a server, or for a ``python`` command that is not
    ``python SCRIPT.py ...``, replace this process with the command itself."""
    python = sys.executable
    if kind == "marl":
        request = {"kind": "module", "target": "agents.cli", "argv": argv}
        fresh = [python, "-m", "agents.cli", *argv]
    else:
        fresh = [python, *argv]
        if not argv or not argv[0].endswith(".py") or not os.path.isfile(argv[0]):
            os.execv(python, fresh)
        request = {"kind": "script", "target": argv[0], "argv": argv[1:]}
    path = os.environ.get(SOCKET_ENV)
    connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        if not path:
            raise FileNotFoundError("no fork server")
        connection.connect(path)
    except OSError:
        connection.close()
        os.execv(python, fresh)
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    payload = json.dumps({**request, "cwd": os.getcwd(), "env": dict(os.environ)}).encode()
    socket.send_fds(connection, [payload], [0, 1, 2])
    connection.shutdown(socket.SHUT_WR)
    status = b"".join(iter(lambda: connection.recv(64), b""))
    if not status:
        print(f"fork server at {path} ended without the command's status", file=sys.stderr)
        sys.exit(1)
    code = int(status)
    if code < 0:  # the command was killed by a signal: end the same way, as a shell would see it
        import signal

        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
    sys.exit(code)


if __name__ == "__main__":
    if sys.argv[1] == "serve":
        serve(sys.argv[2])
    else:
        client(sys.argv[2], sys.argv[3:])
