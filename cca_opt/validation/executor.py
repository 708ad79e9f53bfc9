"""One executor for every sweep: in-process, local processes, or a Dask cluster."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

from ..exceptions import BackendNotFound, ProblemError


def _progress(total: int, desc: str | None, enabled: bool):
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the report extra
        return None
    return tqdm(total=total, desc=desc, disable=not enabled, leave=False, mininterval=0.5)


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
        """``[fn(x) for x in items]``, computed by the executor's workers."""
        items = list(items)
        bar = _progress(len(items), desc, self.progress)
        try:
            if self._client is not None:
                return self._map_dask(fn, items, bar)
            if self.workers == 1 or len(items) <= 1:
                out = []
                for x in items:
                    out.append(fn(x))
                    if bar is not None:
                        bar.update()
                return out
            if self._pool is None:
                self._pool = ProcessPoolExecutor(max_workers=self.workers)
            chunk = max(1, len(items) // (self.workers * 8))
            out = []
            for r in self._pool.map(fn, items, chunksize=chunk):
                out.append(r)
                if bar is not None:
                    bar.update()
            return out
        finally:
            if bar is not None:
                bar.close()

    def _map_dask(self, fn, items, bar):
        from distributed import as_completed

        futures = self._client.map(fn, items, pure=False)
        if bar is not None:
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
