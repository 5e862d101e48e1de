"""Small helpers shared by every stage: reading input files with clear errors,
and atomic output files."""

from __future__ import annotations

import contextlib
import json
import os
import re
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
    try:
        os.replace(tmp, target)
    except IsADirectoryError:  # made a directory while we wrote
        check_output_file(target)
        raise


#: Temporary files of the atomic writers are named ``.NAME.quadwalk-PID-XXXX.part``
#: (:func:`atomic_write`) or ``.STEM.quadwalk-PID-XXXX.SUFFIX`` (:func:`atomic_path`):
#: the pid says whose they are, so that a later write to the same target can
#: remove those a killed process left behind.
TEMP_TAG = "quadwalk"


def check_output_file(file: str | os.PathLike[str], suffix: str | None = None) -> Path:
    """``file`` as a Path if it can be an output file: its directory exists and
    it is not itself a directory. Otherwise an InputError, e.g. ``out: is a
    directory, expected a file name ending .npz`` (``suffix`` names the ending
    wanted; default ``file``'s own)."""
    target = Path(file)
    if target.is_dir():
        ending = target.suffix if suffix is None else suffix
        wanted = f"a file name ending {ending}" if ending else "a file name"
        raise InputError(f"{target}: is a directory, expected {wanted}")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{target}: directory {parent} does not exist")
    return target


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` may still be writing (this process counts as alive).

    A zombie counts as gone: a killed writer may stay one for a while (PID 1 of a
    container need not reap it), and it writes nothing more. Off POSIX there is no
    harmless probe, so every process counts as alive (nothing is cleaned up).
    """
    if os.name != "posix":
        return True
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # e.g. another user's live process
    with contextlib.suppress(OSError, IndexError):
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat.rpartition(")")[2].split()[0] != "Z"
    return True


def clear_stale_temporaries(target: str | os.PathLike[str]) -> list[Path]:
    """Remove the atomic writers' temporary files for ``target`` whose process is
    gone (killed before it could clean up); returns the files removed."""
    target = Path(target)
    parent = target.parent if str(target.parent) else Path(".")
    names = (
        re.compile(rf"\.{re.escape(target.name)}\.{TEMP_TAG}-(\d+)-[^.]+\.part"),
        re.compile(
            rf"\.{re.escape(target.stem)}\.{TEMP_TAG}-(\d+)-[^.]+{re.escape(target.suffix)}"
        ),
    )
    removed = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for entry in entries:
        m = next((m for p in names if (m := p.fullmatch(entry.name))), None)
        if m is None or pid_alive(int(m.group(1))):
            continue
        with contextlib.suppress(OSError):
            os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


def _temporary(target: Path, stem: str, suffix: str) -> tuple[int, str]:
    parent = target.parent if str(target.parent) else Path(".")
    clear_stale_temporaries(target)
    try:
        return tempfile.mkstemp(
            prefix=f".{stem}.{TEMP_TAG}-{os.getpid()}-", suffix=suffix, dir=parent
        )
    except OSError as e:
        raise InputError(f"{target}: cannot write: {e.strerror}") from None


@contextlib.contextmanager
def atomic_write(file: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``file``; rename it into place on success.

    An exception inside the block removes the temporary file, so a failed or
    interrupted write never leaves a truncated output and never replaces an
    existing file with a partial one. A directory ``file``, or a missing
    directory for it, is an InputError before anything is written; stale
    temporary files of ``file`` (see :data:`TEMP_TAG`) are removed.
    """
    target = check_output_file(file)
    fd, tmp = _temporary(target, target.name, ".part")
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
    target = check_output_file(file)
    fd, tmp = _temporary(target, target.stem, target.suffix)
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
