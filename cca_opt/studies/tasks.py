"""Picklable units of work for the executor, and the seeded encounter sets."""

from __future__ import annotations

import numpy as np

from ..exceptions import CCAError, ProblemError
from ..pair.encounter import Encounter, paper_encounter
from ..pair.sampling import random_encounter
from ..pair.solve import solve
from ..sim.scenario import PAPER_SCENARIOS


def paper_geometries(distances=(3.0, 5.0, 7.0), offsets=(-0.5, 0.0, 0.5)) -> list[tuple[str, Encounter]]:
    """The paper's three geometries at several distances and lateral offsets of B."""
    out = []
    for name, beta in PAPER_SCENARIOS.items():
        for d in distances:
            for off in offsets:
                e = paper_encounter(beta, distance=d)
                perp = np.array([-np.sin(beta), np.cos(beta)])
                out.append((f"{name}/d={d:g}/offset={off:+g}", e.replace(p_b=e.p_b + off * perp)))
    return out


def encounter_set(n_random: int, seed: int = 2004) -> list[tuple[str, Encounter]]:
    """``n_random`` seeded random encounters that predict a collision, then the paper's geometries."""
    rng = np.random.default_rng(seed)
    rand = [(f"random/{i}", random_encounter(rng, collision=True)) for i in range(n_random)]
    return rand + paper_geometries()


def solve_task(args) -> dict:
    """Solve one encounter; the answer (or the error) as plain values, no timing."""
    enc, method, backend, options = args
    try:
        sol = solve(enc, method, backend, **options)
    except CCAError as exc:
        return {"ok": False, "error": f"{type(exc).__name__}: {exc}"[:300]}
    ex = sol.extras
    return {
        "ok": True,
        "cost": sol.cost,
        "side": sol.side,
        "status": sol.status,
        "v_a": sol.v_a.tolist(),
        "v_b": sol.v_b.tolist(),
        "residual": sol.residuals(enc)["max"],
        "piece_values": ex.get("piece_values"),
        "stage1_value": ex.get("stage1_value"),
        "relative_velocity": sol.relative_velocity.tolist(),
        "certified": _certified(ex.get("certificate")),
    }


def _certified(cert) -> bool:
    """Whether a certificate shows a gap within its tolerance (DCCA: both stages)."""
    if cert is None:
        return False
    if "stage1" in cert:
        return all(cert[s]["gap"] <= cert[s]["tolerance"] for s in ("stage1", "stage2"))
    return cert["gap"] <= cert["tolerance"]


def sim_task(args: dict) -> dict:
    """Run one closed-loop simulation of a pair; its paper metrics.

    ``simulator="decision"``: the pair as a fleet of two, each robot running the decentralised
    decision (its safety rows included; :func:`cca_opt.sim.simulate_fleet`, method ``fcca``).
    """
    from ..sim import simulate

    a = dict(args)
    if a.pop("simulator", "pair") == "decision":
        from ..sim.simulate_fleet import simulate_fleet

        a.pop("method"), a.pop("backend"), a.pop("hysteresis", None)
        return simulate_fleet(a.pop("scenario"), "fcca", seed=a.pop("seed"), noise=a.pop("noise", 0.05),
                              kappa=a.pop("kappa", 0.0), estimator=a.pop("estimator", "none"),
                              risk=a.pop("risk", 0.0), **a.pop("options", {})).paper_metrics  # fmt: skip
    res = simulate(
        a.pop("scenario"),
        a.pop("method"),
        a.pop("backend"),
        seed=a.pop("seed"),
        noise=a.pop("noise", 0.05),
        kappa=a.pop("kappa", 0.0),
        hysteresis=a.pop("hysteresis", 0.0),
        estimator=a.pop("estimator", "none"),
        risk=a.pop("risk", 0.0),
        **a.pop("options", {}),
    )
    return res.metrics


def step_time(decision_time, robots: int) -> float:
    """A run's time of a whole step [s]: the median over its steps, the first one (the warm-up) left out.

    ``decision_time`` is each step's time per agent-step. The first step compiles the kernels and fills the caches of
    a fresh process (a tenth of a second against a millisecond), and one slow step elsewhere (a kernel compiled when
    it is first needed, the machine busy) moves a mean but not the median; a run of one step keeps that step.
    """
    t = np.asarray(decision_time, dtype=float)
    t = t[1:] if len(t) > 1 else t
    t = t[np.isfinite(t)]
    return float(np.median(t)) * robots if t.size else float("nan")


def fleet_task(args: dict) -> dict:
    """Run one fleet simulation; its metrics (and, with ``picture``, the trajectory's positions for a figure)."""
    from ..sim.simulate_fleet import simulate_fleet

    a = dict(args)
    picture = a.pop("picture", False)
    options = dict(a.pop("options", {}))
    roadmap = options.pop("roadmap", a.pop("roadmap", None))
    given = {"scenario": a.pop("scenario"), "method": a.pop("method"), "backend": a.pop("backend", "auto"),
             "seed": a.pop("seed", 0), "n": a.pop("n", None), "noise": a.pop("noise", 0.0),
             "sigma": a.pop("sigma", 0.0),
             "scenario_seed": a.pop("scenario_seed", None), "kappa": a.pop("kappa", 0.0),
             "estimator": a.pop("estimator", "none"), "risk": a.pop("risk", None)}  # fmt: skip
    if a:  # a field no simulation reads must not pass unnoticed (a sensor's sigma once did)
        raise ProblemError(f"fleet_task: unknown field(s) {', '.join(sorted(a))}")
    res = simulate_fleet(given.pop("scenario"), given.pop("method"), given.pop("backend"), roadmap=roadmap, **given,
                         **options)  # fmt: skip
    out = {"metrics": res.metrics, "scenario": res.scenario.name, "steps": res.metrics["steps"],
           "step_time_mean": float(np.nanmean(res.trajectory.decision_time)) * res.metrics["robots"],
           "step_time_median": step_time(res.trajectory.decision_time, res.metrics["robots"])}  # fmt: skip
    if picture:
        out["result"] = res
    return out
