"""CCA as an IR-SIM behaviour (cca_opt.sim.irsim_behaviour): a swap in IR-SIM, judged by IR-SIM, beside its RVO."""

import os
import subprocess
import sys

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # headless
irsim = pytest.importorskip("irsim")
yaml = pytest.importorskip("yaml")

import cca_opt.sim.irsim_behaviour  # noqa: E402, F401  (registers 'cca')
from cca_opt import ProblemError  # noqa: E402

N, CIRCLE, RADIUS, STEP = 10, 4.0, 0.2, 0.1


def _swap_world(path, behaviours, vel_min=None):
    """N robots on a circle, differential drive and omnidirectional in turn, each to the opposite point."""
    th = np.linspace(0, 2 * np.pi, N, endpoint=False)
    robots = []
    for k in range(N):
        diff = k % 2 == 0
        x, y = CIRCLE * np.cos(th[k]), CIRCLE * np.sin(th[k])
        robots.append({"kinematics": {"name": "diff" if diff else "omni"},
                       "shape": {"name": "circle", "radius": RADIUS},
                       "state": [float(x), float(y), float(th[k] + np.pi)], "goal": [float(-x), float(-y), 0.0],
                       "vel_max": [1.0, 2.0] if diff else [1.0, 1.0],
                       "vel_min": vel_min or ([-1.0, -2.0] if diff else [-1.0, -1.0]),
                       "behavior": {"name": behaviours[k % len(behaviours)], "vxmax": 1.0, "vymax": 1.0},
                       "goal_threshold": 0.1, "arrive_mode": "position"})  # fmt: skip
    world = {"world": {"height": 10, "width": 10, "offset": [-5, -5], "step_time": STEP,
                       "collision_mode": "unobstructed"}, "robot": robots}  # fmt: skip
    path.write_text(yaml.safe_dump(world))
    return path


def _run(path, steps=300):
    """What IR-SIM reports: each robot's arrival time (inf: never), and the robots it ever flagged in collision."""
    env = irsim.make(str(path), display=False, log_level="ERROR")
    robots = env.robot_list
    arrived, collided = np.full(len(robots), np.inf), set()
    for k in range(steps):
        env.step()
        for i, r in enumerate(robots):
            if r.arrive and np.isinf(arrived[i]):
                arrived[i] = (k + 1) * STEP
            if r.collision:
                collided.add(r.name)
        if np.isfinite(arrived).all():
            break
    kinds = {r.kinematics for r in robots}
    env.end(0)
    return arrived, collided, kinds


def test_a_swap_in_irsim_with_cca_and_with_its_rvo_by_one_word_of_the_world(tmp_path):
    """Ten robots (five differential drive, five omnidirectional) swap across a circle in IR-SIM, judged by IR-SIM's
    own arrival and collision checks. Each runs its own Controller on what it observes (positions, velocities,
    headings, radii; not goals). With 'cca' all arrive and none collides; the same world with 'rvo' in its place
    (the behaviour's name, the only change) runs IR-SIM's RVO; and half of each in one world: the cca robots take
    the rvo ones as agents that keep their velocities."""
    cca = _swap_world(tmp_path / "cca.yaml", ["cca"])
    arrived, collided, kinds = _run(cca)
    assert kinds == {"diff", "omni"}
    assert not collided, sorted(collided)
    assert np.isfinite(arrived).all(), arrived
    rvo = tmp_path / "rvo.yaml"
    rvo.write_text(cca.read_text().replace("name: cca", "name: rvo"))
    assert rvo.read_text() != cca.read_text()
    arrived_rvo, collided_rvo, _ = _run(rvo)
    assert np.isfinite(arrived_rvo).all() and not collided_rvo  # IR-SIM's RVO also swaps this world
    mixed, collided_mixed, _ = _run(_swap_world(tmp_path / "mixed.yaml", ["cca", "cca", "rvo", "rvo"]))
    assert not collided_mixed and np.isfinite(mixed).all()


def test_a_robot_that_cannot_reverse_is_refused_by_name(tmp_path):
    env = irsim.make(str(_swap_world(tmp_path / "w.yaml", ["cca"], vel_min=[0.0, -1.0])), display=False,
                     log_level="ERROR")  # fmt: skip
    with pytest.raises(ProblemError, match="robot_0.*vel_min"):
        env.step()
    env.end(0)


def test_without_irsim_the_module_says_how_to_install_it():
    code = "import sys; sys.modules['irsim'] = None; import cca_opt.sim.irsim_behaviour"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode != 0
    assert "BackendNotFound" in out.stderr and "pip install 'cca_opt[irsim]'" in out.stderr
