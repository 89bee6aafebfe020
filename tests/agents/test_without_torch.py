"""torch is an optional extra: the envs, GraWoLF and the whole CLI must work without it."""

import subprocess
import sys

SCRIPT = """
import sys
sys.modules["torch"] = None  # any `import torch` now fails, as on a machine without it
from agents.cli import main
code = main(["train", "--set", "train.episodes=5", "--set", "eval.every=0", "--no-plot", "--out", sys.argv[1]])
assert code == 0, code
assert main(["envs"]) == 0
"""


def test_cli_and_grawolf_training_need_no_torch(tmp_path):
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(tmp_path / "run")], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert (tmp_path / "run" / "metrics.jsonl").exists()
