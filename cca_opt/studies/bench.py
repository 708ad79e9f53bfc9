"""``cca-opt bench``: decision times, grid memory, simulation times and batch throughput.

Everything is measured side by side in one process on the same seeded encounters,
in rounds: each round runs every configuration in turn over all the encounters (a
block per configuration, as a robot running one method would), so that a slow
moment of the machine affects all of them alike; the figures are medians over every
decision of every round, and ratios of medians, never single times.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np

from ..pair.sampling import random_encounter
from ..pair.solve import solve, solve_many
from .bench_fleet import SCALING_SIZES, fleets, scaling
from .configs import BENCH, BENCH_REFERENCE, config, configs
from .targets import judge

CONFIGS = configs(BENCH["decisions"])
REFERENCE = BENCH_REFERENCE
#: Solved only on every 10th encounter (about 0.1 s a decision).
SLOW = configs(BENCH["slow"])
#: Simulation configurations (one 20-s paper simulation each).
SIMS = configs(BENCH["simulations"])
#: Memory: grid configurations whose peak allocation is measured.
MEMORY = dict(BENCH["memory"])


def _has_pyrvo() -> bool:
    return importlib.util.find_spec("pyrvo") is not None


def _orca_query_times(encounters) -> list[float]:
    """Time of one ORCA query per robot on each encounter (robot A's view)."""
    from ..baselines.orca import OrcaRobot
    from ..sim.scenario import Scenario

    out = []
    for e in encounters:
        sc = Scenario(
            positions=[e.p_a, e.p_b],
            velocities=[e.v_a, e.v_b],
            directions=[e.r_a, e.r_b],
            radius=[e.radius_a, e.radius_b],
            v_max=[e.v_max_a, e.v_max_b],
        )
        robot = OrcaRobot(sc, 0, time_horizon=None, neighbor_dist=None)
        robot.query(e.p_a, e.v_a, e.p_b, e.v_b)  # warm-up
        start = time.perf_counter()
        robot.query(e.p_a, e.v_a, e.p_b, e.v_b)
        out.append(time.perf_counter() - start)
    return out


def decisions(encounters, repeats: int = 3) -> dict:
    """Per-decision times over ``repeats`` rounds of every configuration, and the FCCA-cost gaps."""
    table = {**CONFIGS, **SLOW}
    for method, backend, opts in table.values():
        solve(encounters[0], method, backend, **opts)  # warm-up: imports, solver objects
    times = {k: [] for k in table}
    costs = {k: [] for k in table}
    pruned = {k: [] for k in table}
    orca = []  # the reference, in the same rounds as every configuration
    for _ in range(repeats):
        if _has_pyrvo():
            orca += _orca_query_times(encounters)
        for label, (method, backend, opts) in table.items():
            costs[label], pruned[label] = [], []
            for e in encounters[::10] if label in SLOW else encounters:
                start = time.perf_counter()
                sol = solve(e, method, backend, **opts)
                times[label].append(time.perf_counter() - start)
                costs[label].append(sol.cost)
                pruned[label].append(bool(sol.extras.get("pruned")) if "pruned" in sol.extras else None)
    exact = np.array([solve(e, "fcca", "dual").cost for e in encounters])  # the solver-free reference
    out = {}
    for label in table:
        t = np.array(times[label])
        ref = np.array(times[REFERENCE])
        gap = np.array(costs[label]) - (exact if label not in SLOW else exact[::10])  # signed
        out[label] = {
            "n": len(costs[label]),
            "median": float(np.median(t)),
            "p90": float(np.percentile(t, 90)),
            "ratio_to_reference": float(np.median(t) / np.median(ref)),
            "median_gap": float(np.median(gap)),
            # share of decisions that pruned a piece (None: the backend solves every piece)
            "pruned": None if None in pruned[label] else float(np.mean(pruned[label])),
        }
    if orca:
        q = np.array(orca)
        out["orca/pyrvo query"] = {
            "n": int(q.size),
            "median": float(np.median(q)),
            "p90": float(np.percentile(q, 90)),
            "ratio_to_reference": float(np.median(q) / np.median(times[REFERENCE])),
            "median_gap": None,
            "pruned": None,
        }
        for r in out.values():
            r["ratio_to_orca"] = r["median"] / float(np.median(q))
    return out


#: The stages of one decision (:func:`cca_opt.solve`), in order: what :func:`stages` times.
STAGES = ("input check", "options", "geometry", "programs and backend", "solver package", "certificate",
          "verification")  # fmt: skip


#: The stages' column heads.
_SHORT = {"programs and backend": "backend", "solver package": "solver calls"}


def stages(encounter, method: str, backend: str, options: dict) -> dict:
    """One decision, stage by stage, as :func:`cca_opt.solve` runs it: the seconds of each of :data:`STAGES`.

    The input check, the options' validation (the plan), the CVO's geometry, the backend (its
    programs' data and everything around the solver), the calls into the solver package (within
    the backend; none for ``dual`` and ``analytic``), the certificate of optimality, and the
    solution's cost and feasibility check.
    """
    from ..pair import solve as S

    t0 = time.perf_counter()
    S.check_encounter(encounter)
    t1 = time.perf_counter()
    plan = S.prepare(method, backend, options)
    t2 = time.perf_counter()
    geo = S.geometry_of(encounter, plan.options)
    t3 = time.perf_counter()
    found = S.own_optimum_candidate(encounter, geo)
    if found is None and geo.overlap:
        found = S.overlap_candidate(encounter, geo, plan.options)
    raw = found if found is not None else plan.module.solve(plan.method, encounter, geo, plan.options)
    t4 = time.perf_counter()
    found = found if found is not None else S.certified(plan, encounter, raw, geo)
    t5 = time.perf_counter()
    S.finish(plan, encounter, found, t5 - t2, geo)
    t6 = time.perf_counter()
    call = float(raw.extras.get("solver_time", 0.0))
    return dict(zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3 - call, call, t5 - t4, t6 - t5)))


def profile(encounters) -> dict:
    """Where the time of a decision goes: the solver itself against everything around it, and stage by stage."""
    out = {}
    for label, (method, backend, opts) in configs(BENCH["profile"]).items():
        total, call, compile_ = [], [], []
        for e in encounters:
            start = time.perf_counter()
            sol = solve(e, method, backend, **opts)
            total.append(time.perf_counter() - start)
            call.append(sol.extras.get("solver_time", 0.0))  # dual: no solver package
            compile_.append(sum(r.get("compile_time", 0.0) for r in sol.extras.get("solver_calls", ())))
        stages(encounters[0], method, backend, opts)  # warm-up: the solver objects are built
        split = [stages(e, method, backend, opts) for e in encounters]
        t, c, k = np.median(total), np.median(call), np.median(compile_)
        out[label] = {
            "decision": float(t),
            "solver_call": float(c),
            "cvxpy_compile": float(k),
            "ours": float(t - c),
            "solver_share": float(c / t),
            "stages": {s: float(np.median([d[s] for d in split])) for s in STAGES},
        }
    return out


def memory(encounter) -> dict:
    """Peak memory the grid searches allocate (tracemalloc), and one process's peak RSS."""
    out = {}
    for label, (method, a) in MEMORY.items():
        tracemalloc.start()
        start = time.perf_counter()
        solve(encounter, method, "grid", resolution=a)
        elapsed = time.perf_counter() - start
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out[label] = {"peak_bytes": int(peak), "seconds": elapsed}
    # the child's own peak: VmHWM starts afresh with the new program, where ru_maxrss keeps the parent's peak
    # across fork and exec (Linux); ru_maxrss only where there is no /proc
    code = (
        "import os, resource, numpy as np, cca_opt;"
        "from cca_opt.pair.sampling import random_encounter;"
        "e = random_encounter(np.random.default_rng(0));"
        "{}"
        "hwm = [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')] "
        "if os.path.exists('/proc/self/status') else [];"
        "print(hwm[0] if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    rss = {}
    for name, body in (
        ("import only", ""),
        ("fcca/grid-64", "cca_opt.solve(e, 'fcca', 'grid', resolution=64);"),
    ):
        res = subprocess.run(
            [sys.executable, "-c", code.format(body)], capture_output=True, text=True, check=True
        )
        rss[name] = int(res.stdout.split()[-1]) * 1024  # both in KiB on Linux
    out["process_peak_rss_bytes"] = rss
    return out


#: A fresh process's first calls: the import, one pair decision, one crowd step, and that step again.
_FIRST_CALLS = (
    "import time; t0 = time.perf_counter(); import numpy as np, cca_opt;"
    "from cca_opt.pair.sampling import random_encounter; from cca_opt.fleet.decision import decide_many;"
    "from cca_opt.sim.fleet_scenarios import get_fleet_scenario; t1 = time.perf_counter();"
    "e = random_encounter(np.random.default_rng(0), collision=True); cca_opt.solve(e, 'fcca', 'dual');"
    "t2 = time.perf_counter(); f = get_fleet_scenario('circle', n=8).fleet; decide_many(f); t3 = time.perf_counter();"
    "decide_many(f); t4 = time.perf_counter(); print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)"
)
#: The columns of :func:`first_calls`.
FIRST_CALLS = ("import", "first solve, fcca/dual", "first decide_many, 8 robots", "its second call")


def first_calls(cold: bool = True) -> dict:
    """The latency of a fresh process's first calls, apart from the steady state.

    numba compiles a kernel on its first call and caches the machine code on disk; the package ships its
    kernels compiled (:mod:`cca_opt._jit`). ``cold``: a fresh install (the shipped kernels, numba's cache
    empty: a temporary ``NUMBA_CACHE_DIR``); without the shipped kernels (``CCA_OPT_SHIPPED=0``: another
    Python, numba or architecture), numba's cache empty (compiled here, then cached), then full (every later
    process). Otherwise the installed package as it is. Seconds of :data:`FIRST_CALLS`, per case.
    """
    out = {}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as fresh:
        runs = ((("fresh install", fresh, "1"), ("nothing shipped", cache, "0"), ("numba's cache", cache, "0"))
                if cold else (("installed", None, None),))  # fmt: skip
        for label, where, shipped in runs:
            env = {**os.environ, "NUMBA_CACHE_DIR": where, "CCA_OPT_SHIPPED": shipped} if where else None
            res = subprocess.run([sys.executable, "-c", _FIRST_CALLS], capture_output=True, text=True, check=True,
                                 env=env)  # fmt: skip
            out[label] = dict(zip(FIRST_CALLS, map(float, res.stdout.split()[-4:])))
    return out


#: The cold start's target: a fresh install's import, first pair decision and first crowd step, in seconds.
COLD_START = 3.0


def simulations(repeats: int) -> dict:
    """Time of one 20-s paper simulation (orthogonal, seed 0, paper noise) per method, interleaved."""
    from ..sim import simulate

    sims = {k: v for k, v in SIMS.items() if v[0] != "orca" or _has_pyrvo()}
    for method, backend, opts in sims.values():
        simulate("orthogonal", method, backend, seed=0, **opts)  # warm-up
    times = {k: [] for k in sims}
    for _ in range(repeats):
        for label, (method, backend, opts) in sims.items():
            start = time.perf_counter()
            simulate("orthogonal", method, backend, seed=0, **opts)
            times[label].append(time.perf_counter() - start)
    ref = np.median(times["fcca/grid-32"])
    out = {
        k: {"median": float(np.median(v)), "ratio_to_reference": float(np.median(v) / ref)}
        for k, v in times.items()
    }
    if "orca/pyrvo" in times:
        for r in out.values():
            r["ratio_to_orca"] = r["median"] / float(np.median(times["orca/pyrvo"]))
    return out


def batches(encounters, repeats: int) -> dict:
    """Throughput of ``solve_many`` against a loop of ``solve``, on the same encounters."""
    out = {}
    for label, copies in BENCH["batches"]:
        method, backend, opts = config(label)
        encs = list(encounters) * copies
        solve_many(encs[:10], method, backend, **opts)
        batch, loop, orca = [], [], []
        for _ in range(repeats):
            start = time.perf_counter()
            solve_many(encs, method, backend, **opts)
            batch.append(time.perf_counter() - start)
            start = time.perf_counter()
            for e in encounters:
                solve(e, method, backend, **opts)
            loop.append((time.perf_counter() - start) * copies)
            if _has_pyrvo():  # the batch's reference, in the same rounds
                orca += _orca_query_times(encounters)
        n = len(encs)
        out[label] = {
            "decisions": n,
            "batch_per_second": float(n / np.median(batch)),
            "loop_per_second": float(n / np.median(loop)),
            "speed_up": float(np.median(loop) / np.median(batch)),
        }
        if orca:
            out[label]["orca_query"] = float(np.median(orca))
    return out


def ratios(res: dict) -> dict:
    """Every figure of the benchmark as a ratio to a reference measured in the same run.

    ``name -> (value, lower is better)``: a pair's decision over one ORCA query (pyrvo), a robot's
    over one ORCA agent-step, a crowd step over pyrvo's ``do_step``, the joint program over the
    barrier QP (both Clarabel), the grids over ``fcca/clarabel``, a batch's time per decision over one
    ORCA query (its speed-up over a loop of ``solve`` is a table, not a ratio to a reference).
    """
    d, out = res["decisions"], {}
    if "orca/pyrvo query" in d:
        for label, r in d.items():
            if label != "orca/pyrvo query":
                out[f"{label} / ORCA query"] = (r["ratio_to_orca"], True)
    out["fcca/grid-32 / fcca/clarabel"] = (d["fcca/grid-32"]["median"] / d["fcca/clarabel"]["median"], False)
    for label, r in res["simulations"].items():
        if "ratio_to_orca" in r and label != "orca/pyrvo":
            out[f"20-s simulation {label} / ORCA's"] = (r["ratio_to_orca"], True)
    if "orca/pyrvo query" in d:  # a batch's time per decision against the reference of a decision
        for label, r in res["batches"].items():  # the ORCA query of the batch's own rounds, where there is one
            orca = r.get("orca_query", d["orca/pyrvo query"]["median"])
            out[f"solve_many {label}, per decision / ORCA query"] = (1.0 / (r["batch_per_second"] * orca), True)
    f = res.get("fleets")
    if f:
        out["decide, 10 neighbours / ORCA agent-step"] = (f["one_robot"]["ratio_to_orca"], True)
        out["250-robot step / pyrvo do_step"] = (f["fleet_step"]["ratio_to_orca"], True)
        out["solve_fleet N=20 / barrier QP"] = (f["joint_20"]["ratio"], True)
        if "estimator" in f:
            out["crowd step, Kalman trackers / none"] = (f["estimator"]["ratio"], True)
        for kin in ("holonomic", "unicycle"):
            c = f.get("controller", {}).get(kin)
            if c:
                out[f"Controller.step ({kin}) / decide"] = (c["ratio_to_decide"], True)
                out[f"Controller.step ({kin}) / ORCA agent-step"] = (c["ratio_to_orca"], True)
    return out


def targets(res: dict) -> list[dict]:
    """The performance targets, each a ratio to a reference measured in the same run (and the grids' accuracy)."""
    d, m, r = res["decisions"], res["memory"], ratios(res)
    rows = [("fcca/grid-32 median cost gap larger than fcca/clarabel's (both to fcca/dual)",
             d["fcca/grid-32"]["median_gap"], "", d["fcca/clarabel"]["median_gap"], ">"),
            ("fcca/grid-64 process peak memory < 2 GB", m["process_peak_rss_bytes"]["fcca/grid-64"] / 1e9, "GB", 2.0,
             "<")]  # fmt: skip
    for name, limit in (("fcca/clarabel / ORCA query", 10.0), ("fcca/dual / ORCA query", 10.0),
                        ("scca/analytic / ORCA query", 2.0), ("decide, 10 neighbours / ORCA agent-step", 20.0),
                        ("250-robot step / pyrvo do_step", 3.0), ("solve_fleet N=20 / barrier QP", 1.0),
                        ("Controller.step (holonomic) / decide", 1.0),
                        ("Controller.step (unicycle) / decide", 1.0),
                        ("crowd step, Kalman trackers / none", 1.5)):  # fmt: skip
        if name in r:
            rows.append((f"{name} <= {limit:g}", r[name][0], "x", limit, "<="))
    fresh = res.get("first_calls", {}).get("fresh install")
    if fresh:
        rows.append((f"a fresh install's import, first solve and first decide_many <= {COLD_START:g} s",
                     sum(fresh[c] for c in FIRST_CALLS[:3]), "s", COLD_START, "<="))  # fmt: skip
    return [judge(*row) for row in rows]


#: A ratio that grows by more than this against the committed bench is flagged.
WORSE = 1.25


def compare(res: dict, before: dict) -> list[dict]:
    """Each ratio beside the committed run's: ``worse`` when it moved the wrong way by more than :data:`WORSE`."""
    now, old = ratios(res), ratios(before)
    out = []
    for name, (value, lower) in now.items():
        if name not in old:
            continue
        was = old[name][0]
        change = value / was if was else float("inf")
        worse = change > WORSE if lower else change < 1 / WORSE
        out.append({"figure": name, "now": value, "committed": was, "change": change, "worse": bool(worse)})
    return out


def format_compare(rows) -> str:
    """The comparison as plain text."""
    w = max([48, *(len(r["figure"]) + 2 for r in rows)])
    lines = [f"{'figure':<{w}}{'now':>11}{'committed':>11}{'change':>9}"]
    for r in rows:
        flag = "  WORSE" if r["worse"] else ""
        lines.append(f"{r['figure']:<{w}}{r['now']:>11.3g}{r['committed']:>11.3g}{r['change']:>8.2f}x{flag}")
    bad = sum(r["worse"] for r in rows)
    lines.append(f"{bad} of {len(rows)} ratios worse than the committed bench by more than {WORSE:g}x")
    return "\n".join(lines)


def run(n_encounters: int = 200, repeats: int = 5, seed: int = 2004, cold: bool = True) -> dict:
    """The whole benchmark (``cold``: the first calls with numba's cache empty too, :func:`first_calls`)."""
    rng = np.random.default_rng(seed)
    encs = [random_encounter(rng, collision=True) for _ in range(n_encounters)]
    res = {"encounters": n_encounters, "seed": seed, "repeats": repeats}
    res["decisions"] = decisions(encs, repeats=max(1, min(repeats, 3)))
    res["profile"] = profile(encs[:100])
    res["memory"] = memory(encs[0])
    res["first_calls"] = first_calls(cold)
    res["simulations"] = simulations(repeats)
    res["batches"] = batches(encs, repeats)
    if _has_pyrvo() and importlib.util.find_spec("clarabel") is not None:
        res["fleets"] = fleets(repeats)
        res["scaling"] = scaling(repeats, SCALING_SIZES)
    res["targets"] = targets(res)
    return res


def _fmt_time(t: float) -> str:
    return f"{t * 1e6:8.1f} us" if t < 1e-3 else f"{t * 1e3:8.3f} ms" if t < 1 else f"{t:8.3f} s "


def format_tables(res: dict) -> str:
    """The benchmark's tables as plain text."""
    orca = "orca/pyrvo query" in res["decisions"]
    lines = [
        f"Decision time, {res['encounters']} seeded encounters that predict a collision, in rounds "
        f"(fcca/grid-64 on every 10th); ratios of medians to {REFERENCE}"
        + (" and to one ORCA query" if orca else ""),
        f"{'configuration':<26}{'n':>5}{'median':>13}{'p90':>13}{'/grid-32':>11}"
        + ("{:>10}".format("/ORCA") if orca else "")
        + f"{'median gap':>12}{'one side':>10}",
    ]
    for label, r in sorted(res["decisions"].items(), key=lambda kv: kv[1]["median"]):
        gap = "-" if r["median_gap"] is None else f"{r['median_gap']:.2e}"
        one = "-" if r.get("pruned") is None else f"{r['pruned'] * 100:.0f} %"
        lines.append(
            f"{label:<26}{r['n']:>5}{_fmt_time(r['median']):>13}{_fmt_time(r['p90']):>13}"
            f"{r['ratio_to_reference']:>11.4f}"
            + (f"{r['ratio_to_orca']:>10.2f}" if orca else "")
            + f"{gap:>12}{one:>10}"
        )
    lines += [
        "",
        "Where a decision's time goes (medians over 100 encounters): the calls into the solver "
        "package (both sides, or every start; for CVXPY, of which its compilation of the "
        "parameters into solver data), and the rest (ours: problem data, collision check, costs, "
        'feasibility check); "one side" above is the share of decisions whose second half-plane '
        "program was pruned by its closed-form bound",
        f"{'configuration':<16}{'decision':>13}{'solver calls':>14}{'cvxpy compile':>15}{'ours':>13}"
        f"{'calls share':>13}",
    ]
    for label, r in res["profile"].items():
        lines.append(
            f"{label:<16}{_fmt_time(r['decision']):>13}{_fmt_time(r['solver_call']):>14}"
            f"{_fmt_time(r['cvxpy_compile']):>15}{_fmt_time(r['ours']):>13}{r['solver_share'] * 100:>12.0f}%"
        )
    if all("stages" in r for r in res["profile"].values()):
        lines += ["", "The same decisions stage by stage, as solve() runs them (medians of each stage, which add up to "
                  "about the decision's; the solver package's calls are within the backend's; Python overhead is in "
                  "every stage)",
                  f"{'configuration':<16}{'decision':>11}"
                  + "".join(f"{_SHORT.get(s, s):>14}" for s in STAGES)]  # fmt: skip
        for label, r in res["profile"].items():
            lines.append(f"{label:<16}{_fmt_time(r['decision']):>11}"
                         + "".join(f"{_fmt_time(r['stages'][s]):>14}" for s in STAGES))  # fmt: skip
    mem = res["memory"]
    lines += [
        "",
        "Grid memory: peak allocated by one search (tracemalloc), and one Python process's peak RSS",
        f"{'search':<16}{'peak':>12}{'time':>13}",
    ]
    for label, r in mem.items():
        if label != "process_peak_rss_bytes":
            lines.append(f"{label:<16}{r['peak_bytes'] / 2**20:>9.1f} MiB{_fmt_time(r['seconds']):>13}")
    for name, v in mem["process_peak_rss_bytes"].items():
        lines.append(f"process peak RSS, {name}: {v / 2**20:.0f} MiB")
    if "first_calls" in res:
        lines += ["", "First calls in a fresh process: the package ships its kernels compiled for the architecture's "
                  "baseline CPU (fresh install: those, numba's cache empty); without them numba compiles each on its "
                  "first call (nothing shipped, numba's cache empty: another Python, numba or architecture) and "
                  "caches it on disk (numba's cache: every later process); the steady state is the decision time above",
                  f"{'kernels':<16}" + "".join(f"{c:>30}" for c in FIRST_CALLS)]  # fmt: skip
        for label, r in res["first_calls"].items():
            lines.append(f"{label:<16}" + "".join(f"{_fmt_time(r[c]):>30}" for c in FIRST_CALLS))
    lines += [
        "",
        f"One 20-s paper simulation (orthogonal, seed 0, paper noise), median of {res['repeats']}, "
        "interleaved",
        f"{'method':<16}{'median':>13}{'/grid-32':>11}" + ("{:>10}".format("/ORCA") if orca else ""),
    ]
    for label, r in sorted(res["simulations"].items(), key=lambda kv: kv[1]["median"]):
        lines.append(
            f"{label:<16}{_fmt_time(r['median']):>13}{r['ratio_to_reference']:>11.4f}"
            + (f"{r['ratio_to_orca']:>10.2f}" if "ratio_to_orca" in r else "")
        )
    lines += [
        "",
        "Batch solving: solve_many against a loop of solve on the same encounters",
        f"{'configuration':<24}{'decisions':>10}{'batch /s':>12}{'loop /s':>12}{'speed-up':>10}",
    ]
    for label, r in res["batches"].items():
        lines.append(
            f"{label:<24}{r['decisions']:>10}{r['batch_per_second']:>12.0f}{r['loop_per_second']:>12.0f}"
            f"{r['speed_up']:>9.1f}x"
        )
    f = res.get("fleets")
    if f:
        o, s, j = f["one_robot"], f["fleet_step"], f["joint_20"]
        lines += [
            "",
            "Fleets: decision times beside ORCA (pyrvo) and the barrier certificates, on the same states",
            f"  one robot, {o['neighbours']} neighbours: decide {_fmt_time(o['decision']).strip()}, "
            "one ORCA agent-step "
            f"{_fmt_time(o['orca_agent_step']).strip()} ({o['ratio_to_orca']:.0f}x)",
            "    where it goes: " + ", ".join(f"{k} {_fmt_time(v).strip()}" for k, v in o["parts"].items()),
            f"  250 robots, one step (RVO2's circle at 100 s, {s['mean_neighbours']:.1f} neighbours each): decide_many "
            f"{_fmt_time(s['decide_many']).strip()}, pyrvo do_step {_fmt_time(s['pyrvo_do_step']).strip()} "
            f"({s['ratio_to_orca']:.1f}x); statuses {s['statuses']}",
            f"  joint program, 20 robots ({j['rows']} constrained pairs): solve_fleet/clarabel "
            f"{_fmt_time(j['solve_fleet_clarabel']).strip()}, its solver built anew as the QP's is (Clarabel "
            f"{_fmt_time(j['solver_time']).strip()}"
            + (f"; with the solver kept from the step before, {_fmt_time(j['solve_fleet_kept']).strip()}"
               if "solve_fleet_kept" in j else "")
            + f"), barrier QP/clarabel {_fmt_time(j['barrier_qp_clarabel']).strip()} ({j['ratio']:.2f}x)",
        ]  # fmt: skip
        c = f.get("controller")
        if c:
            lines.append(f"  Controller.step in a user's loop ({c['robots']} robots swapping on a circle, {c['steps']} "
                         "steps, each robot given its neighbours as observed), per robot and step, beside decide for "
                         "the same robot on the same state and one pyrvo agent-step:")  # fmt: skip
            for kin in ("holonomic", "unicycle"):
                k, t = c[kin], lambda x: _fmt_time(x).strip()  # noqa: E731
                lines.append(f"    {kin:<10} step {t(k['step'])}, decide {t(k['decide'])} "
                             f"({k['ratio_to_decide']:.2f}x), ORCA agent-step {t(k['orca_agent_step'])} "
                             f"({k['ratio_to_orca']:.0f}x)")  # fmt: skip
    e = (res.get("fleets") or {}).get("estimator")
    if e:
        lines.append(f"  a crowd step with each robot's Kalman trackers (circle of {e['robots']}, the paper's noise, "
                     f"{e['seeds']} seeds, the first {e['duration']:g} s), per agent-step with the perception: "
                     f"{_fmt_time(e['kalman']).strip()}, without them {_fmt_time(e['none']).strip()} "
                     f"({e['ratio']:.2f}x; noise-free {_fmt_time(e['noise_free']).strip()})")  # fmt: skip
    if "scaling" in res:
        sc = res["scaling"]
        lines += ["", f"Scaling: one crowd step against N at a fixed density ({sc['spacing']:g} m grid, 15 m neighbour "
                  "distance, 10 neighbours), CCA's decide_many beside pyrvo's do_step on the same states; fit t ~ N^b "
                  f"from N = 64: CCA b = {sc['exponents']['decide_many']:.2f}, pyrvo b = "
                  f"{sc['exponents']['pyrvo_do_step']:.2f}",
                  f"{'N':>6}{'decide_many':>14}{'per robot':>12}{'do_step':>12}{'per robot':>12}"
                  f"{'ratio':>8}"]  # fmt: skip
        for r in sc["rows"]:
            n = r["robots"]
            lines.append(f"{n:>6}{_fmt_time(r['decide_many']):>14}{_fmt_time(r['decide_many'] / n):>12}"
                         f"{_fmt_time(r['pyrvo_do_step']):>12}{_fmt_time(r['pyrvo_do_step'] / n):>12}"
                         f"{r['ratio']:>7.1f}x")  # fmt: skip
    lines += ["", "Targets"]
    for t in res["targets"]:
        miss = "" if t["met"] or t["ratio_to_limit"] is None else f" ({t['ratio_to_limit']:.3g} x the limit)"
        lines.append(f"  [{'met' if t['met'] else 'NOT MET'}] {t['target']}: {t['measured']:.4g} {t['unit']}{miss}")
    return "\n".join(lines)
