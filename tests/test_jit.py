"""The kernels shipped compiled (cca_opt/_jit.py): current with the sources, loaded without a compile, bit-exact."""

import ast
import importlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cca_opt import _jit

MANIFEST = json.loads(_jit.MANIFEST.read_text())


def _kernels_in_sources():
    """Every kernel of :data:`_jit.KERNEL_MODULES` called as a kernel (not inlined): ``(module, name, line)``."""
    out = []
    for name in _jit.KERNEL_MODULES:
        path = Path(_jit.__file__).parent / name
        module = importlib.import_module("cca_opt." + name[:-3].replace("/", "."))
        for node in ast.parse(path.read_text()).body:
            if not isinstance(node, ast.FunctionDef):
                continue
            for d in node.decorator_list:
                if isinstance(d, ast.Call) and getattr(d.func, "id", None) == "kernel":
                    if not any(k.arg == "inline" for k in d.keywords):
                        out.append((module, node.name, min(x.lineno for x in node.decorator_list)))
    return out


STALE = "the shipped kernels are stale: run `python -m cca_opt._jit` and commit cca_opt/_compiled"


def test_the_shipped_kernels_are_built_from_the_sources_as_they_are():
    assert MANIFEST["sources"] == _jit.source_stamp(), STALE
    kernels = _kernels_in_sources()
    shipped = {k.rsplit(".py", 1)[0] for k in MANIFEST["kernels"]}
    assert shipped == {f"{Path(m.__file__).stem}.{name}-{line}" for m, name, line in kernels}, STALE
    assert {f.name for f in _jit.SHIPPED.glob("*.nb[ic]")} == set(MANIFEST["files"])
    assert MANIFEST["cpu"] == list(_jit.PORTABLE)
    if _jit.loadable_here()[0]:  # each kernel's entries intact, of its stamp and of this numba
        assert all(getattr(m, name)._cache.shipped_current() for m, name, _ in kernels), STALE


def test_a_constant_from_another_file_is_in_the_stamp(monkeypatch):
    """``choose_all`` compiles in ``SAFE_TOL`` (from tolerances.py, which no stamped source holds)."""
    from cca_opt import tolerances
    from cca_opt.pair import _dual_kernel

    assert ("pair/_dual_kernel.py", "SAFE_TOL", repr(tolerances.SAFE_TOL)) in _jit.imported_constants()
    before = _jit.source_stamp()
    monkeypatch.setattr(tolerances, "SAFE_TOL", 1e-3)
    after = _jit.source_stamp()
    assert after != before
    if _jit.loadable_here()[0]:  # the shipped code holds the old value: read under the old stamp only
        fn = _dual_kernel.choose_all.py_func
        assert _jit._CACHE(fn).shipped_current()
        monkeypatch.setattr(_jit, "_STAMP", after)
        assert not _jit._CACHE(fn).shipped_current()


def test_a_damaged_shipped_file_is_not_read(tmp_path, monkeypatch):
    from numba import config

    from cca_opt.fleet import _kernels

    if not _jit.loadable_here()[0]:
        pytest.skip("the shipped kernels are not loadable here")
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba"))  # numba's own cache: empty
    copy = tmp_path / "shipped"
    shutil.copytree(_jit.SHIPPED, copy)
    monkeypatch.setattr(_jit, "SHIPPED", copy)
    disp = _kernels._nearest  # compiled at import, for its one signature
    sig = disp.nopython_signatures[0]  # as the decorator gave it (with its return type): the cache key
    intact = _jit._CACHE(disp.py_func)
    assert intact.shipped_intact and intact.load_overload(sig, disp.targetctx) is not None
    data = next(copy.glob(f"{intact._impl.filename_base}.*.nbc"))
    raw = bytearray(data.read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # one byte of the machine code's pickle
    data.write_bytes(bytes(raw))
    damaged = _jit._CACHE(disp.py_func)
    assert not damaged.shipped_intact and damaged.load_overload(sig, disp.targetctx) is None  # compiled instead


#: A fresh process's first calls: a pair decision, a batch, a crowd step, a Controller with the trackers, two
#: crowd runs (a doorway, the paper's noise with the trackers) and a batch of pairs; then the kernels numba
#: compiled on the way, and the digest of every kernel's numbers.
_FIRST_CALLS = """
import dataclasses, hashlib
import numpy as np, cca_opt
from cca_opt import _jit
from cca_opt.pair.sampling import random_encounter
from cca_opt.sim.fleet_scenarios import get_fleet_scenario
from cca_opt.sim.simulate_fleet import simulate_fleet
from cca_opt.fleet.decision import decide_many
compiled = _jit.count_compiles()
e = random_encounter(np.random.default_rng(0), collision=True)
cca_opt.solve(e, "fcca", "dual")
cca_opt.solve_many([e, e], "fcca", "dual")
decide_many(get_fleet_scenario("circle", n=8).fleet)
c = cca_opt.Controller(radius=0.5, v_max=1.0, dt=0.1, estimator="kalman", sigma=0.05)
c.step({"position": [0.0, 0.0], "velocity": [0.1, 0.0], "goal": [4.0, 0.0]},
       [{"position": [2.0, 0.1], "velocity": [-0.5, 0.0], "radius": 0.5, "id": 1}])
h = hashlib.sha256()
for name, kw in (("doorway", {}), ("circle", {"noise": 0.05, "estimator": "kalman"})):
    r = simulate_fleet(dataclasses.replace(get_fleet_scenario(name, n=8), duration=8.0), "fcca", "dual", **kw)
    h.update(r.trajectory.positions.tobytes())
encs = [random_encounter(np.random.default_rng(3), collision=True) for _ in range(50)]
for s in cca_opt.solve_many(encs, "fcca", "dual"):
    h.update(s.v_a.tobytes() + s.v_b.tobytes())
print(sorted(set(compiled)))
print(h.hexdigest())
"""


@pytest.fixture(scope="module")
def first_calls(tmp_path_factory):
    """:data:`_FIRST_CALLS` in fresh processes, numba's own cache empty: with the shipped kernels, and without."""
    ok, here = _jit.loadable_here()
    if not ok:
        pytest.skip(f"the shipped kernels are for {MANIFEST['python_tag']}, numba {MANIFEST['numba']}, "
                    f"{MANIFEST['triple']}; here {here}: numba compiles them")  # fmt: skip
    out = {}
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}  # this CPU's
    for shipped in ("1", "0"):
        env = {**base, "NUMBA_CACHE_DIR": str(tmp_path_factory.mktemp("numba")), "CCA_OPT_SHIPPED": shipped}
        res = subprocess.run([sys.executable, "-c", _FIRST_CALLS], env=env, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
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
