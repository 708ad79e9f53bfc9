"""The intent's cone against a finite horizon, noise-free: success and makespan on the circles, a swap and a crossing.

The measurement behind formulations/decentralised.md's choice of the paper's cone for the intent
(issue "Flows": the paper's cone or a horizon). Run: python validation/horizon_sweep.py
"""

import math

from cca_opt.sim import simulate_fleet

CASES = [("circle", 16, 0), ("circle", 32, 0), ("circle_jittered", 32, 0), ("circle_jittered", 16, 9),
         ("random_swap", 16, 0), ("crossing", 16, 0)]  # fmt: skip

print(f"{'scenario':<18}{'N':>4}{'seed':>6}" + "".join(f"{'cone' if math.isinf(h) else f'{h:g} s':>12}"
                                                    for h in (math.inf, 5.0, 10.0, 20.0)))  # fmt: skip
for fam, n, seed in CASES:
    cells = []
    for h in (math.inf, 5.0, 10.0, 20.0):
        m = simulate_fleet(fam, "fcca", n=n, seed=seed, horizon=h).metrics
        cells.append(f"{m['success_rate'] * 100:.0f}% {m['makespan_ratio']:.2f}")
    print(f"{fam:<18}{n:>4}{seed:>6}" + "".join(f"{c:>12}" for c in cells))
