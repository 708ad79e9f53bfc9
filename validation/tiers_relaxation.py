"""The robot's relaxed tier: every vertex evaluated, against the vertices at the incremental program's optimum.

When a tier's rows leave no velocity, the robot's program (``formulations/decentralised.md``, the robot's
program; ``cca_opt.fleet.robot_program.least_violation``) minimises their largest weighted violation
``t = max_m (a_m . V - beta_m) / w_m`` over the speed disk and the rows of the tiers before it, exactly, as the
least level of the program's vertices: O(m^2 (m + h)) of them for m soft and h hard rows. The package finds the
optimum's point first, as RVO2's ``linearProgram3`` does (the rows one at a time; where the point violates one by
more than the level, a two-dimensional program on that row's level set), and evaluates only the vertices made of
the lines through that point; where the point is not pinned by the rows active there (a flat optimum), every
vertex. This script runs both on the same programs (``every_vertex=True`` and the default): the relaxed robots of
the benchmark's 250-robot step (RVO2's circle 100 s into ORCA's run, ``cca-opt bench``), random programs of 4-30
soft and 0-10 hard rows, and degenerate ones (rows repeated, opposite, of equal weights and offsets, on the axes
and diagonals); it prints the time per program of each and whether their levels agree to the bit.

    python validation/tiers_relaxation.py [--programs N]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def crowd_programs():
    """The relaxed tiers of the bench's 250-robot step: ``(v_max, a, beta, weight, active, hard)``."""
    from cca_opt.baselines.orca import RVO2
    from cca_opt.fleet.constraints import TIERS
    from cca_opt.fleet.decision import check_decide_options, neighbours, robot_rows
    from cca_opt.fleet.robot_program import project, solve_tiers
    from cca_opt.studies.bench_fleet import _snapshot

    sc, crowd, _ = _snapshot(250, 100.0)
    opts = check_decide_options({"reaction_radius": RVO2["neighbour_dist"], "max_neighbours": RVO2["max_neighbours"],
                                 "time_step": sc.dt})  # fmt: skip
    rob = np.arange(len(crowd))
    built = robot_rows(crowd, rob, (), opts, None, neighbours(crowd.positions, rob, opts["reaction_radius"],
                                                             opts["max_neighbours"]))  # fmt: skip
    st = built.rows.stack(len(rob))
    _, _, level = solve_tiers(built.costs.c, crowd.v_max, st.a, st.beta, st.active, st.tier, st.weight,
                              len(TIERS))  # fmt: skip
    relaxed = np.flatnonzero(level[:, -1] > 0)  # the intent tier relaxed: its rows soft, the rest hard
    _, ok = project(np.zeros((len(rob), 2)), crowd.v_max, st.a, st.beta, st.active & (st.tier < len(TIERS) - 1))
    relaxed = relaxed[ok[relaxed]]
    hard = st.tier[relaxed] < len(TIERS) - 1
    return (crowd.v_max[relaxed], st.a[relaxed], st.beta[relaxed], st.weight[relaxed], st.active[relaxed], hard)


def random_programs(n: int, seed: int = 0, degenerate: int = 0):
    """Random infeasible tiers: 4-30 soft rows through a disk of radius 1-2, 0-10 hard rows that V = 0 keeps.

    ``degenerate`` 1-4: rows 0 and 1 the same; and rows 2 and 3 opposite; and equal weights, the first six rows'
    offsets equal; and every normal rounded to the axes and diagonals.
    """
    rng = np.random.default_rng(seed)
    M = 40
    vm = rng.uniform(1, 2, n)
    ang = rng.uniform(-np.pi, np.pi, (n, M))
    a = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    beta = rng.uniform(-1.5, 0.3, (n, M)) * vm[:, None]
    weight = rng.uniform(0.2, 1.0, (n, M))
    ns, nh = rng.integers(4, 31, n), rng.integers(0, 11, n)
    idx = np.arange(M)[None, :]
    active = idx < (ns + nh)[:, None]
    hard = (idx >= ns[:, None]) & active
    beta = np.where(hard, rng.uniform(0.05, 1.0, (n, M)) * vm[:, None], beta)  # V = 0 keeps every hard row
    if degenerate >= 1:
        a[:, 1], beta[:, 1], weight[:, 1] = a[:, 0], beta[:, 0], weight[:, 0]
    if degenerate >= 2:
        a[:, 2] = -a[:, 3]
    if degenerate >= 3:
        weight[:] = 1.0
        beta[:, :6] = -0.5 * vm[:, None]
    if degenerate >= 4:
        ang = np.round(np.arctan2(a[..., 1], a[..., 0]) / (np.pi / 4)) * (np.pi / 4)
        a = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    return vm, a, beta, weight, active, hard


def _time(fn, *args, repeats=5):
    fn(*args)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - start)
    return out, best


def compare(name, data):
    from cca_opt.fleet.robot_program import least_violation

    data = tuple(np.ascontiguousarray(x) for x in data)
    vm, a, beta, weight, active, hard = data
    every, t_every = _time(lambda *d: least_violation(*d, every_vertex=True), *data)
    found, t_found = _time(least_violation, *data)
    same = every.view(np.int64) == found.view(np.int64)
    soft = (active & ~hard).sum(axis=1)
    print(f"{name}: {len(vm)} programs, {soft.mean():.1f} soft and {hard.sum(axis=1).mean():.1f} hard rows on "
          f"average")  # fmt: skip
    print(f"  every vertex                         {t_every / len(vm) * 1e6:8.2f} us a program")
    print(f"  the vertices at the optimum's point  {t_found / len(vm) * 1e6:8.2f} us a program "
          f"({t_every / t_found:.1f}x faster)")  # fmt: skip
    print(f"  the same level to the bit: {int(same.sum())} of {len(vm)}")
    return bool(same.all())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--programs", type=int, default=20000, help="random programs of each kind (default 20000)")
    args = parser.parse_args(argv)
    if args.programs < 1:
        parser.error("--programs must be at least 1")
    ok = compare("the 250-robot step's relaxed intent tiers", crowd_programs())
    for k, kind in enumerate(("random", "a row repeated", "and two opposite", "and equal weights and offsets",
                              "and the normals on the axes and diagonals")):  # fmt: skip
        ok &= compare(f"random programs, {kind}", random_programs(args.programs, seed=k, degenerate=k))
    print("every level the same to the bit" if ok else "LEVELS DIFFER")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
