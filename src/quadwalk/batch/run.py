"""Running a data set: shards of items, made by workers, resumable, and the manifest.

Layout of an output directory ``DIR``::

    DIR/spec.json                     the spec with every default filled in
    DIR/shard-00000/item-000000.npz   each item's animation (the .npz of
    DIR/shard-00000/item-000001.npz   quadwalk.animation), byte-identical for
    ...                               the same spec whatever made it
    DIR/shard-00000/shard.json        the shard's item records, written last
    DIR/manifest.json                 every item: file, sha256, parameters,
                                      ``quadwalk check`` metrics (written last)

A shard is a fixed group of ``shard_size`` consecutive items. Its worker
writes it into a hidden directory ``DIR/.shard-00000.HOST-PID.tmp`` and
renames that to ``shard-00000`` once every file, and ``shard.json`` last, is
there: a shard directory is complete or absent. A run started again on the
same ``DIR`` checks each shard directory against its ``shard.json`` (sizes and
SHA-256), keeps the complete ones, removes what killed workers left behind
and makes only the rest.

Engines: ``local`` runs shards in-process (``workers=1``) or on a
``concurrent.futures.ProcessPoolExecutor`` of fork-server processes (standard
library only); ``ray`` submits every shard as one Ray task at once and gathers
the results once (a local Ray, or a cluster by ``address``: then ``DIR`` must be
a file system every node shares). Workers write their shards themselves; the
driver only reads the records and writes the manifest.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import socket
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import IO, Any

from quadwalk.batch.spec import BatchSpec, parse_spec
from quadwalk.errors import InputError
from quadwalk.util import atomic_write, pid_alive

#: Every zip entry of an item's .npz carries this time, so its bytes are the same every run.
ZIP_TIME = (2020, 1, 1, 0, 0, 0)
MANIFEST_FORMAT = "quadwalk-batch/1"
ENGINES = ("local", "ray")


def shard_name(k: int) -> str:
    return f"shard-{k:05d}"


def item_name(i: int) -> str:
    return f"item-{i:06d}"


def sha256(file: FilePath) -> str:
    h = hashlib.sha256()
    with open(file, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _finite(x: Any) -> Any:
    """JSON without NaN/Infinity (not JSON): non-finite numbers become null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    return x


def _temp_dir(out: FilePath, k: int) -> FilePath:
    return out / f".{shard_name(k)}.{socket.gethostname()}-{os.getpid()}.tmp"


def make_shard(
    spec_doc: dict[str, Any],
    out_dir: str,
    k: int,
    on_item: Callable[[], None] | None = None,
) -> list[dict[str, Any]]:
    """Make shard ``k`` of the data set in ``out_dir``; returns its item records.

    Runs in a worker: everything it needs is in its arguments (the spec as a
    plain dict), and it writes the shard itself, atomically (see the module
    docstring). A shard already complete is left alone and its records returned.
    ``on_item()`` is called after each item (in-process progress).
    """
    from quadwalk.animation import save_animation
    from quadwalk.batch.items import walk_item
    from quadwalk.metrics import check

    spec = parse_spec(spec_doc)
    out = FilePath(out_dir)
    final = out / shard_name(k)
    done = read_shard(final, spec, k)
    if done is not None:
        return done
    tmp = _temp_dir(out, k)
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        records = []
        for i in spec.shard_items(k):
            plan, anim = walk_item(spec, i)
            file = tmp / f"{item_name(i)}.npz"
            save_animation(anim, file, date_time=ZIP_TIME)
            report = check(anim)
            rec: dict[str, Any] = {
                "index": i,
                "file": f"{shard_name(k)}/{file.name}",
                "sha256": sha256(file),
                "bytes": file.stat().st_size,
                "frames": int(anim.n_frames),
                "duration": float(anim.time[-1]),
                "gaits": list(anim.gait_names),
                "name": plan.graph.get("name", ""),
                "attempt": plan.attempt,
                "params": plan.params,
                "ok": bool(report.ok),
                "metrics": report.to_dict()["metrics"],
            }
            if spec["render"] is not None:
                from quadwalk.batch.pixels import render_item

                files = render_item(anim, tmp / item_name(i), spec["render"])
                rec["render"] = {
                    "dir": f"{shard_name(k)}/{item_name(i)}",
                    "files": [f"{shard_name(k)}/{item_name(i)}/{f}" for f in files],
                }
            records.append(_finite(rec))
            if on_item is not None:
                on_item()
        doc = {"format": MANIFEST_FORMAT, "shard": k, "items": records}
        (tmp / "shard.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
        try:
            os.rename(tmp, final)
        except OSError:
            # Made meanwhile by another run on the same directory: keep theirs.
            if read_shard(final, spec, k) is None:
                raise
            shutil.rmtree(tmp, ignore_errors=True)
        return records
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def read_shard(final: FilePath, spec: BatchSpec, k: int) -> list[dict[str, Any]] | None:
    """The records of a complete shard directory, or None when it is absent or not
    complete (no ``shard.json``, other items, a file of another size or checksum)."""
    try:
        doc = json.loads((final / "shard.json").read_text())
        records = doc["items"]
        if [r["index"] for r in records] != list(spec.shard_items(k)):
            return None
        for r in records:
            f = final.parent / r["file"]
            if f.stat().st_size != r["bytes"] or sha256(f) != r["sha256"]:
                return None
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return records


#: Seconds between looks at the shards under way, for the progress bar.
POLL = 0.5


def items_under_way(out: FilePath) -> int:
    """Items already written into shard temporaries (each item file appears whole, by
    rename): the progress of shards not yet complete, whoever makes them."""
    return sum(len(list(t.glob("item-*.npz"))) for t in out.glob(".shard-*.tmp"))


def clear_stale(out: FilePath) -> list[FilePath]:
    """Remove shard temporaries of this host whose process is gone (killed workers)."""
    host = socket.gethostname()
    removed = []
    for p in out.glob(".shard-*.tmp"):
        who = p.name.split(".")[2] if p.name.count(".") >= 3 else ""
        h, _, pid = who.rpartition("-")
        if h != host or not pid.isdigit() or pid_alive(int(pid)):
            continue
        shutil.rmtree(p, ignore_errors=True)
        removed.append(p)
    return removed


class Progress:
    """Items done of a total, with items/s and a time estimate.

    On a terminal: one line redrawn in place. Elsewhere (a log, CI): a line
    every ``interval`` seconds and one at the end.
    """

    def __init__(
        self, total: int, done: int = 0, stream: IO[str] | None = None, interval: float = 5.0
    ) -> None:
        self.total, self.done, self.start_done = total, done, done
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval
        self.t0 = time.perf_counter()
        self._last = -math.inf

    def line(self, now: float | None = None) -> str:
        dt = (time.perf_counter() if now is None else now) - self.t0
        made = self.done - self.start_done
        rate = made / dt if dt > 0 else 0.0
        left = self.total - self.done
        eta = f"{_clock(left / rate)}" if rate > 0 else "?"
        frac = self.done / max(self.total, 1)
        bar = "#" * int(24 * frac)
        return (
            f"batch [{bar:<24}] {self.done}/{self.total} items {rate:.2f} items/s "
            f"ETA {eta} (elapsed {_clock(dt)})"
        )

    def update(self, n: int) -> None:
        """``n`` more items done."""
        self.show(self.done + n)

    def show(self, done: int) -> None:
        """``done`` items done in all (the count never goes back)."""
        self.done = max(self.done, min(int(done), self.total))
        now = time.perf_counter()
        if self.tty:
            if now - self._last >= 0.1 or self.done >= self.total:
                self.stream.write("\r" + self.line(now))
                self.stream.flush()
                self._last = now
        elif now - self._last >= self.interval or self.done >= self.total:
            self.stream.write(self.line(now) + "\n")
            self.stream.flush()
            self._last = now

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


@dataclass(frozen=True)
class BatchResult:
    """What a run did: shards made now and found complete, items, wall seconds."""

    out: FilePath
    items: int
    shards_made: int
    shards_kept: int
    seconds: float
    manifest: FilePath
    ok: int


def prepare(spec: BatchSpec, out: FilePath) -> None:
    """Make ``out`` (its parent must exist) and record the spec there; a directory
    holding another spec's data set is refused."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: is a file, expected a directory for the data set")
    if not out.parent.is_dir():
        raise InputError(f"{out}: directory {out.parent} does not exist")
    out.mkdir(exist_ok=True)
    recorded = out / "spec.json"
    text = spec.to_json()
    if recorded.exists():
        try:
            same = json.loads(recorded.read_text()) == spec.doc
        except (OSError, ValueError):
            same = False
        if not same:
            raise InputError(
                f"{out}: holds a data set of another spec ({recorded}); "
                "use a new directory, or the same spec to finish it"
            )
        return
    with atomic_write(recorded, "w") as f:
        f.write(text)


def run_batch(
    spec: BatchSpec,
    out: str | os.PathLike[str],
    *,
    workers: int = 1,
    engine: str = "local",
    address: str | None = None,
    progress: bool = True,
    stream: IO[str] | None = None,
) -> BatchResult:
    """Make (or finish) the data set of ``spec`` in directory ``out``.

    Parameters
    ----------
    spec : BatchSpec
    out : path
        The data set's directory (made if absent; its parent must exist).
    workers : int
        Processes (``local``) or CPUs of a local Ray (``ray``); ``local`` with 1
        makes the shards in this process.
    engine : ``"local"`` or ``"ray"``
    address : str or None
        ``ray`` only: an existing cluster (``ray.init(address=...)``); default
        a local Ray of ``workers`` CPUs (or the one already running here).
    progress : bool
        Report progress on ``stream`` (default stderr).
    """
    if engine not in ENGINES:
        raise InputError(f"--engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 1024:
        raise InputError(f"--workers must be an integer 1..1024, got {workers!r}")
    if address is not None and engine != "ray":
        raise InputError("--address applies to --engine ray only")
    t0 = time.perf_counter()
    out = FilePath(out)
    prepare(spec, out)
    clear_stale(out)
    kept, todo = [], []
    for k in range(spec.n_shards):
        final = out / shard_name(k)
        if read_shard(final, spec, k) is not None:
            kept.append(k)
        else:
            if final.exists():  # not complete: not ours to trust
                shutil.rmtree(final)
            todo.append(k)
    done_items = sum(len(spec.shard_items(k)) for k in kept)
    bar = Progress(spec.count, done_items, stream) if progress else None
    if bar is not None and kept:
        (bar.stream).write(f"batch: {len(kept)} of {spec.n_shards} shards already complete\n")

    finished = [done_items]

    def tick(k: int | None) -> None:
        """Shard ``k`` finished (None: none); count the items of shards under way too."""
        if k is not None:
            finished[0] += len(spec.shard_items(k))
        if bar is not None:
            bar.show(finished[0] + items_under_way(out))

    try:
        if todo:
            if engine == "ray":
                _run_ray(spec, out, todo, workers, address, tick)
            elif workers == 1:
                for k in todo:
                    make_shard(spec.doc, str(out), k, on_item=lambda: tick(None))
            else:
                _run_pool(spec, out, todo, workers, tick)
    finally:
        if bar is not None:
            bar.close()
    records = []
    for k in range(spec.n_shards):
        r = read_shard(out / shard_name(k), spec, k)
        if r is None:
            raise InputError(f"{out / shard_name(k)}: shard missing or incomplete after the run")
        records.extend(r)
    manifest = {
        "format": MANIFEST_FORMAT,
        "count": spec.count,
        "seed": spec.seed,
        "shards": spec.n_shards,
        "spec": spec.doc,
        "items": records,
    }
    target = out / "manifest.json"
    with atomic_write(target, "w") as f:
        f.write(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return BatchResult(
        out=out,
        items=len(records),
        shards_made=len(todo),
        shards_kept=len(kept),
        seconds=time.perf_counter() - t0,
        manifest=target,
        ok=sum(bool(r["ok"]) for r in records),
    )


def _run_pool(
    spec: BatchSpec,
    out: FilePath,
    todo: Sequence[int],
    workers: int,
    tick: Callable[[int | None], None],
) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # Not forked from this process: workers start clean (no inherited threads or GL
    # state) and import the same quadwalk (sys.path travels with them). A fork server
    # that has imported the motion code once forks each worker ready to go; where
    # there is none (Windows, macOS) each worker is spawned and imports it itself.
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["quadwalk.batch.run", "quadwalk.animate", "quadwalk.metrics"])
    else:
        ctx = mp.get_context("spawn")
    ex = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx)
    try:
        futures = {ex.submit(make_shard, spec.doc, str(out), k): k for k in todo}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=POLL, return_when=FIRST_COMPLETED)
            for f in finished:
                f.result()  # a worker's error stops the run, naming the item
                tick(futures[f])
            tick(None)
    except BaseException:
        # Interrupted or failed: stop the workers now (their shards stay unmade,
        # their temporaries are removed below), not after the queue drains.
        procs = list(getattr(ex, "_processes", {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(5)
        clear_stale(out)
        raise
    ex.shutdown(wait=True)


def ray_runtime_env() -> dict[str, Any]:
    """A local Ray's workers import this quadwalk: its source directory goes first on
    their PYTHONPATH (a cluster's nodes need quadwalk installed)."""
    import quadwalk

    src = str(FilePath(quadwalk.__file__).resolve().parents[1])
    rest = os.environ.get("PYTHONPATH", "")
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(p for p in (src, rest) if p)}}


def _run_ray(
    spec: BatchSpec,
    out: FilePath,
    todo: Sequence[int],
    workers: int,
    address: str | None,
    tick: Callable[[int | None], None],
) -> None:
    try:
        import ray
    except ImportError:
        raise InputError("--engine ray needs Ray: pip install 'quadwalk[ray]'") from None
    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = {"log_to_driver": False, "logging_level": "WARNING"}
        if address:
            ray.init(address=address, **kw)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, runtime_env=ray_runtime_env(), **kw)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(make_shard)
        # Every shard submitted at once; Ray schedules them on the free CPUs.
        refs = [task.remote(spec.doc, str(out), k) for k in todo]
        shard_of = {r.hex(): k for r, k in zip(refs, todo, strict=True)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=POLL)
            for r in ready:
                tick(shard_of[r.hex()])
            tick(None)
        try:
            ray.get(refs)  # gathered once: raises the first task's error
        except ray.exceptions.RayTaskError as e:
            cause = e.cause if isinstance(getattr(e, "cause", None), Exception) else None
            if isinstance(cause, InputError):
                raise InputError(str(cause)) from None
            raise
    finally:
        if started:
            ray.shutdown()
