"""One home for running many records: process pool, Dask, worker count and the progress bar.

Used by ``spall generate`` (simulation) and ``spall benchmark`` (diagnosis), and reusable by any
batch of independent records.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator

from spall_core.errors import ParameterError

__all__ = ["ProgressBar", "default_workers", "run_dask", "run_pool"]


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group; the parent alone decides how to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _mp_context(preload: tuple[str, ...]):
    # forkserver: workers fork from a clean server that has imported the heavy modules once (fast
    # start, compiled integrator loaded from numba's cache) and never from a parent that may hold
    # threads (a Dask client, a GUI).
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    return ctx


def run_pool(
    fn: Callable, tasks: list, *, workers: int, preload: tuple[str, ...] = ("simulator", "spall.dataset")
) -> Iterator[list]:
    """Run ``fn`` over ``tasks`` in a process pool, yielding batches of results as they finish.

    At most ``2·workers`` tasks are in flight, so an interrupt stops quickly and loses little.
    On any exception (including KeyboardInterrupt) queued tasks are cancelled and running ones
    are allowed to finish before the pool shuts down.
    """
    ex = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=_mp_context(preload), initializer=_worker_init
    )
    it = iter(tasks)
    inflight: set = set()
    try:
        while True:
            while len(inflight) < 2 * workers:
                task = next(it, None)
                if task is None:
                    break
                inflight.add(ex.submit(fn, task))
            if not inflight:
                break
            finished, inflight = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
            yield [f.result() for f in finished]
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def run_dask(fn: Callable, tasks: list, *, address: str) -> Iterator[list]:
    """Run ``fn`` over ``tasks`` on the dask.distributed scheduler at ``address``.

    The workers write the files themselves, so the output folder must be on a file system they
    see at the same path (a shared disk, or a local cluster).
    """
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError(
            "--dask needs dask.distributed, an optional extra: pip install 'spall[dask]'"
        ) from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(f"--dask {address}: cannot connect to a Dask scheduler ({exc})") from None
    futures = []
    try:
        futures = client.map(fn, tasks, pure=False)
        for batch in as_completed(futures, with_results=True).batches():
            yield [res for _fut, res in batch]
    finally:
        if futures:
            client.cancel(futures)
        client.close()


class ProgressBar:
    """Records done / total, rate and ETA on stderr (redrawn in place on a terminal, else a line per 10 %)."""

    def __init__(self, stream=None, *, label: str = "records"):
        self.stream = stream or sys.stderr
        self.label = label
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = None
        self.start_done = 0
        self.last_draw = 0.0
        self.last_decile = -1

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if self.t0 is None:
            self.t0, self.start_done = now, done
        elapsed = now - self.t0
        new = done - self.start_done
        rate = new / elapsed if elapsed > 0 and new > 0 else math.nan
        eta = (total - done) / rate if rate == rate and rate > 0 else math.nan
        frac = done / total if total else 1.0
        eta_txt = "--" if eta != eta else _hms(eta)
        rate_txt = "--" if rate != rate else f"{rate:.1f}"
        text = f"{done}/{total} {self.label} {100 * frac:5.1f}% | {rate_txt} rec/s | ETA {eta_txt}"
        if self.tty:
            if now - self.last_draw < 0.1 and done < total:
                return
            width = 24
            bar = "#" * int(width * frac) + "-" * (width - int(width * frac))
            self.stream.write(f"\r[{bar}] {text}   ")
            if done >= total:
                self.stream.write("\n")
            self.stream.flush()
            self.last_draw = now
        else:
            decile = int(10 * frac)
            if decile != self.last_decile or done >= total:
                if done >= total and self.last_decile == 10:
                    return
                self.stream.write(text + "\n")
                self.stream.flush()
                self.last_decile = decile


def _hms(seconds: float) -> str:
    seconds = round(seconds)
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
