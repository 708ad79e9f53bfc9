"""The paper's polar search lattices (``formulations/model.md`` §5)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .geometry import unit


@lru_cache(maxsize=64)
def unit_lattice(resolution: int) -> np.ndarray:
    """The lattice of resolution ``a`` on the unit disk (read-only; see :func:`polar_lattice`)."""
    a = int(resolution)
    m = np.arange(1, a + 1, dtype=float) / a
    n = 2.0 * np.pi * np.arange(a, dtype=float) / a
    ring = m[:, None, None] * unit(n)[None, :, :]
    out = np.concatenate([np.zeros((1, 2)), ring.reshape(-1, 2)], axis=0)
    out.setflags(write=False)
    return out


def polar_lattice(resolution: int, radius: float) -> np.ndarray:
    """Polar lattice of resolution ``a`` on the disk of radius ``rho``.

    The origin followed by ``rho * (m/a) e(2 pi n / a)`` for ``m = 1..a``,
    ``n = 0..a-1``: ``a^2 + 1`` points, shape ``(a^2 + 1, 2)``. Lattices of
    resolution ``a`` are contained, bit for bit, in those of resolution ``2a``
    (``(2m)/(2a)`` and ``2 pi (2n) / (2a)`` round exactly as ``m/a`` and ``2 pi n / a``).
    """
    return radius * unit_lattice(resolution)
