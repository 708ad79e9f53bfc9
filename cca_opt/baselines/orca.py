"""ORCA baseline through ``pyrvo`` (RVO2): one ORCA query per robot per step.

Each robot holds its own two-agent ORCA simulator: agent 0 is itself, at its true
position with its previous velocity, and agent 1 the other robot, at the perceived
position with its (known) previous velocity. Both agents prefer full speed along
their desired directions. One ``do_step`` gives the robot's new velocity; the
simulator's own positions are discarded and reset at the next step.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import BackendNotFound
from ..options import Option, check_all, nonnegative_or_none, positive_or_none
from ..pair.geometry import unit

#: RVO2's example parameters (its Circle and Blocks): the units of the fleet scenarios
#: (:mod:`cca_opt.sim.fleet_scenarios`) and the baselines' defaults.
RVO2 = {"radius": 1.5, "v_max": 2.0, "pref_speed": 1.0, "dt": 0.25, "neighbour_dist": 15.0, "max_neighbours": 10,
        "horizon": 10.0}  # fmt: skip


#: ORCA's tau for a pair (``simulate``) when its option ``time_horizon`` is None [s].
PAIR_TIME_HORIZON = 5.0

#: ORCA's options, their defaults and meaning: one table for the pair's ``simulate`` (the keys of
#: :data:`PAIR_KEYS`) and the fleet's ``simulate_fleet`` (:data:`FLEET_KEYS`). None takes the simulator's own.
ORCA_OPTIONS = {
    "time_horizon": Option(None, positive_or_none, "ORCA's tau [s]: how far ahead reciprocal collisions are "
                           f"avoided; None: {PAIR_TIME_HORIZON:g} s for a pair, the scenario's horizon for a fleet "
                           "(RVO2's examples)", "None or a number > 0"),
    "neighbor_dist": Option(None, positive_or_none, "neighbour distance [m] (a pair); None: the reaction radius",
                            "None or a number > 0"),
    "time_horizon_obst": Option(None, positive_or_none, "tau for the obstacles [s] (a fleet); None: time_horizon",
                                "None or a number > 0"),
    "perturbation": Option(None, nonnegative_or_none, "the largest random change of each preferred velocity [m/s] "
                           "(a fleet; RVO2's Blocks: 1e-4, against perfect symmetry); None: the scenario's",
                           "None or a number >= 0"),
}  # fmt: skip

#: The options of ``simulate(..., method="orca")`` and of ``simulate_fleet(..., method="orca")``.
PAIR_KEYS, FLEET_KEYS = ("time_horizon", "neighbor_dist"), ("time_horizon", "time_horizon_obst", "perturbation")


def check_options(options: dict, keys: tuple = PAIR_KEYS) -> dict:
    """ORCA's options of ``keys`` (the pair's by default) checked and completed with their defaults.

    A :class:`~cca_opt.ProblemError` names an unknown option and the allowed ones.
    """
    return check_all(options, {k: ORCA_OPTIONS[k] for k in keys}, "method 'orca'")


def load_pyrvo():
    """The ``pyrvo`` module (RVO2), or :class:`BackendNotFound` with the install line."""
    try:
        import pyrvo
    except ImportError as exc:
        raise BackendNotFound("method 'orca' needs pyrvo: pip install 'cca_opt[peer]'") from exc
    return pyrvo


class OrcaRobot:
    """The ORCA controller of one robot."""

    def __init__(self, scenario, index: int, time_horizon: float | None, neighbor_dist: float | None):
        pyrvo = load_pyrvo()
        time_horizon = PAIR_TIME_HORIZON if time_horizon is None else time_horizon
        nd = scenario.reaction_radius if neighbor_dist is None else neighbor_dist
        self.i, self.j = index, 1 - index
        self.radius = float(scenario.radius[index])
        self.sim = pyrvo.RVOSimulator(
            scenario.dt,
            nd,
            1,
            time_horizon,
            time_horizon,
            float(scenario.radius[index]),
            float(scenario.v_max[index]),
        )
        self.sim.add_agent((0.0, 0.0))
        self.sim.add_agent((0.0, 1e3))
        self.sim.set_agent_max_speed(1, float(scenario.v_max[self.j]))
        self.sim.set_agent_radius(1, float(scenario.radius[self.j]))
        dirs = scenario.directions
        self.pref = [scenario.v_max[k] * unit(dirs[k], numpy=True) for k in (0, 1)]

    def query(self, p_self, v_self, p_other, v_other, extra_radius: float = 0.0) -> np.ndarray:
        """The new velocity of this robot."""
        sim = self.sim
        sim.set_agent_position(0, tuple(map(float, p_self)))
        sim.set_agent_position(1, tuple(map(float, p_other)))
        sim.set_agent_velocity(0, tuple(map(float, v_self)))
        sim.set_agent_velocity(1, tuple(map(float, v_other)))
        sim.set_agent_pref_velocity(0, tuple(map(float, self.pref[self.i])))
        sim.set_agent_pref_velocity(1, tuple(map(float, self.pref[self.j])))
        sim.set_agent_radius(0, self.radius + float(extra_radius))
        sim.do_step()
        vel = sim.get_agent_velocity(0)
        return np.array([vel.x, vel.y], dtype=float)


class OrcaFleet:
    """ORCA for a whole fleet through ``pyrvo``: one RVO2 simulator, its agents set from the fleet's state each step.

    The simulator's own positions are overwritten before each step, so that every method
    moves the robots by the same rule (``p += V dt``); obstacles go through
    ``add_obstacle`` and ``process_obstacles``.
    """

    def __init__(self, fleet, obstacles, dt: float, neighbor_dist: float, max_neighbors: int, time_horizon: float,
                 time_horizon_obst: float | None = None):  # fmt: skip
        pyrvo = load_pyrvo()
        t_obst = time_horizon if time_horizon_obst is None else time_horizon_obst
        self.sim = pyrvo.RVOSimulator(dt, neighbor_dist, max_neighbors, time_horizon, t_obst,
                                      float(fleet.radius[0]), float(fleet.v_max[0]))  # fmt: skip
        self.radius = [float(r) for r in fleet.radius]
        for i in range(len(fleet)):
            self.sim.add_agent(tuple(map(float, fleet.positions[i])))
            self.sim.set_agent_radius(i, float(fleet.radius[i]))
            self.sim.set_agent_max_speed(i, float(fleet.v_max[i]))
        for o in obstacles:
            # a disc as the 16-gon that holds it (RVO2 takes polygons)
            self.sim.add_obstacle([tuple(map(float, v)) for v in o.outline(16, outside=True)])
        if obstacles:
            self.sim.process_obstacles()

    def step(self, positions, velocities, preferred, grow: dict | None = None) -> np.ndarray:
        """Every agent's new velocity (N, 2); ``grow`` maps agents to radius inflations for this step only."""
        sim = self.sim
        for i, extra in (grow or {}).items():
            sim.set_agent_radius(i, self.radius[i] + extra)
        for i in range(len(positions)):
            sim.set_agent_position(i, (float(positions[i, 0]), float(positions[i, 1])))
            sim.set_agent_velocity(i, (float(velocities[i, 0]), float(velocities[i, 1])))
            sim.set_agent_pref_velocity(i, (float(preferred[i, 0]), float(preferred[i, 1])))
        sim.do_step()
        out = np.empty((len(positions), 2))
        for i in range(len(positions)):
            v = sim.get_agent_velocity(i)
            out[i] = (v.x, v.y)
        for i in grow or {}:
            sim.set_agent_radius(i, self.radius[i])
        return out
