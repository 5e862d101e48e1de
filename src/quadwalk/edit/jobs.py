"""The editor's MP4 render jobs: a bounded queue, a disk budget, videos that expire.

One worker thread renders one job at a time into the server's own folder.
What a flood of requests could exhaust is bounded:

* **memory** – a queued job holds its walk (the editor's walks are at most
  five minutes, a few MB) and no frames; the queue bounds how many;
* **the queue** – at most ``max_queued`` jobs wait behind the running one;
  past that :meth:`RenderJobs.submit` raises :class:`BusyError` with a
  ``retry_after`` estimated from the render rate seen so far (HTTP 429);
* **disk** – the folder's files (finished videos and the one being written)
  stay under ``max_disk`` bytes: the oldest finished videos are deleted to
  make room, and a render that would still exceed the budget is stopped and
  fails saying so;
* **time** – a finished video is deleted once downloaded, or
  ``keep_seconds`` after it was done (a janitor thread sweeps), and its job
  reads ``expired``.

:meth:`RenderJobs.close` stops everything: queued jobs are dropped, the
running render ends at its next frame.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
import uuid
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from quadwalk.edit.errors import BusyError, GoneError
from quadwalk.edit.limits import (
    MAX_JOBS,
    MAX_QUEUED_RENDERS,
    MAX_RENDER_DISK,
    RENDER_KEEP_SECONDS,
    WALK_FPS,
)
from quadwalk.edit.requests import RenderSpec, make_walk

log = logging.getLogger("quadwalk.edit")
#: Seconds per frame assumed before any render has been timed (640x360 on 2 cores: ~0.05).
FIRST_GUESS_SECONDS_PER_FRAME = 0.1
#: How often the running render checks the folder's size, frames.
DISK_CHECK_EVERY = 10


class RenderCancelledError(Exception):
    """A render stopped on purpose (the server stops, or the disk budget is spent)."""


@dataclass
class RenderJob:
    """One render: its state as the API reports it, and its file in the server's folder."""

    id: str
    spec: RenderSpec | None
    total: int
    file: FilePath
    state: str = "queued"  # queued | running | done | failed | expired
    done: int = 0
    error: str | None = None
    finished_at: float | None = None  # time.monotonic() when done or failed
    anim: Any = field(default=None, repr=False)  # the walk, until it is rendered

    def info(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "state": self.state,
            "done": self.done,
            "total": self.total,
            "error": self.error,
            "url": f"/api/render/{self.id}/video" if self.state == "done" else None,
            "status_url": f"/api/render/{self.id}",
            "frames": self.total,
        }


@dataclass
class _Rate:
    """Seconds per frame of the renders seen so far, for Retry-After."""

    seconds: float = 0.0
    frames: int = 0

    def per_frame(self) -> float:
        return self.seconds / self.frames if self.frames else FIRST_GUESS_SECONDS_PER_FRAME


@dataclass
class RenderJobs:
    """MP4 renders, one at a time on a worker thread, into ``folder`` (see the module doc)."""

    folder: FilePath
    max_queued: int = MAX_QUEUED_RENDERS
    max_disk: int = MAX_RENDER_DISK
    keep_seconds: float = RENDER_KEEP_SECONDS
    max_jobs: int = MAX_JOBS
    jobs: OrderedDict[str, RenderJob] = field(default_factory=OrderedDict)
    closing: threading.Event = field(default_factory=threading.Event)

    def __post_init__(self) -> None:
        self.lock = threading.Lock()
        self.wake = threading.Condition(self.lock)
        self.queue: deque[RenderJob] = deque()
        self.rate = _Rate()
        self.worker = threading.Thread(target=self._work, name="quadwalk-render", daemon=True)
        self.janitor = threading.Thread(target=self._sweep, name="quadwalk-janitor", daemon=True)
        self.worker.start()
        self.janitor.start()

    # ---------------------------------------------------------------- the API's side

    def submit(self, spec: RenderSpec) -> RenderJob:
        """Queue a render; BusyError (429) when ``max_queued`` jobs already wait.

        The walk is computed here (a few hundred ms at most: the editor's walks
        are short), so that the job knows its exact frame count; the room in
        the queue is checked before and after, so a refusal costs nothing.
        """
        from quadwalk.render.video import frame_indices

        with self.lock:
            self._check_room()
        anim = make_walk(spec.walk)
        job_id = uuid.uuid4().hex
        total = len(frame_indices(anim, WALK_FPS))
        job = RenderJob(job_id, spec, total, self.folder / f"{job_id}.mp4", anim=anim)
        with self.lock:
            self._check_room()
            self.jobs[job_id] = job
            self.queue.append(job)
            self._forget_old()
            self.wake.notify_all()
        return job

    def _check_room(self) -> None:
        if self.closing.is_set():
            raise BusyError("the server is stopping", 5)
        if len(self.queue) >= self.max_queued:
            raise BusyError(
                f"{len(self.queue)} renders are already waiting (at most {self.max_queued}):"
                " try again when one is done",
                self._seconds_until_room(),
            )

    def get(self, job_id: str) -> RenderJob:
        with self.lock:
            job = self.jobs.get(job_id)
        if job is None:
            raise LookupError(f"no render job {job_id!r} (finished jobs are kept {self.max_jobs})")
        return job

    def video(self, job_id: str) -> FilePath:
        """The finished video's file; GoneError once it was fetched or expired."""
        job = self.get(job_id)
        if job.state == "expired":
            raise GoneError(
                f"render {job_id}: the video was deleted ({job.error}); render it again"
            )
        return job.file

    def fetched(self, job_id: str) -> None:
        """The video was downloaded: delete it (the page fetches it once)."""
        with self.lock:
            job = self.jobs.get(job_id)
            if job is not None and job.state == "done":
                self._expire(job, "downloaded")

    def disk_used(self) -> int:
        """Bytes in the server's folder now (finished videos and any being written)."""
        total = 0
        with contextlib.suppress(FileNotFoundError), os.scandir(self.folder) as it:
            for entry in it:
                with contextlib.suppress(OSError):
                    total += entry.stat(follow_symlinks=False).st_size
        return total

    def close(self, timeout: float = 2.0) -> None:
        """Stop: queued renders are dropped, the running one ends at its next frame."""
        with self.lock:
            self.closing.set()
            for job in self.queue:
                job.state, job.error = "failed", "cancelled: the server stopped"
            self.queue.clear()
            self.wake.notify_all()
        self.worker.join(timeout)
        self.janitor.join(timeout)

    # ---------------------------------------------------------------- bookkeeping (locked)

    def _seconds_until_room(self) -> float:
        per_frame = self.rate.per_frame()
        running = next((j for j in self.jobs.values() if j.state == "running"), None)
        left = (running.total - running.done) if running else 0
        first = self.queue[0].total if self.queue else 0
        return (left + first) * per_frame  # one wait frees one place in the queue

    def _expire(self, job: RenderJob, why: str) -> None:
        job.file.unlink(missing_ok=True)
        job.state, job.error = "expired", why

    def _forget_old(self) -> None:
        finished = [j for j in self.jobs.values() if j.state in ("done", "failed", "expired")]
        while len(self.jobs) > self.max_jobs and finished:
            old = finished.pop(0)
            old.file.unlink(missing_ok=True)
            del self.jobs[old.id]

    def _make_room(self, keep: RenderJob) -> bool:
        """Delete finished videos, oldest first, until the folder fits; False if it cannot."""
        for job in list(self.jobs.values()):
            if self.disk_used() <= self.max_disk:
                return True
            if job is not keep and job.state == "done":
                self._expire(job, "deleted to keep the server's disk budget")
        return self.disk_used() <= self.max_disk

    # ---------------------------------------------------------------- threads

    def _work(self) -> None:
        while True:
            with self.lock:
                while not self.queue and not self.closing.is_set():
                    self.wake.wait()
                if self.closing.is_set():
                    return
                job = self.queue.popleft()
                job.state = "running"
            self._run(job)

    def _run(self, job: RenderJob) -> None:
        from quadwalk.render.video import render_video

        spec = job.spec
        assert spec is not None

        def on_frame(done: int, total: int) -> None:
            job.done, job.total = done, total
            if self.closing.is_set():  # the server stops: don't keep it waiting for minutes
                raise RenderCancelledError("cancelled: the server stopped")
            if done % DISK_CHECK_EVERY == 0:
                with self.lock:
                    fits = self._make_room(job)
                if not fits:
                    raise RenderCancelledError(
                        f"the video would exceed the server's disk budget of "
                        f"{self.max_disk / 1024**2:.0f} MB (a smaller size or a shorter walk)"
                    )

        t0 = time.monotonic()
        anim, job.anim = job.anim, None
        try:
            render_video(
                anim, job.file, size=spec.size, camera=spec.camera, fps=WALK_FPS,
                progress=False, on_frame=on_frame,
            )  # fmt: skip
            state, error = "done", None
        except RenderCancelledError as e:
            state, error = "failed", str(e)
        except Exception as e:  # a failed render is the job's state, not a crash
            log.exception("render %s failed", job.id)
            state, error = "failed", f"{type(e).__name__}: {e}".splitlines()[0]
        with self.lock:
            self.rate.seconds += time.monotonic() - t0
            self.rate.frames += max(job.done, 1)
            job.spec = None  # the request is no longer needed: keep the job small
            job.state, job.error, job.finished_at = state, error, time.monotonic()
            if state != "done":
                job.file.unlink(missing_ok=True)
            self._forget_old()

    def _sweep(self) -> None:
        period = max(0.05, min(5.0, self.keep_seconds / 4))
        while not self.closing.wait(period):
            now = time.monotonic()
            with self.lock:
                for job in self.jobs.values():
                    done_at = job.finished_at
                    if job.state == "done" and done_at and now - done_at > self.keep_seconds:
                        self._expire(job, f"kept {self.keep_seconds:.0f} s and not downloaded")


__all__ = ["RenderCancelledError", "RenderJob", "RenderJobs"]
