"""Where lines run: in this process, in worker processes, or on a Dask distributed cluster.

Each executor takes the jobs and yields their :class:`~.line.Outcome` as they finish. Worker
processes live for the whole batch, so each loads the acoustic model once. On a cluster the
workers need only this package installed and the recordings, transcripts and templates under the
same paths (shared storage); the outputs come back to this process, which writes them.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from ..errors import FDLInputError
from .line import Job, Outcome, render_line

#: Seconds to wait for the Dask scheduler to answer.
CONNECT_TIMEOUT = 15


def _lost(job: Job, exc: BaseException) -> Outcome:
    return Outcome(job.name, job.key, note=f"the worker running it failed: {type(exc).__name__}: {exc}")


def in_process(jobs: Iterable[Job]) -> Iterator[Outcome]:
    for job in jobs:
        yield render_line(job)


def in_processes(jobs: list[Job], n: int) -> Iterator[Outcome]:
    """``n`` worker processes (started fresh, not forked: the parent may hold threads)."""
    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = {pool.submit(render_line, job): job for job in jobs}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - a dead worker fails its line, not the batch
                yield _lost(futures[future], exc)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def on_cluster(jobs: list[Job], address: str) -> Iterator[Outcome]:
    """The Dask distributed scheduler at ``address`` (``tcp://HOST:PORT``) runs the jobs."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise FDLInputError("--scheduler needs dask.distributed: pip install 'dask[distributed]'") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise FDLInputError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        futures = client.map(render_line, jobs, pure=False, key=[f"fdl-line-{job.name}-{job.key[:16]}"
                                                                 for job in jobs])
        by_key = {future.key: job for future, job in zip(futures, jobs, strict=True)}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - a lost task fails its line, not the batch
                yield _lost(by_key[future.key], exc)
    finally:
        client.close()
