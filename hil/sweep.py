"""Batches of runs on a local process pool or a Dask cluster, in plan order whatever the backend.

Runs are independent and seeded, so the records (apart from ``timing`` and file
paths) are the same on one process, several, or any Dask cluster.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import re
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hil.errors import HilError
from hil.limits import MAX_OFFSETS
from hil.runner import RunPlan

SCHEDULER_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class Job:
    """One run and where its outputs go: a recording path, or a store folder (``rerun``: with ``.rrd``)."""

    plan: RunPlan
    recording: Path | None = None
    store: Path | None = None
    rerun: bool = True


def run_job(job: Job) -> dict:
    """Run, judge and write one job; its result record."""
    from hil.api import run_plan
    from hil.store import save

    report = run_plan(job.plan, job.recording)
    if job.store is not None:
        save(report, job.store, job.rerun)
    return report.record


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a batch: ``records`` holds the runs that finished, in plan order."""

    def __init__(self, records: list[dict]) -> None:
        super().__init__(f"{len(records)} runs finished")
        self.records = records


def run_jobs(jobs: list[Job], workers: int | None = None, scheduler: str | None = None,
             on_done: Callable[[dict], None] | None = None) -> list[dict]:
    """Records of ``jobs`` in order: on a Dask ``scheduler`` address, else on up to ``workers`` processes.

    ``on_done(record)`` is called as each run finishes (in completion order), e.g. a progress bar.
    Ctrl-C stops the batch at once (the workers are ended) and raises :class:`SweepInterrupted`.
    """
    on_done = on_done or (lambda record: None)
    if scheduler:
        return _on_dask(jobs, scheduler, on_done)
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    records: list[dict | None] = [None] * len(jobs)
    if workers <= 1 or len(jobs) <= 1:
        try:
            for i, job in enumerate(jobs):
                records[i] = record = run_job(job)
                on_done(record)
        except KeyboardInterrupt:
            raise SweepInterrupted([r for r in records if r is not None]) from None
        return _all(records)
    pool = multiprocessing.Pool(workers, initializer=_ignore_sigint)  # Ctrl-C is the parent's to handle
    try:
        for i, record in pool.imap_unordered(_indexed_job, enumerate(jobs)):
            records[i] = record
            on_done(record)
    except BaseException as err:
        pool.terminate()  # the runs in flight are abandoned, the queued ones never start
        pool.join()
        if isinstance(err, KeyboardInterrupt):
            raise SweepInterrupted([r for r in records if r is not None]) from None
        raise
    pool.close()
    pool.join()
    return _all(records)


def _all(records: list[dict | None]) -> list[dict]:
    """The records of a finished sweep: every slot is filled."""
    return [r for r in records if r is not None]


def _ignore_sigint() -> None:
    """In a pool worker: Ctrl-C is the parent's to handle, and SIGTERM (``Pool.terminate``) ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _indexed_job(item: tuple[int, Job]) -> tuple[int, dict]:
    return item[0], run_job(item[1])


def add_pool_options(parser) -> None:
    """``--workers K | --scheduler ADDRESS``, as every batch command (sweep, budget, tune) takes them."""
    parser.add_argument("--workers", type=int, metavar="K", help="local processes (default: all cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://host:8786")


def check_pool_options(workers: int | None, scheduler: str | None) -> None:
    """One-line errors for ``--workers`` / ``--scheduler`` before any run (reaching it is :func:`connect`'s)."""
    if workers is not None and workers < 1:
        raise HilError(f"--workers: {workers} is not a count ≥ 1")
    if scheduler is not None and workers is not None:
        raise HilError("--workers and --scheduler: give one (the cluster decides its own workers)")


SCHEDULER_ADDRESS = re.compile(r"((tcp|tls)://)?[^\s:/]+:\d{1,5}")  # a Dask scheduler: [tcp://]HOST:PORT


def connect(scheduler: str):
    """A Dask client of the scheduler at ``scheduler``; one-line ``HilError`` when it cannot be reached."""
    if not SCHEDULER_ADDRESS.fullmatch(scheduler):
        raise HilError(f"--scheduler: '{scheduler}' is not a scheduler address (tcp://HOST:PORT or tls://HOST:PORT)")
    from hil.extras import require

    Client = require("distributed", "dask", "--scheduler").Client
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise HilError(f"--scheduler: cannot reach '{scheduler}' within {SCHEDULER_TIMEOUT_S:g} s: {reason}") from None


def _on_dask(jobs: list[Job], scheduler: str, on_done) -> list[dict]:
    from distributed import as_completed as dask_completed

    client = connect(scheduler)
    try:
        futures = client.map(run_job, jobs, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        records: list[dict | None] = [None] * len(jobs)
        try:
            for future in dask_completed(futures, loop=client.loop):
                records[index[future.key]] = record = future.result()
                on_done(record)
        except KeyboardInterrupt:
            client.cancel(futures)
            raise SweepInterrupted([r for r in records if r is not None]) from None
        return _all(records)
    finally:
        client.close()


def parse_offsets(text: str) -> list[float]:
    """``50,75,100`` or ``50:200:25`` (start:stop:step, stop included) → offsets in mm."""
    def number(part: str) -> float:
        try:
            return float(part)
        except ValueError:
            raise HilError(f"--offsets: '{part.strip()}' is not a number of mm in '{text}'") from None

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise HilError(f"--offsets: '{text}' is not START:STOP:STEP")
        start, stop, step = (number(p) for p in parts)
        if not (math.isfinite(start) and math.isfinite(stop) and step > 0 and stop >= start):
            raise HilError(f"--offsets: '{text}' needs finite START ≤ STOP and STEP > 0")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > MAX_OFFSETS:
            raise HilError(f"--offsets: '{text}' gives {count:.3g} offsets; the limit is {MAX_OFFSETS}")
        return [start + i * step for i in range(count) if start + i * step <= stop + 1e-9]
    offsets = [number(p) for p in text.split(",") if p.strip()]
    if not offsets:
        raise HilError("--offsets: no offsets given")
    if len(offsets) > MAX_OFFSETS:
        raise HilError(f"--offsets: {len(offsets)} offsets given; the limit is {MAX_OFFSETS}")
    return offsets
