"""The documentation site builds strictly: a broken link, a missing page or a stale API name fails here."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_mkdocs_build_strict(tmp_path):
    for module in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            pytest.skip(f"{module} is not installed (the [docs] extra: pip install -e '.[docs]')")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # material's notice about its successor, not a problem
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    site = tmp_path / "site"
    assert (site / "index.html").exists()
    reference = (site / "api" / "envs" / "index.html").read_text()
    assert "ReachCircleEnv" in reference and "FreeKickEnv" in reference
    assert "RunConfig" in (site / "api" / "config" / "index.html").read_text()
    assert "Trainer" in (site / "api" / "trainer" / "index.html").read_text()


def test_every_page_is_in_the_nav():
    """mkdocs only warns about pages left out of the nav when told to; keep the nav complete."""
    yaml = pytest.importorskip("yaml")
    # mkdocs.yml has no custom YAML tags, so the safe loader reads it.
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]

    def pages(item):
        if isinstance(item, str):
            yield item
        elif isinstance(item, list):
            for entry in item:
                yield from pages(entry)
        elif isinstance(item, dict):
            for value in item.values():
                yield from pages(value)

    listed = set(pages(nav))
    on_disk = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")}
    assert on_disk == listed
