"""CCA as an IR-SIM behaviour (cca_opt.sim.irsim_behaviour): a swap in IR-SIM, judged by IR-SIM, beside its RVO."""

import os
import subprocess
import sys

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # headless
irsim = pytest.importorskip("irsim")
yaml = pytest.importorskip("yaml")

from cca_opt import ProblemError  # noqa: E402
from cca_opt.sim.irsim_behaviour import run_world, swap_world  # noqa: E402  (importing it registers 'cca')

N = 8


def _write(path, world):
    path.write_text(yaml.safe_dump(world))
    return path


def test_a_swap_in_irsim_with_cca_and_with_its_rvo_by_one_word_of_the_world(tmp_path):
    """Eight robots (four differential drive, four omnidirectional) swap across a circle in IR-SIM, judged by IR-SIM's
    own arrival and collision checks. Each runs its own Controller on what it observes (positions, velocities,
    headings, radii; not goals). With 'cca' all arrive and none collides; the same world with 'rvo' in its place
    (the behaviour's name, the only change) runs IR-SIM's RVO; and half of each in one world: the cca robots take
    the rvo ones as agents that keep their velocities."""
    cca = _write(tmp_path / "cca.yaml", swap_world(N, "cca"))
    out = run_world(cca)
    assert set(out["kinematics"]) == {"diff", "omni"}
    assert not out["collided"], (sorted(out["collided"]), out["least_gap"])
    assert np.isfinite(out["arrived"]).all(), out["arrived"]
    rvo = tmp_path / "rvo.yaml"
    rvo.write_text(cca.read_text().replace("name: cca", "name: rvo"))
    assert rvo.read_text() != cca.read_text()
    theirs = run_world(rvo)
    assert np.isfinite(theirs["arrived"]).all() and not theirs["collided"]  # IR-SIM's RVO also swaps this world
    both = run_world(_write(tmp_path / "both.yaml", swap_world(N, ["cca", "cca", "rvo", "rvo"])))
    assert not both["collided"] and np.isfinite(both["arrived"]).all()


def test_cca_robots_in_irsim_reach_goals_near_a_wall_past_static_obstacles(tmp_path):
    """Six robots swap past a rectangle and a disc (IR-SIM's static obstacles, taken as cca_opt obstacles) to goals
    0.8 m from a wall (a polyline): each unicycle's point sees a wall from its centre when that is roomier, so that
    it reaches a goal near the wall head on (from its point alone it stopped 0.3-0.4 m short); IR-SIM reports every
    robot home and none in collision."""
    world = swap_world(6, "cca")
    static = {"kinematics": {"name": "static"}}
    world["obstacle"] = [{"shape": {"name": "rectangle", "length": 1.0, "width": 0.6}, "state": [-2.0, -2.0, 0.4],
                          **static},
                         {"shape": {"name": "circle", "radius": 0.4}, "state": [2.0, 2.0, 0.0], **static},
                         {"shape": {"name": "linestring", "vertices": [[-4.8, 4.8], [-4.8, -4.26], [4.8, -4.26]]},
                          "state": [0.0, 0.0, 0.0], **static}]  # fmt: skip
    out = run_world(_write(tmp_path / "walls.yaml", world))
    assert not out["collided"] and np.isfinite(out["arrived"]).all(), (out["collided"], out["arrived"])


def test_a_robot_that_cannot_reverse_is_refused_by_name(tmp_path):
    world = swap_world(N, "cca")
    world["robot"][0]["vel_min"] = [0.0, -1.0]
    env = irsim.make(str(_write(tmp_path / "w.yaml", world)), display=False, log_level="ERROR")
    with pytest.raises(ProblemError, match="robot_0.*vel_min"):
        env.step()
    env.end(0)


def test_without_irsim_the_module_says_how_to_install_it():
    code = "import sys; sys.modules['irsim'] = None; import cca_opt.sim.irsim_behaviour"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode != 0
    assert "BackendNotFound" in out.stderr and "pip install 'cca_opt[irsim]'" in out.stderr
