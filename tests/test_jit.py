"""The kernels shipped compiled (cca_opt/_jit.py): current with the sources, loaded without a compile, bit-exact."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest

from cca_opt import _jit

MANIFEST = json.loads(_jit.MANIFEST.read_text())


def _kernels_in_sources():
    """Every kernel of :data:`_jit.KERNEL_MODULES` that is called as a kernel (not inlined into its callers)."""
    out = set()
    for name in _jit.KERNEL_MODULES:
        path = Path(_jit.__file__).parent / name
        for node in ast.parse(path.read_text()).body:
            if not isinstance(node, ast.FunctionDef):
                continue
            for d in node.decorator_list:
                if isinstance(d, ast.Call) and getattr(d.func, "id", None) == "kernel":
                    inline = any(k.arg == "inline" for k in d.keywords)
                    if not inline:
                        out.add(f"{path.stem}.{node.name}-{min(x.lineno for x in node.decorator_list)}")
    return out


def test_the_shipped_kernels_are_built_from_the_sources_as_they_are():
    stale = "the shipped kernels are stale: run `python -m cca_opt._jit` and commit cca_opt/_compiled"
    assert MANIFEST["sources"] == _jit.source_stamp(), stale
    shipped = {k.rsplit(".py", 1)[0] for k in MANIFEST["kernels"]}
    assert shipped == _kernels_in_sources(), stale
    assert {f.name for f in _jit.SHIPPED.glob("*.nbi")} == set(MANIFEST["kernels"])
    assert MANIFEST["cpu"] == list(_jit.PORTABLE)


def _loadable_here():
    import llvmlite.binding as ll

    here = {"python_tag": f"py{sys.version_info[0]}{sys.version_info[1]}", "numba": numba.__version__,
            "triple": ll.get_process_triple()}  # fmt: skip
    return all(MANIFEST[k] == v for k, v in here.items()), here


#: A fresh process's first calls, counting numba's compiles: a pair decision, a batch, a crowd step, a Controller
#: with the trackers; then the digest of every kernel's numbers on two crowd runs (a doorway, the paper's noise
#: with the trackers) and a batch of pairs.
_FIRST_CALLS = """
import dataclasses, hashlib
import numpy as np, cca_opt
from numba.core import event
from cca_opt.pair.sampling import random_encounter
from cca_opt.sim.fleet_scenarios import get_fleet_scenario
from cca_opt.sim.simulate_fleet import simulate_fleet
from cca_opt.fleet.decision import decide_many
compiled = []
class Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Count())
e = random_encounter(np.random.default_rng(0), collision=True)
cca_opt.solve(e, "fcca", "dual")
cca_opt.solve_many([e, e], "fcca", "dual")
decide_many(get_fleet_scenario("circle", n=8).fleet)
c = cca_opt.Controller(radius=0.5, v_max=1.0, dt=0.1, estimator="kalman", sigma=0.05)
c.step({"position": [0.0, 0.0], "velocity": [0.1, 0.0], "goal": [4.0, 0.0]},
       [{"position": [2.0, 0.1], "velocity": [-0.5, 0.0], "radius": 0.5, "id": 1}])
print(sorted(set(compiled)))
h = hashlib.sha256()
for name, kw in (("doorway", {}), ("circle", {"noise": 0.05, "estimator": "kalman"})):
    r = simulate_fleet(dataclasses.replace(get_fleet_scenario(name, n=8), duration=8.0), "fcca", "dual", **kw)
    h.update(r.trajectory.positions.tobytes())
encs = [random_encounter(np.random.default_rng(3), collision=True) for _ in range(50)]
for s in cca_opt.solve_many(encs, "fcca", "dual"):
    h.update(s.v_a.tobytes() + s.v_b.tobytes())
print(h.hexdigest())
"""


@pytest.fixture(scope="module")
def first_calls(tmp_path_factory):
    """:data:`_FIRST_CALLS` in fresh processes, numba's own cache empty: with the shipped kernels, and without."""
    ok, here = _loadable_here()
    if not ok:
        pytest.skip(f"the shipped kernels are for {MANIFEST['python_tag']}, numba {MANIFEST['numba']}, "
                    f"{MANIFEST['triple']}; here {here}: numba compiles them")  # fmt: skip
    out = {}
    for shipped in ("1", "0"):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path_factory.mktemp("numba")), "CCA_OPT_SHIPPED": shipped}
        res = subprocess.run([sys.executable, "-c", _FIRST_CALLS], env=env, capture_output=True, text=True, check=True)
        lines = res.stdout.strip().split("\n")
        out[shipped] = {"compiled": lines[-2], "digest": lines[-1]}
    return out


@pytest.mark.xdist_group("jit")
def test_a_fresh_install_decides_without_compiling(first_calls):
    assert first_calls["1"]["compiled"] == "[]"
    # without the shipped kernels the same calls compile them: the count can fail
    assert "pair_programs" in first_calls["0"]["compiled"] and "observe_known" in first_calls["0"]["compiled"]


@pytest.mark.xdist_group("jit")
def test_the_shipped_code_computes_what_this_cpu_compiles_bit_for_bit(first_calls):
    """The baseline CPU's code against this CPU's own (numba's usual compile): the same bits."""
    assert first_calls["1"]["digest"] == first_calls["0"]["digest"]
