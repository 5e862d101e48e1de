"""The code base stays ruff clean (lint and format), as the README promises."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path as FilePath

ROOT = FilePath(__file__).resolve().parent.parent


def ruff(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


def test_ruff_check_is_clean() -> None:
    r = ruff("check", ".")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]


def test_ruff_format_is_clean() -> None:
    r = ruff("format", "--check", ".")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]
