"""Closed-loop simulation of the paper's decentralised two-robot experiments (``formulations/model.md`` §6).

``simulate(scenario, method, backend, seed, noise=0.05, **options)`` runs one
encounter; every robot decides alone from its own noisy perception.
"""

from .scenario import PAPER_SCENARIOS, Scenario, get_scenario
from .simulate import METRIC_KEYS, SimResult, Trajectory, simulate

__all__ = [
    "METRIC_KEYS",
    "PAPER_SCENARIOS",
    "Scenario",
    "SimResult",
    "Trajectory",
    "get_scenario",
    "simulate",
]
