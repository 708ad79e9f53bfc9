"""Random encounters, for tests, validation and benchmarks (not part of the data model)."""

from __future__ import annotations

import numpy as np

from .encounter import Encounter
from .evaluation import own_optima
from .geometry import heading, unit


def random_encounter(
    rng: np.random.Generator,
    collision: bool | None = True,
    distance: tuple[float, float] = (2.2, 8.0),
    v_max: tuple[float, float] = (0.5, 1.5),
) -> Encounter:
    """A random encounter.

    Speeds ``Vmax_i`` and the distance are uniform in the given ranges, radii 1, the
    desired directions uniform, the previous velocities uniform in the speed disks.
    ``collision=True`` places B so that the own optima predict a collision (the
    direction from A to B within 0.95 of the CVO's half-angle of their relative
    velocity); ``False`` so that they do not; ``None`` places B uniformly.
    """
    v_max_a, v_max_b = rng.uniform(*v_max, size=2)
    r_a, r_b = rng.uniform(-np.pi, np.pi, size=2)

    def in_disk(radius):
        ang, rad = rng.uniform(-np.pi, np.pi), radius * np.sqrt(rng.uniform())
        return rad * unit(ang, numpy=True)

    v_a, v_b = in_disk(v_max_a), in_disk(v_max_b)
    d = rng.uniform(*distance)
    p_a = rng.uniform(-5.0, 5.0, size=2)
    base = Encounter(p_a, p_a + [d, 0.0], v_a, v_b, r_a, r_b, v_max_a=v_max_a, v_max_b=v_max_b)
    a, b = own_optima(base)
    alpha = np.arcsin(min(1.0, base.combined_radius / d))
    rel = float(heading(a - b))
    if collision is None:
        direction = rng.uniform(-np.pi, np.pi)
    elif collision:
        direction = rel + 0.95 * alpha * rng.uniform(-1.0, 1.0)
    else:
        direction = rel + np.pi + (np.pi - alpha) * 0.95 * rng.uniform(-1.0, 1.0)
    return base.replace(p_b=p_a + d * unit(direction, numpy=True))
