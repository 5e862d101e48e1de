"""The README's "Walking, checking, exporting" commands run as written (in a scratch
folder holding the repository's ``examples/``), each ending with status 0."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path as FilePath

ROOT = FilePath(__file__).resolve().parents[1]


def section_commands(title: str) -> list[str]:
    """The ``quadwalk ...`` lines of the first ``sh`` block after the heading ``title``."""
    text = (ROOT / "README.md").read_text()
    after = text.split(f"## {title}", 1)[1]
    block = re.search(r"```sh\n(.*?)```", after, re.S)
    assert block, title
    lines = [ln.split("  #")[0].strip() for ln in block[1].splitlines()]
    return [ln for ln in lines if ln.startswith("quadwalk ")]


def test_the_walking_commands_of_the_readme_run(tmp_path: FilePath) -> None:
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    commands = section_commands("Walking, checking, exporting")
    assert len(commands) >= 7 and any("--ease-arcs" in c for c in commands)
    for cmd in commands:
        args = shlex.split(cmd)
        r = subprocess.run(
            [sys.executable, "-m", "quadwalk.cli", *args[1:]],
            cwd=tmp_path, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert r.returncode == 0, (cmd, r.stderr[-500:])
    assert (tmp_path / "run.npz").exists() and (tmp_path / "walk.glb").exists()
