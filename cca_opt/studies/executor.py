"""One executor for every sweep: in-process, local processes, or a Dask cluster; and its progress bars."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..exceptions import BackendNotFound, ProblemError


class _NoBar:
    def update(self, n=1):
        pass

    def close(self):
        pass


def _progress(total: int, desc: str | None, enabled: bool, unit: str = "it"):
    """A tqdm bar whose estimate is the average rate since the start (``smoothing=0``)."""
    if not enabled:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, leave=False, mininterval=0.5, smoothing=0.0, unit=unit,
                unit_scale=unit != "it")  # fmt: skip


@contextlib.contextmanager
def progress_bar(total: int, desc: str, enabled: bool, unit: str = "it"):
    """A progress bar for work done in this process (``bar.update(amount)``), closed on exit."""
    bar = _progress(total, desc, enabled, unit)
    try:
        yield bar
    finally:
        bar.close()


class Executor:
    """Maps a picklable function over items, preserving order.

    Parameters
    ----------
    workers : int or None
        Local worker processes; ``1`` runs in this process; ``None`` uses every core.
    scheduler : str or None
        Address of a ``dask.distributed`` scheduler (``tcp://host:8786``); when given,
        tasks run on that cluster instead of local processes.
    progress : bool
        Show a progress bar (tqdm) for long maps.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, progress: bool = False):
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise ProblemError(f"workers must be a positive integer or None, got {workers!r}")
        self.workers = workers or os.cpu_count() or 1
        self.scheduler = scheduler
        self.progress = progress
        self._pool = None
        self._client = None
        if scheduler is not None:
            try:
                from distributed import Client
            except ImportError as exc:
                raise BackendNotFound(
                    "--scheduler needs dask.distributed: pip install 'cca_opt[dist]'"
                ) from exc
            self._client = Client(scheduler)

    @property
    def kind(self) -> str:
        """``"dask"``, ``"processes"`` or ``"serial"``."""
        if self._client is not None:
            return "dask"
        return "processes" if self.workers > 1 else "serial"

    def describe(self) -> str:
        """One line saying where tasks run."""
        if self._client is not None:
            return f"dask scheduler {self.scheduler}"
        return f"{self.workers} local process{'es' if self.workers > 1 else ''}"

    def map(self, fn: Callable, items: Sequence, desc: str | None = None) -> list:
        """``[fn(x) for x in items]``, computed by the executor's workers.

        The items run in a fixed shuffled order (and the results come back in the
        given order), so that slow and fast tasks mix and the bar's estimate holds.
        """
        items = list(items)
        order = np.random.default_rng(0).permutation(len(items))
        shuffled = [items[i] for i in order]
        bar = _progress(len(items), desc, self.progress)
        try:
            if self._client is not None:
                done = self._map_dask(fn, shuffled, bar)
            elif self.workers == 1 or len(items) <= 1:
                done = []
                for x in shuffled:
                    done.append(fn(x))
                    bar.update()
            else:
                if self._pool is None:
                    self._pool = ProcessPoolExecutor(max_workers=self.workers)
                chunk = max(1, len(items) // (self.workers * 16))
                done = []
                for r in self._pool.map(fn, shuffled, chunksize=chunk):
                    done.append(r)
                    bar.update()
        finally:
            bar.close()
        out = [None] * len(items)
        for i, r in zip(order, done):
            out[i] = r
        return out

    def _map_dask(self, fn, items, bar):
        from distributed import as_completed

        futures = self._client.map(fn, items, pure=False)
        for _ in as_completed(futures):
            bar.update()
        return self._client.gather(futures)

    def close(self) -> None:
        """Shut the worker processes or the Dask client down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
