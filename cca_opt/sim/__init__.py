"""Closed-loop simulation: the paper's two-robot experiments and fleets (``formulations/model.md`` §6-§7).

``simulate(scenario, method, backend, seed, noise=0.05, **options)`` runs one
encounter, ``simulate_fleet(scenario, method, ...)`` one fleet scenario; every robot
decides alone from its own perception.
"""

from .scenario import PAPER_SCENARIOS, Scenario, get_scenario
from .simulate import METRIC_KEYS, SimResult, Trajectory, simulate
from .simulate_fleet import FleetSimResult, simulate_fleet

__all__ = [
    "FleetSimResult",
    "METRIC_KEYS",
    "PAPER_SCENARIOS",
    "Scenario",
    "SimResult",
    "Trajectory",
    "get_scenario",
    "simulate",
    "simulate_fleet",
]
