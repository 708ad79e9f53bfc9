"""The paper's polar search lattices (model §5)."""

from __future__ import annotations

import numpy as np

from .geometry import unit


def polar_lattice(resolution: int, radius: float) -> np.ndarray:
    """Polar lattice of resolution ``a`` on the disk of radius ``rho``.

    The origin followed by ``rho * m/a * e(2 pi n / a)`` for ``m = 1..a``,
    ``n = 0..a-1``: ``a^2 + 1`` points, shape ``(a^2 + 1, 2)``. Lattices of
    resolution ``a`` are contained in those of resolution ``2a``.
    """
    a = int(resolution)
    m = np.arange(1, a + 1, dtype=float) / a
    n = 2.0 * np.pi * np.arange(a, dtype=float) / a
    ring = (radius * m)[:, None, None] * unit(n)[None, :, :]
    return np.concatenate([np.zeros((1, 2)), ring.reshape(-1, 2)], axis=0)
