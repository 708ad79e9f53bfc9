"""What the report and the benchmark run: one table of configurations, one table per preset.

A configuration is named by a label, ``"<method>[-<relative>]/<backend>[-<resolution>][ <variant>]"``,
and :func:`config` turns a label into ``(method, backend, options)``. Each preset is one
dict: the sizes of every part and the labels each part runs.
"""

from __future__ import annotations

from ..exceptions import ProblemError

#: Labels whose options a label's form does not say.
_SPECIAL = {
    "fcca/clarabel both pieces": ("fcca", "clarabel", {"prune": False}),
    "fcca/ipopt (1 start)": ("fcca", "ipopt", {"starts": "own"}),
    "fcca/ipopt (2 starts)": ("fcca", "ipopt", {}),
    "fcca/ipopt (warm, 1 start)": ("fcca", "ipopt", "warm"),  # the previous decision as the start
    "orca/pyrvo": ("orca", "pyrvo", {}),
}


def config(label: str):
    """``(method, backend, options)`` of a label such as ``"dcca-nearest/grid-16"``."""
    if label in _SPECIAL:
        return _SPECIAL[label]
    try:
        head, tail = label.split("/")
        method, _, relative = head.partition("-")
        backend, _, resolution = tail.partition("-")
    except ValueError:
        raise ProblemError(f"not a configuration label: {label!r}") from None
    opts = {}
    if relative:
        opts["relative"] = relative
    if resolution:
        opts["resolution"] = int(resolution)
    return method, backend, opts


def configs(labels) -> dict:
    """``label -> (method, backend, options)`` for every label."""
    return {lab: config(lab) for lab in labels}


#: The paper's numbers (Abe & Matsuo 2004, §5.5).
PAPER = {
    "fig8_b_fcca": 3.59,
    "fig8_b_dcca": 1.99,
    "scca_seconds_per_simulation": 0.007,
    "fcca_realtime_resolution_below": 5,
    "machine": "Pentium 4, 2.4 GHz",
}

#: The quick report (the README's main job).
QUICK = {
    "n_random": 100,
    "seed": 2004,
    # part 1: agreement with the exact references
    "agreement": [
        "fcca/clarabel", "fcca/cvxpy", "fcca/ipopt", "fcca/grid-4", "fcca/grid-8", "fcca/grid-16", "fcca/grid-32",
        "dcca-paper/clarabel", "dcca-paper/cvxpy", "dcca-paper/grid-8", "dcca-paper/grid-16", "dcca-paper/grid-32",
        "dcca-paper/grid-64", "dcca-nearest/clarabel", "dcca-nearest/cvxpy", "dcca-nearest/grid-8",
        "dcca-nearest/grid-16", "dcca-nearest/grid-32", "dcca-nearest/grid-64", "scca/analytic",
    ],
    # part 2: the paper's figures
    "fig7": ["fcca/grid-16", "dcca-paper/grid-16", "scca/analytic", "fcca/clarabel", "fcca/ipopt",
             "dcca-paper/clarabel", "dcca-nearest/clarabel"],
    "fig7_paper": {"FCCA": "fcca/grid-16", "DCCA": "dcca-paper/grid-16", "SCCA": "scca/analytic"},
    "fig7_runs": 10,
    "fig7_check_runs": 40,
    "fig8_lines": ["fcca/clarabel", "fcca/cvxpy", "fcca/ipopt", "dcca-paper/clarabel", "scca/analytic"],
    "fig8_fcca_resolutions": [2, 4, 6, 8, 12, 16, 20, 24, 28, 32],
    "fig8_dcca_resolutions": [2, 4, 8, 16, 32, 64, 128],
    "fig8_repeats": 3,
    "fig9_runs": 10,
    "fig9_resolutions": [2, 3, 4, 5, 6, 8, 12, 16, 24, 32],
    # part 3: accuracy against time
    "accuracy": [
        "fcca/grid-4", "fcca/grid-8", "fcca/grid-16", "fcca/grid-32", "fcca/grid-64", "fcca/ipopt (1 start)",
        "fcca/ipopt (2 starts)", "fcca/ipopt (warm, 1 start)", "fcca/clarabel", "fcca/cvxpy", "fcca/dual",
        "dcca-paper/clarabel", "dcca-nearest/clarabel", "dcca-paper/cvxpy", "dcca-nearest/cvxpy",
        "dcca-paper/grid-16", "dcca-nearest/grid-16", "dcca-paper/grid-64", "dcca-nearest/grid-64", "scca/analytic",
    ],
    "accuracy_encounters": 100,
    "accuracy_large_grid_encounters": 20,
    # part 4: closed loop under noise
    "closed_loop": ["fcca/clarabel", "fcca/grid-16", "dcca-paper/clarabel", "dcca-paper/grid-16",
                    "dcca-nearest/clarabel", "scca/analytic", "orca/pyrvo"],
    "closed_loop_variants": {
        "as in the paper": {},
        "margin 1 sigma": {"kappa": 1.0},
        "hysteresis 0.05": {"hysteresis": 0.05},
        "margin 1 sigma + hysteresis 0.05": {"kappa": 1.0, "hysteresis": 0.05},
    },
    "closed_loop_seeds": 40,
    # part 5: fleets (the crowd benchmark's runs on smaller crowds, and one picture)
    "fleets": {"circle": [4, 8, 16], "jitter_seeds": 2, "robotarium": [8, 16],
               "others": {"crossing": 8, "doorway": 8, "random_swap": 8}, "largest": {},
               "picture": {"scenario": "circle_jittered", "n": 16, "seed": 0}},
    # part 6: perception (the study of cca-opt perception, smaller)
    "perception": {"seeds": 20, "methods": ["fcca/dual", "dcca-nearest/clarabel", "scca/analytic", "orca/pyrvo"],
                   "fleet": {"scenario": "circle", "n": 16, "seeds": 1, "methods": ["fcca", "orca"],
                             "safety": ["none", "risk 0.01"]},
                   "targets": {"method": "fcca/dual", "risks": [0.01], "seeds": 100}},
}  # fmt: skip

#: The full report: 200 seeds per scenario in closed loop, finer sweeps.
FULL = {
    **QUICK,
    "n_random": 400,
    "fig7_check_runs": 200,
    "fig8_fcca_resolutions": [2, 4, 6, 8, 12, 16, 20, 24, 32, 40, 48, 64],
    "fig8_dcca_resolutions": [2, 4, 8, 16, 32, 64, 128, 256],
    "fig8_repeats": 5,
    "fig9_resolutions": [2, 3, 4, 5, 6, 8, 12, 16, 24, 32, 48],
    "accuracy_encounters": 300,
    "accuracy_large_grid_encounters": 60,
    "closed_loop_seeds": 200,
    "fleets": {"circle": [4, 8, 16, 32], "jitter_seeds": 5, "robotarium": [4, 8, 16, 24],
               "others": {"crossing": 16, "crossing4": 16, "random_swap": 16, "doorway": 16},
               "largest": {"barrier/clarabel": 32}, "picture": {"scenario": "circle_jittered", "n": 16, "seed": 0}},
    "perception": {"seeds": 200, "methods": ["fcca/dual", "dcca-nearest/clarabel", "scca/analytic", "orca/pyrvo"],
                   "fleet": {"scenario": "circle", "n": 16, "seeds": 3, "methods": ["fcca", "orca"],
                             "safety": ["none", "margin 0.5", "margin 1", "margin 2", "risk 0.1", "risk 0.01",
                                        "risk 0.001"]},
                   "targets": {"method": "fcca/dual", "risks": [0.1, 0.01, 0.001], "seeds": 1000}},
}  # fmt: skip

#: A tiny configuration for the end-to-end test.
TINY = {
    **QUICK,
    "n_random": 4,
    "fig7_runs": 2,
    "fig7_check_runs": 3,
    "fig8_fcca_resolutions": [2, 3, 4, 6],
    "fig8_dcca_resolutions": [2, 4, 8, 16],
    "fig9_runs": 1,
    "fig9_resolutions": [2, 4],
    "accuracy": ["fcca/grid-4", "fcca/grid-8", "fcca/ipopt (2 starts)", "fcca/ipopt (warm, 1 start)",
                 "fcca/clarabel", "fcca/dual", "dcca-paper/clarabel", "dcca-nearest/grid-8", "scca/analytic"],
    "accuracy_encounters": 3,
    "accuracy_large_grid_encounters": 2,
    "closed_loop_seeds": 2,
    "fleets": {"circle": [2, 4], "jitter_seeds": 1, "robotarium": [4], "others": {}, "largest": {},
               "picture": {"scenario": "circle_jittered", "n": 4, "seed": 0}},
    "perception": {"seeds": 2, "methods": ["fcca/dual", "orca/pyrvo"],
                   "fleet": {"scenario": "circle", "n": 3, "seeds": 1, "methods": ["fcca", "orca"],
                             "safety": ["none", "risk 0.01"]},
                   "targets": {"method": "fcca/dual", "risks": [0.01], "seeds": 3}},
}  # fmt: skip

PRESETS = {"quick": QUICK, "full": FULL, "tiny": TINY}

#: The benchmark's decision configurations; the first is the reference of the ratios.
BENCH = {
    "decisions": ["fcca/grid-32", "fcca/grid-16", "fcca/clarabel", "fcca/clarabel both pieces", "fcca/cvxpy",
                  "fcca/ipopt", "fcca/dual", "dcca-paper/grid-32", "dcca-nearest/grid-32", "dcca-paper/clarabel",
                  "dcca-nearest/clarabel", "dcca-paper/cvxpy", "scca/analytic"],
    "slow": ["fcca/grid-64"],  # on every 10th encounter (about 0.1 s a decision)
    "profile": ["fcca/clarabel", "fcca/cvxpy", "fcca/ipopt", "fcca/dual", "scca/analytic"],
    "simulations": ["fcca/grid-32", "fcca/clarabel", "fcca/cvxpy", "fcca/ipopt", "fcca/dual", "dcca-paper/grid-32",
                    "dcca-paper/clarabel", "scca/analytic", "orca/pyrvo"],
    "batches": [("fcca/clarabel", 1), ("fcca/dual", 1), ("dcca-nearest/clarabel", 1), ("fcca/grid-8", 1),
                ("scca/analytic", 250)],
    "memory": {"fcca/grid-16": ("fcca", 16), "fcca/grid-32": ("fcca", 32), "fcca/grid-64": ("fcca", 64),
               "fcca/grid-128": ("fcca", 128), "dcca/grid-64": ("dcca", 64), "dcca/grid-256": ("dcca", 256)},
}  # fmt: skip
BENCH_REFERENCE = "fcca/grid-32"
