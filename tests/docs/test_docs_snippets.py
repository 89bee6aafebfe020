"""Every Python and shell snippet of README.md and docs/**/*.md runs here, as a reader would run it.

Collected: fenced blocks whose info string is ``python``/``py`` (executed in-process), or
``bash``/``sh``/``shell``/``console`` (each command run with ``bash -e -o pipefail``; in a ``console``
block only the ``$ `` lines are commands). Blocks in any other language (``yaml``, ``text``, none) are
illustrations and are not collected. A page's blocks run in document order, in one scratch copy of the
repository (so ``configs/`` and ``benchmarks/`` are where the page says, and nothing the commands write
lands in the checkout), and its Python blocks share one namespace; test ids are ``PAGE:N``, N counting
the page's collected blocks from 1, so ``pytest -k 'training.md'`` runs one page.

Budgets: the shell commands run with ``MARL_DOCS_QUICK=1``, which the ``marl`` commands honour by cutting
every training, evaluation, sweep, reproduction and benchmark budget to a smoke-test size (see
``agents/commands/__init__.py``); the pages that show such commands say so in a sentence, which
:func:`test_pages_with_budgets_name_the_quick_variable` checks. So the commands on the page are the
commands that run, only the budget shrinks.

Start-up: the ``marl`` and ``python SCRIPT.py`` commands run through a fork server
(tests/docs/forkserver.py) that has imported torch and matplotlib once, because a quick command spends
most of its time importing them; each command still runs in a process of its own, from the page's scratch
copy, with its own arguments, environment, streams and exit status.

A block that cannot run here carries a visible marker on the line before its fence, with its reason::

    <!-- snippet: skip (needs the RLlib environment of its own, .venv-rllib) -->

Every other block must succeed. A small collector of our own rather than a plugin: pytest-markdown-docs
runs Python blocks only, and phmdoctest generates a test file per page and compares printed output; what
is needed here (shell commands run in a scratch copy with the quick budget, the skip marker, a page's
blocks in order) is a page of code either way, and this keeps it in one file with no new dependency.
"""

from __future__ import annotations

import contextlib
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from agents.cli import main
from agents.commands import QUICK_ENV, QUICK_EPISODES, quick_cap
from tests.docs.forkserver import SOCKET_ENV

FORKSERVER = Path(__file__).with_name("forkserver.py")

ROOT = Path(__file__).resolve().parents[2]
# One command's limit: a hung command fails its snippet instead of the whole run. A quick command takes
# one to three seconds through the fork server.
COMMAND_TIMEOUT_S = 120
PYTHON_LANGS = {"python", "py"}
SHELL_LANGS = {"bash", "sh", "shell", "console"}
# A fence: up to three spaces, then ``` or ~~~ (three or more), then the info string.
FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`]*?)\s*$")
# A marker comment stands on lines of its own (a marker quoted in running text is not one).
MARKER = re.compile(r"^ {0,3}<!--\s*snippet:(?P<body>.*?)-->[ \t]*$", re.S | re.M)
# Any comment line that starts like a marker: each must be a marker the parser understood.
MARKER_START = re.compile(r"^ {0,3}<!--\s*snippet\b", re.M)
SKIP = re.compile(r"^\s*skip\s*\((?P<reason>.*\S.*)\)\s*$", re.S)
# The marl subcommands that spend a budget MARL_DOCS_QUICK cuts (agents/commands/__init__.py).
BUDGETED = re.compile(r"\bmarl\s+(train|evaluate|challenge|sweep|reproduce|bench)\b")
# What a scratch copy leaves out: version control, environments, run outputs, caches, built sites.
COPY_IGNORE = shutil.ignore_patterns(
    ".git", ".venv*", "runs", "site", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
    ".ruff_cache", ".hypothesis", ".mypy_cache",
)  # fmt: skip


class MarkerError(ValueError):
    """A ``<!-- snippet: ... -->`` comment that is not a well-formed marker right before a collected block."""


@dataclass(frozen=True)
class Snippet:
    """One collected fenced block of a page."""

    page: str  # path relative to the repository, e.g. docs/training.md
    index: int  # 1-based among the page's collected blocks
    line: int  # 1-based line of the opening fence
    lang: str  # the info string's first word, lower case
    code: str  # the block's text, the fence's indentation removed
    skip: str | None = None  # the reason of a skip marker, None when the block runs

    @property
    def id(self) -> str:
        return f"{self.page}:{self.index}"

    @property
    def is_python(self) -> bool:
        return self.lang in PYTHON_LANGS

    def commands(self) -> list[str]:
        """The shell commands of the block, one per logical line (see :func:`shell_commands`)."""
        return shell_commands(self.code, console=self.lang == "console")


def parse_page(text: str, page: str) -> list[Snippet]:
    """The Python and shell blocks of a markdown page, with their skip markers.

    Raises MarkerError for a marker comment that is malformed (``skip`` without a reason, an unknown
    word) or that is not directly before a collected block (blank lines between are allowed): a marker
    that silently applies to nothing would leave its block untested or the reader misled. A marker
    shown inside a fenced block, or quoted in running text, is no marker.
    """
    lines = text.splitlines()
    blocks: list[tuple[int, int, str, int]] = []  # (opening line, closing line, fence, indent), 0-based
    i = 0
    while i < len(lines):
        opening = FENCE.match(lines[i])
        if opening:
            fence = opening.group("fence")
            closing = re.compile(rf"^ {{0,3}}{re.escape(fence[0])}{{{len(fence)},}}\s*$")
            end = i + 1
            while end < len(lines) and not closing.match(lines[end]):
                end += 1
            blocks.append((i, end, opening.group("info"), len(opening.group("indent"))))
            i = end
        i += 1
    inside = {n for start, end, _, _ in blocks for n in range(start, end + 1)}
    markers: dict[int, str] = {}  # 0-based line on which a marker ends -> its body
    starts: set[int] = set()  # the lines markers start on
    for match in MARKER.finditer(text):
        first, last = text.count("\n", 0, match.start()), text.count("\n", 0, match.end())
        if first not in inside:
            markers[last] = match.group("body")
            starts.add(first)
    for match in MARKER_START.finditer(text):
        line = text.count("\n", 0, match.start())
        if line not in inside and line not in starts:
            raise MarkerError(f"{page}:{line + 1}: a snippet marker must be one comment, '-->' ending its line")
    snippets: list[Snippet] = []
    used: set[int] = set()
    for start, end, info, indent in blocks:
        lang = (info.split() or [""])[0].lower()
        if lang not in PYTHON_LANGS | SHELL_LANGS:
            continue
        body = "\n".join(
            line[indent:] if line.startswith(" " * indent) else line.lstrip() for line in lines[start + 1 : end]
        )
        before = start - 1
        while before >= 0 and not lines[before].strip():
            before -= 1
        skip = None
        if before in markers:
            used.add(before)
            found = SKIP.match(markers[before])
            if not found:
                raise MarkerError(
                    f"{page}:{before + 1}: marker {markers[before].strip()!r}: expected 'skip (reason)', "
                    "e.g. <!-- snippet: skip (needs a Ray cluster) -->"
                )
            skip = " ".join(found.group("reason").split())
        snippets.append(Snippet(page, len(snippets) + 1, start + 1, lang, body + "\n", skip))
    for line in sorted(set(markers) - used):
        raise MarkerError(f"{page}:{line + 1}: a snippet marker must stand right before a python or shell block")
    return snippets


def shell_commands(code: str, console: bool = False) -> list[str]:
    """The commands of a shell block: ``\\``-continued lines joined into one command, blank lines and
    whole-line comments dropped (bash itself reads a comment after a command). In a ``console`` block only
    ``$ `` lines (and their continuations) are commands; the rest is output."""
    commands: list[str] = []
    current: list[str] = []
    for raw in code.splitlines():
        line = raw.rstrip()
        if not current:
            if console:
                if not line.startswith("$ "):
                    continue
                line = line[2:]
            if not line.strip() or line.lstrip().startswith("#"):
                continue
        if line.endswith("\\"):
            current.append(line[:-1])
            continue
        current.append(line)
        commands.append(" ".join(part.strip() for part in current))
        current = []
    if current:
        commands.append(" ".join(part.strip() for part in current))
    return commands


def pages() -> list[Path]:
    """README.md and every page under docs/, found anew at each run: a new page is tested as it lands."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def collect() -> list[Snippet]:
    snippets: list[Snippet] = []
    for path in pages():
        snippets += parse_page(path.read_text(encoding="utf-8"), path.relative_to(ROOT).as_posix())
    return snippets


SNIPPETS = collect()


# -- running a page ---------------------------------------------------------------------------------
@dataclass
class PageRun:
    """One page's snippets, run in document order in one scratch copy of the repository.

    Running block N first runs the page's earlier blocks (a page builds on what it showed before), once;
    a failure is remembered, so a later block of the page fails naming it instead of running on a
    half-made state.
    """

    snippets: list[Snippet]
    scratch: Path  # an empty directory for this page
    namespace: dict = field(default_factory=lambda: {"__name__": "__docs__"})
    results: dict[int, str | None] = field(default_factory=dict)  # index -> None (passed) or the failure
    forkserver: Path | None = None  # the socket of a fork server the shell commands go through, if any

    @property
    def workdir(self) -> Path:
        return self.scratch / "repo"

    def run(self, snippet: Snippet) -> None:
        """Run ``snippet`` (after the page's earlier blocks); pytest.fail with what went wrong."""
        for earlier in self.snippets:
            if earlier.index >= snippet.index or earlier.skip:
                continue
            if earlier.index not in self.results:
                self.results[earlier.index] = self._attempt(earlier)
            if self.results[earlier.index] is not None:
                pytest.fail(f"{snippet.id} depends on {earlier.id} (line {earlier.line}), which failed", pytrace=False)
        self.results[snippet.index] = failure = self._attempt(snippet)
        if failure is not None:
            pytest.fail(failure, pytrace=False)

    def _attempt(self, snippet: Snippet) -> str | None:
        if not self.workdir.exists():
            shutil.copytree(ROOT, self.workdir, ignore=COPY_IGNORE, symlinks=True)
        if snippet.is_python:
            return self._python(snippet)
        return self._shell(snippet)

    def _python(self, snippet: Snippet) -> str | None:
        with contextlib.chdir(self.workdir), _environment(_snippet_env(self.scratch)):
            try:
                exec(compile(snippet.code, f"{snippet.id} (line {snippet.line})", "exec"), self.namespace)
            except (Exception, SystemExit):  # not KeyboardInterrupt: Ctrl-C still stops the test run
                return f"{snippet.id} (line {snippet.line}) raised:\n{traceback.format_exc(limit=-6)}"
        return None

    def _shell(self, snippet: Snippet) -> str | None:
        env = {**os.environ, **_snippet_env(self.scratch), "PYTHONPATH": str(self.workdir)}
        env["PATH"] = f"{_shims(self.scratch)}{os.pathsep}{env.get('PATH', '')}"
        if self.forkserver is not None:
            env[SOCKET_ENV] = str(self.forkserver)
        for number, command in enumerate(snippet.commands(), 1):
            try:
                done = subprocess.run(
                    ["bash", "-e", "-o", "pipefail", "-c", command],
                    cwd=self.workdir, env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S,
                )  # fmt: skip
            except subprocess.TimeoutExpired:
                return f"{snippet.id} command {number} ran past {COMMAND_TIMEOUT_S} s: {command}"
            if done.returncode != 0:
                return (
                    f"{snippet.id} (line {snippet.line}) command {number} exited with {done.returncode}:\n"
                    f"  $ {command}\n--- stdout (end) ---\n{done.stdout[-3000:]}\n--- stderr (end) ---\n"
                    f"{done.stderr[-3000:]}"
                )
        return None


def _snippet_env(scratch: Path) -> dict[str, str]:
    """What every snippet runs with: the quick budgets, a headless plot backend, a private home for
    caches that libraries (matplotlib, Ray) write."""
    return {QUICK_ENV: "1", "MPLBACKEND": "Agg", "MPLCONFIGDIR": str(scratch / "mplconfig")}


@contextlib.contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """``os.environ`` with ``values`` set, as it was again afterwards."""
    saved = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _shims(scratch: Path) -> Path:
    """A directory of ``marl``, ``python`` and ``python3`` that run this test's interpreter, first on the
    PATH: the commands run against the scratch copy (PYTHONPATH) with the packages the tests have,
    whichever environment's ``marl`` the PATH would otherwise find. Each goes through the fork server's
    client (tests/docs/forkserver.py), which runs ``marl ...`` and ``python SCRIPT.py ...`` in a child of
    the server when the environment names one, and execs the command itself otherwise."""
    shims = scratch / "bin"
    if not shims.exists():
        shims.mkdir()
        client = f"exec {shlex.quote(sys.executable)} -IS {shlex.quote(str(FORKSERVER))} client"
        for name, kind in (("marl", "marl"), ("python", "python"), ("python3", "python")):
            path = shims / name
            path.write_text(f'#!/bin/sh\n{client} {kind} "$@"\n')
            path.chmod(0o755)
    return shims


@contextlib.contextmanager
def running_forkserver(prefix: str, wait: bool = False) -> Iterator[tuple[subprocess.Popen, Path]]:
    """tests/docs/forkserver.py serving on a socket in a fresh temporary directory, for the ``with``
    block: yields the process and the socket's path, which appears once the server has imported its
    libraries and accepts (a few seconds; ``wait`` blocks until then). A Unix socket's path is limited
    to about 100 bytes, so the directory is a short one under the system's temporary directory rather
    than pytest's. The server is stopped and its directory removed afterwards."""
    directory = Path(tempfile.mkdtemp(prefix=prefix))
    path = directory / "server.sock"
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    env.update(MPLBACKEND="Agg", MPLCONFIGDIR=str(directory / "mplconfig"))
    with open(directory / "server.log", "w") as log:
        server = subprocess.Popen(
            [sys.executable, str(FORKSERVER), "serve", str(path)], stdin=subprocess.DEVNULL, stdout=log,
            stderr=subprocess.STDOUT, env=env, cwd=directory,
        )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while wait and not path.exists() and server.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        if wait and not path.exists():
            raise RuntimeError(f"the fork server did not start: {(directory / 'server.log').read_text()}")
        yield server, path
    finally:
        server.terminate()
        server.wait(timeout=30)
        shutil.rmtree(directory, ignore_errors=True)


class PageRuns(dict[str, PageRun]):
    """One :class:`PageRun` per page, made on first use, each in its own temporary directory."""

    def __init__(self, tmp_path_factory: pytest.TempPathFactory, forkserver: Path | None = None) -> None:
        super().__init__()
        self.tmp_path_factory = tmp_path_factory
        self.forkserver = forkserver

    def __missing__(self, page: str) -> PageRun:
        scratch = self.tmp_path_factory.mktemp(re.sub(r"\W", "_", page))
        self[page] = run = PageRun([s for s in SNIPPETS if s.page == page], scratch, forkserver=self.forkserver)
        return run


@pytest.fixture(scope="session")
def page_runs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[PageRuns]:
    """The pages' runs, their shell commands going through one fork server per test process.

    The server is not waited for: until its socket appears (it imports torch first), the client runs
    commands in fresh interpreters.
    """
    with running_forkserver("marl-snippets-") as (_, path):
        yield PageRuns(tmp_path_factory, forkserver=path)


# -- the tests --------------------------------------------------------------------------------------
# A page's blocks build on each other: under pytest-xdist (`--dist loadgroup`) they stay on one worker,
# which runs them in order once, instead of every worker rerunning a page's earlier blocks.
@pytest.mark.parametrize("snippet", [pytest.param(s, id=s.id, marks=pytest.mark.xdist_group(s.page)) for s in SNIPPETS])
def test_snippet_runs(snippet: Snippet, page_runs: PageRuns) -> None:
    if snippet.skip:
        pytest.skip(f"marked in {snippet.page}:{snippet.line - 1}: {snippet.skip}")
    page_runs[snippet.page].run(snippet)


def test_pages_with_budgets_name_the_quick_variable() -> None:
    """A page that shows a budgeted ``marl`` command says, in its text, that MARL_DOCS_QUICK shrinks it."""
    silent = sorted(
        {
            s.page
            for s in SNIPPETS
            if not s.is_python and not s.skip and any(BUDGETED.search(c) for c in s.commands())
            and QUICK_ENV not in (ROOT / s.page).read_text(encoding="utf-8")
        }
    )  # fmt: skip
    assert not silent, f"these pages run budgeted commands without naming {QUICK_ENV}: {silent}"


def test_collects_the_pages_snippets() -> None:
    """The collector finds the docs' blocks: a regex that stopped matching would make every test vacuous."""
    assert {"README.md", "docs/training.md", "docs/agents/grawolf.md"} <= {s.page for s in SNIPPETS}
    assert sum(s.is_python for s in SNIPPETS) >= 5
    assert sum(not s.is_python and not s.skip for s in SNIPPETS) >= 10
    skipped = [s for s in SNIPPETS if s.skip]
    assert len(skipped) <= len(SNIPPETS) // 4, f"more than a quarter of the snippets skipped: {skipped}"


PAGE = """\
Text.

```python
x = 41
```

```yaml
not: collected
```

<!-- snippet: skip (needs a
cluster) -->

```bash
ray up cluster.yaml
```

```bash
marl train \\
    --set train.episodes=5   # a comment
# a whole-line comment

echo "$((x + 1))"
```

```console
$ marl envs
reach_circle ...
$ echo a \\
  b
```

```py
assert x == 41
```
"""


def test_parse_page_blocks_markers_and_commands() -> None:
    snippets = parse_page(PAGE, "page.md")
    # A marker shown inside a block, or quoted in running text, is no marker.
    assert (
        parse_page("Mark it `<!-- snippet: skip (x) -->`.\n\n```text\n<!-- snippet: skip (y) -->\n```\n", "p.md") == []
    )
    assert [(s.index, s.lang, s.skip) for s in snippets] == [
        (1, "python", None),
        (2, "bash", "needs a cluster"),
        (3, "bash", None),
        (4, "console", None),
        (5, "py", None),
    ]
    assert snippets[2].commands() == ["marl train --set train.episodes=5   # a comment", 'echo "$((x + 1))"']
    assert snippets[3].commands() == ["marl envs", "echo a b"]
    assert snippets[0].line == 3


@pytest.mark.parametrize(
    "bad",
    [
        "<!-- snippet: skip -->\n\n```bash\nls\n```\n",  # no reason
        "<!-- snippet: skip () -->\n```bash\nls\n```\n",  # an empty reason
        "<!-- snippet: ignore (x) -->\n```bash\nls\n```\n",  # not a marker word
        "<!-- snippet: skip (x) -->\n\nText.\n\n```bash\nls\n```\n",  # not right before the block
        "<!-- snippet: skip (x) -->\n```yaml\na: 1\n```\n",  # before a block that is not collected
        "<!-- snippet: skip (x) --> and text\n```bash\nls\n```\n",  # not a comment of its own
    ],
)
def test_malformed_or_stray_markers_are_refused(bad: str) -> None:
    with pytest.raises(MarkerError):
        parse_page(bad, "page.md")


def test_a_failing_snippet_fails_and_so_do_the_pages_later_blocks(tmp_path: Path) -> None:
    """The runner is not a formality: a command that exits non-zero, a pipeline whose first command fails
    and a Python block that raises each fail their test, and a block after a failed one fails too."""
    page = "```bash\ntrue\nfalse | cat\n```\n\n```python\nraise ValueError('stale')\n```\n\n```bash\ntrue\n```\n"
    snippets = parse_page(page, "broken.md")
    run = PageRun(snippets, tmp_path)
    with pytest.raises(pytest.fail.Exception, match=r"broken.md:1 .*command 2 exited with 1"):
        run.run(snippets[0])
    with pytest.raises(pytest.fail.Exception, match=r"broken\.md:2 depends on broken\.md:1"):
        run.run(snippets[1])
    fresh = PageRun(snippets[1:2], tmp_path / "second")
    with pytest.raises(pytest.fail.Exception, match="ValueError: stale"):
        fresh.run(snippets[1])


def test_shell_snippets_get_the_quick_budget_and_the_scratch_copy(tmp_path: Path) -> None:
    page = (
        f'```bash\ntest "${QUICK_ENV}" = 1\ntest -f configs/reach_circle/grawolf.yaml\n'
        f'test "$(python -c "import agents, pathlib; print(pathlib.Path(agents.__file__).parents[1])")" = "$PWD"\n```\n'
    )
    snippets = parse_page(page, "env.md")
    run = PageRun(snippets, tmp_path)
    run.run(snippets[0])
    assert run.workdir != ROOT and (run.workdir / "pyproject.toml").exists()


def test_the_quick_budget_cuts_and_says_so(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.delenv(QUICK_ENV, raising=False)
    assert quick_cap(4000, "train.episodes") == 4000
    monkeypatch.setenv(QUICK_ENV, "0")
    assert quick_cap(4000, "train.episodes") == 4000
    assert capsys.readouterr().err == ""
    monkeypatch.setenv(QUICK_ENV, "1")
    assert quick_cap(None, "--episodes") is None  # the command's own default, which the command then caps
    assert quick_cap(5, "--episodes") == 5
    assert quick_cap(4000, "train.episodes") == QUICK_EPISODES
    assert f"{QUICK_ENV} is set: train.episodes 4000 -> {QUICK_EPISODES}" in capsys.readouterr().err


def test_marl_train_honours_the_quick_budget(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv(QUICK_ENV, "1")
    out = tmp_path / "run"
    assert main(["train", "--set", "train.episodes=500", "--out", str(out), "--progress", "off", "--no-plot"]) == 0
    assert (out / "checkpoints" / f"ep_{QUICK_EPISODES:08d}.ckpt").exists()
    assert f"episodes: {QUICK_EPISODES}" in (out / "config.yaml").read_text()  # the run records what it ran


@pytest.fixture(scope="module")
def forkserver_for_test() -> Iterator[tuple[subprocess.Popen, Path]]:
    with running_forkserver("marl-fs-test-", wait=True) as served:
        yield served


PROBE = """\
import os, sys
import probe_lib
print("argv", sys.argv[1:], "cwd", os.getcwd(), "probe", os.environ.get("PROBE"), "lib", probe_lib.WHERE)
print("parent", os.getppid(), "path0", sys.path[0])
print("to stderr", file=sys.stderr)
if sys.argv[1] == "raise":
    raise RuntimeError("the probe raised")
sys.exit(int(sys.argv[1]))
"""


def _through_shims(tmp_path: Path, command: str, server: Path | None) -> subprocess.CompletedProcess:
    """``command`` run in bash the way a page's command runs: the shims first on the PATH, ``tmp_path``
    the working directory, ``tmp_path/lib`` the PYTHONPATH."""
    env = {**os.environ, "PROBE": "seen", "PYTHONPATH": str(tmp_path / "lib")}
    env["PATH"] = f"{_shims(tmp_path)}{os.pathsep}{env['PATH']}"
    env.pop(SOCKET_ENV, None)
    if server is not None:
        env[SOCKET_ENV] = str(server)
    return subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("served", [True, False], ids=["fork server", "no server"])
def test_the_shims_run_a_script_as_a_fresh_interpreter_would(
    served: bool, forkserver_for_test: tuple[subprocess.Popen, Path], tmp_path: Path
) -> None:
    """Through the fork server (a child of it runs the script) or without one (the script is exec'd):
    the same arguments, working directory, environment, PYTHONPATH, both streams and exit status."""
    server, path = forkserver_for_test
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "probe_lib.py").write_text("WHERE = 'lib'\n")
    (tmp_path / "tools").mkdir()
    (tmp_path / "tools" / "probe.py").write_text(PROBE)
    done = _through_shims(tmp_path, "python tools/probe.py 3 'two words'", path if served else None)
    assert done.returncode == 3, done.stderr
    assert f"argv ['3', 'two words'] cwd {tmp_path} probe seen lib lib" in done.stdout
    assert f"path0 {tmp_path / 'tools'}" in done.stdout
    assert done.stderr == "to stderr\n"
    assert (f"parent {server.pid}" in done.stdout) == served  # the server's child ran it, or not
    raised = _through_shims(tmp_path, "python3 tools/probe.py raise", path if served else None)
    assert raised.returncode == 1
    assert "RuntimeError: the probe raised" in raised.stderr and raised.stderr.startswith("to stderr\nTraceback")
    pipeline = "set -o pipefail; python tools/probe.py 0 | grep -c argv"
    piped = _through_shims(tmp_path, pipeline, path if served else None)
    assert (piped.returncode, piped.stdout) == (0, "1\n")


def test_marl_through_the_fork_server_imports_the_page_copy_and_gives_its_status(
    forkserver_for_test: tuple[subprocess.Popen, Path], tmp_path: Path
) -> None:
    """``marl`` runs as ``python -m agents.cli``: the package the PYTHONPATH names (a page's scratch copy),
    argparse's status 2 for a bad subcommand, and a command's output."""
    _, path = forkserver_for_test
    copy = tmp_path / "lib"
    shutil.copytree(ROOT / "agents", copy / "agents", ignore=COPY_IGNORE)
    shutil.copytree(ROOT / "marl_envs", copy / "marl_envs", ignore=COPY_IGNORE)
    init = copy / "agents" / "__init__.py"
    init.write_text("import sys\nprint('the copy', file=sys.stderr)\n" + init.read_text())  # only the copy says so
    listed = _through_shims(tmp_path, "marl envs", path)
    assert listed.returncode == 0, listed.stderr
    assert "free_kick" in listed.stdout and "the copy" in listed.stderr
    bad = _through_shims(tmp_path, "marl no-such-command", path)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr
