"""Small helpers shared by every stage: reading input files with clear errors,
and atomic output files."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from quadwalk.errors import InputError


def _umask() -> int:
    # Linux reports the umask without changing it; elsewhere set-and-restore.
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _publish(tmp: str, target: Path) -> None:
    # mkstemp makes files private (0600); give the output the permissions an
    # ordinary open() would have, then move it into place in one step.
    os.chmod(tmp, 0o666 & ~_umask())
    os.replace(tmp, target)


@contextlib.contextmanager
def atomic_write(file: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``file``; rename it into place on success.

    An exception inside the block removes the temporary file, so a failed or
    interrupted write never leaves a truncated output and never replaces an
    existing file with a partial one.
    """
    target = Path(file)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{target}: directory {parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=parent)
    except OSError as e:
        raise InputError(f"{target}: cannot write: {e.strerror}") from None
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
            yield f
        _publish(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(file: str | os.PathLike[str]) -> Iterator[Path]:
    """Like :func:`atomic_write`, but yields a temporary *path* for writers that
    open files themselves (matplotlib, ffmpeg). The suffix is kept so that
    writers choosing a format by extension still do.
    """
    target = Path(file)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{target}: directory {parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=parent)
    except OSError as e:
        raise InputError(f"{target}: cannot write: {e.strerror}") from None
    os.close(fd)
    try:
        yield Path(tmp)
        _publish(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def read_text(file: str | os.PathLike[str]) -> str:
    """A UTF-8 text file's contents; a missing or unreadable file is an InputError."""
    file = Path(file)
    try:
        return file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{file}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{file}: cannot read: {e}") from None


def parse_json(text: str) -> Any:
    """Decode JSON text; malformed input is an InputError with line and column."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"malformed JSON at line {e.lineno}, column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise InputError("malformed JSON: nested too deeply") from None
    except ValueError as e:  # an integer literal longer than Python converts
        raise InputError(f"malformed JSON: {e}") from None
