"""The data of the convex programs, shared by every backend that solves them.

Each FCCA/DCCA program lives on one half-plane ``H_side = { v : n . v <= 0 }`` of
the CVO's complement (model §2, §4). The functions here turn an encounter into
the numbers that define each program; the backends only hand them to a solver.
The programs are written out in ``formulations/``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .encounter import Encounter
from .evaluation import (
    centre,
    curvature,
    desired_relative_heading,
    mean_speed,
    nearest_target,
)
from .geometry import CVO, unit, wrap


@dataclass(frozen=True)
class QuadraticPair:
    """``k_A |V_A - c_A|^2 + k_B |V_B - c_B|^2``: the FCCA cost up to a constant."""

    k_a: float
    k_b: float
    c_a: np.ndarray
    c_b: np.ndarray
    v_max_a: float
    v_max_b: float


def quadratic_pair(encounter: Encounter) -> QuadraticPair:
    """The FCCA cost of ``encounter`` in completed-square form (model §3)."""
    return QuadraticPair(curvature(encounter, "a"), curvature(encounter, "b"),
                         centre(encounter, "a"), centre(encounter, "b"),
                         encounter.v_max_a, encounter.v_max_b)


def admissible_heading(theta: float, geometry: CVO, side: str) -> float:
    """The heading of ``H_side`` closest to ``theta`` (model §4, ``paper`` evaluation).

    ``H_left`` holds the headings ``[phi + alpha, phi + alpha + pi]`` and ``H_right``
    those of ``[phi - alpha - pi, phi - alpha]``.
    """
    start = geometry.edge_heading("left") if side == "left" else geometry.edge_heading("right") - np.pi
    off = float(wrap(theta - start))  # in [-pi, pi)
    if 0.0 <= off <= np.pi:
        return theta
    # outside the arc [start, start + pi]: nearest end
    return start if off > -np.pi / 2 else start + np.pi


@dataclass(frozen=True)
class RelativeProgram:
    """Stage 1 of the DCCA on one side: minimise over ``|v| <= radius``, ``n . v <= 0``.

    ``paper``: ``-e(psi) . v`` (``P`` zero); ``nearest``: ``|v - target|^2 * scale``.
    """

    kind: str
    radius: float
    n: np.ndarray
    psi: float | None = None
    target: np.ndarray | None = None
    scale: float | None = None


def relative_program(encounter: Encounter, geometry: CVO, side: str, kind: str) -> RelativeProgram:
    """The stage-1 program of ``side`` for the relative evaluation ``kind``."""
    radius = encounter.v_max_a + encounter.v_max_b
    n = geometry.normal(side)
    if kind == "paper":
        psi = admissible_heading(desired_relative_heading(encounter), geometry, side)
        return RelativeProgram(kind, radius, n, psi=psi)
    vbar = mean_speed(encounter)
    return RelativeProgram(kind, radius, n, target=nearest_target(encounter), scale=1.0 / (vbar * vbar))


def paper_direction(program: RelativeProgram) -> np.ndarray:
    """``e(psi)``, the direction the ``paper`` stage-1 program maximises."""
    return unit(program.psi)
