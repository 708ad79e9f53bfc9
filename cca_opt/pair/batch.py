"""Many encounters at once, for :func:`cca_opt.solve_many`.

:class:`EncounterBatch` holds N encounters as arrays under the same field names as
:class:`~cca_opt.Encounter`, so that the geometry (:func:`cca_opt.pair.geometry.pair_geometry`)
and the evaluation functions (:mod:`cca_opt.pair.evaluation`), written once for one
encounter or many, apply to it unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import CVO, SEPARATION, norm, pair_geometry

_VECTORS = {"p_a": slice(0, 2), "p_b": slice(2, 4), "v_a": slice(4, 6), "v_b": slice(6, 8)}
_SCALARS = ("r_a", "r_b", "radius_a", "radius_b", "v_max_a", "v_max_b", "w_v", "w_e")


@dataclass(frozen=True)
class EncounterBatch:
    """N encounters as arrays: vectors of shape (N, 2), scalars of shape (N,)."""

    data: np.ndarray  # (N, 16): the fields in Encounter order

    @classmethod
    def of(cls, encounters) -> EncounterBatch:
        """Pack validated :class:`~cca_opt.Encounter` objects."""
        if not encounters:
            return cls(np.zeros((0, 16)))
        return cls(np.array([e._key for e in encounters], dtype=float))

    def __len__(self) -> int:
        return len(self.data)

    def __getattr__(self, name):
        if name in _VECTORS:
            return self.data[:, _VECTORS[name]]
        if name in _SCALARS:
            return self.data[:, 8 + _SCALARS.index(name)]
        raise AttributeError(name)

    @property
    def combined_radius(self) -> np.ndarray:
        """``R_A + R_B`` of each encounter."""
        return self.radius_a + self.radius_b


def cvos(E: EncounterBatch, horizon: float = math.inf, separation: float = SEPARATION) -> CVO:
    """The pieces of every encounter's CVO (arrays over encounters)."""
    return pair_geometry(E.p_b - E.p_a, E.combined_radius, horizon, separation * (E.v_max_a + E.v_max_b))


def residuals(E: EncounterBatch, geo: CVO, v_a, v_b) -> np.ndarray:
    """Largest relative constraint residual of each pair (see :func:`cca_opt.pair.solution.residuals`)."""
    speed_a = np.maximum(0.0, norm(v_a) - E.v_max_a) / E.v_max_a
    speed_b = np.maximum(0.0, norm(v_b) - E.v_max_b) / E.v_max_b
    worst = np.maximum(np.maximum(speed_a, speed_b), geo.penetration(v_a - v_b) / (E.v_max_a + E.v_max_b))
    finite = np.isfinite(v_a).all(axis=1) & np.isfinite(v_b).all(axis=1)
    return np.where(finite, worst, np.inf)
