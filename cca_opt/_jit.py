"""The compiled kernels, shipped compiled: numba's machine code for a baseline CPU, in the package.

numba compiles a kernel on its first call, and caches the machine code on disk for later processes. On a
fresh install that cache is empty, and the first ``decide_many`` spends some 10 s compiling. :func:`kernel`
is ``numba.njit(cache=True)`` whose cache looks first in the package's own (:data:`SHIPPED`): the kernels
compiled ahead, for the architecture's baseline CPU (x86-64: SSE2, :data:`PORTABLE`, which runs on every
CPU of it), by ``python -m cca_opt._jit`` (:func:`build`). Then in numba's own cache, as before (compiled
here, for this CPU). Nothing is compiled twice, and a kernel that the shipped cache lacks (another Python,
numba or architecture, or a kernel edited since the cache was built) is compiled and cached as numba always
does. The shipped entries are keyed by the kernels' sources (:func:`source_stamp`, their contents: a fresh
install's files have new times, which numba's own stamp reads) and the plain values they import from the
package's other files (a tolerance, which numba compiles in as a constant), by the
Python bytecode, numba's version and the architecture; each file is read only if its hash is the one
:data:`MANIFEST` lists.

The baseline code does what the host's would, bit for bit: numba asks for no fused multiply-add and no
reordering of sums (no ``fastmath``), so the instructions a CPU adds change the speed, not the numbers
(``tests/test_jit.py``). ``CCA_OPT_SHIPPED=0`` in the environment reads numba's cache alone (the
benchmark's "nothing shipped" row, :func:`cca_opt.studies.bench.first_calls`).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numba
from numba import njit

#: The shipped cache: the kernels' machine code, with :data:`MANIFEST` saying what it was built for.
SHIPPED = Path(__file__).with_name("_compiled")
#: What the shipped cache was built for and from: Python, numba, the architecture, the sources' stamp.
MANIFEST = SHIPPED / "manifest.json"
#: The modules whose kernels are shipped (their sources make :func:`source_stamp`): a kernel inlines the
#: kernels it calls, across these files.
KERNEL_MODULES = ("pair/_dual_kernel.py", "fleet/_kernels.py", "fleet/_track_kernel.py")
#: The CPU the shipped code is compiled for, as numba names it (``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES``):
#: x86-64's baseline, which every x86-64 CPU runs.
PORTABLE = ("generic", "+64bit,+cmov,+cx8,+fxsr,+mmx,+sse,+sse2")
#: In :func:`build`'s process: compile every kernel afresh and save it to the shipped cache.
_BUILDING = "CCA_OPT_BUILD_SHIPPED"


def source_stamp() -> str:
    """The kernels' stamp: the contents of :data:`KERNEL_MODULES` (line ends as LF) and the plain values they import.

    numba compiles a module's global number in as a constant, and one imported from another file (a tolerance
    from ``cca_opt/tolerances.py``) is in no source read here: its value is (:func:`imported_constants`).
    """
    h = hashlib.sha256()
    root = Path(__file__).parent
    for name in KERNEL_MODULES:
        h.update(name.encode() + b"\0" + (root / name).read_bytes().replace(b"\r\n", b"\n"))
    h.update(repr(imported_constants()).encode())
    return h.hexdigest()


def _plain(v) -> bool:
    return isinstance(v, (bool, int, float, complex, str, bytes, type(None))) or (
        isinstance(v, tuple) and all(_plain(x) for x in v))  # fmt: skip


def imported_constants() -> list:
    """``(module, name, repr)`` of each plain value that a kernel module imports from the package's other modules."""
    import ast
    import importlib
    import importlib.util

    own = {"cca_opt." + m[:-3].replace("/", ".") for m in KERNEL_MODULES} | {__name__}
    out = []
    for name in KERNEL_MODULES:
        package = "cca_opt." + name.rsplit("/", 1)[0].replace("/", ".")
        for node in ast.parse((Path(__file__).parent / name).read_text()).body:
            if not isinstance(node, ast.ImportFrom):
                continue
            source = importlib.util.resolve_name("." * node.level + (node.module or ""), package)
            if not source.startswith("cca_opt") or source in own:
                continue
            module = importlib.import_module(source)
            for alias in node.names:
                value = getattr(module, alias.name, None)
                if _plain(value):
                    out.append((name, alias.name, repr(value)))
    return out


def _file_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _shipped_files() -> dict:
    """The shipped files' hashes as :data:`MANIFEST` lists them (empty without one)."""
    try:
        return json.loads(MANIFEST.read_text()).get("files", {})
    except (OSError, ValueError):
        return {}


def _shipped_enabled() -> bool:
    return os.environ.get("CCA_OPT_SHIPPED", "1") != "0"


def _cache_class():
    """The ``FunctionCache`` of numba, looking first in the shipped cache; None where this numba lacks its pieces."""
    try:
        from numba.core.caching import FunctionCache, IndexDataCacheFile
    except ImportError:  # another numba's layout: numba's own cache alone
        return None

    class ShippedFirst(FunctionCache):
        """numba's cache of one kernel, with the shipped cache looked up first.

        The shipped entries are read only when every file of the kernel is as :data:`MANIFEST` lists it (its
        hash), and only under the kernels' stamp (:func:`source_stamp`) and numba's version (numba's index).
        """

        def __init__(self, py_func):
            super().__init__(py_func)
            self._building = os.environ.get(_BUILDING) == "1"
            base = self._impl.filename_base
            self._shipped = IndexDataCacheFile(cache_path=str(SHIPPED), filename_base=base,
                                               source_stamp=_STAMP)  # fmt: skip
            listed = {k: v for k, v in _FILES.items() if k == f"{base}.nbi" or k.startswith(f"{base}.")}
            self.shipped_intact = (not self._building and f"{base}.nbi" in listed
                                   and all((SHIPPED / k).is_file() and _file_hash(SHIPPED / k) == v
                                           for k, v in listed.items()))  # fmt: skip

        def shipped_current(self) -> bool:
            """Whether the shipped entries are intact and of this kernel as it is (its stamp, this numba)."""
            return self.shipped_intact and bool(self._shipped._load_index())

        def _portable_key(self, sig, codegen):
            sig_, magic, hashes = self._index_key(sig, codegen)
            return sig_, (magic[0], *PORTABLE), hashes

        def load_overload(self, sig, target_context):
            if self._building or not self._enabled:  # compile afresh; or numba's cache turned off
                return None
            if self.shipped_intact and _shipped_enabled():
                target_context.refresh()
                try:
                    data = self._shipped.load(self._portable_key(sig, target_context.codegen()))
                    if data is not None:
                        return self._impl.rebuild(target_context, data)
                except Exception:  # noqa: BLE001 - an unreadable entry: numba's own cache, or a compile
                    pass
            return super().load_overload(sig, target_context)

        def save_overload(self, sig, data):
            if not self._building:
                return super().save_overload(sig, data)
            if tuple(data.codegen.magic_tuple()[1:]) != PORTABLE:
                raise RuntimeError(f"the shipped kernels must be compiled for {PORTABLE}, not "
                                   f"{data.codegen.magic_tuple()[1:]} (run python -m cca_opt._jit)")  # fmt: skip
            if self._impl.check_cachable(data):
                os.makedirs(SHIPPED, exist_ok=True)
                self._shipped.save(self._portable_key(sig, data.codegen), self._impl.reduce(data))

    return ShippedFirst


try:
    _STAMP = source_stamp()
    _FILES = _shipped_files()
    _CACHE = _cache_class()
except Exception:  # noqa: BLE001 - a source unreadable: numba's own cache alone
    _CACHE = None


def kernel(*signatures, **options):
    """``numba.njit(*signatures, cache=True, **options)``, its cache the shipped one first (the module's text)."""
    from numba.core import typeinfer
    from numba.core.dispatcher import Dispatcher

    def wrap(fn):
        disp = njit(cache=True, **options)(fn)
        if not isinstance(disp, Dispatcher):  # NUMBA_DISABLE_JIT: the plain function
            return disp
        if _CACHE is not None:
            try:
                disp._cache = _CACHE(fn)
            except Exception:  # noqa: BLE001 - another numba's internals: its own cache, as njit(cache=True)
                pass
        if signatures:  # as numba's eager compilation: these signatures, and no other
            with typeinfer.register_dispatcher(disp):
                for sig in signatures:
                    disp.compile(sig)
                disp.disable_compile()
        return disp

    return wrap


#: The calls that :func:`build` makes so that every kernel is compiled with each signature the package uses.
WORKLOAD = """
import dataclasses
import numpy as np, cca_opt
from cca_opt.pair.sampling import random_encounter
from cca_opt.sim.fleet_scenarios import get_fleet_scenario
from cca_opt.sim.simulate_fleet import simulate_fleet
rng = np.random.default_rng(0)
encs = [random_encounter(rng, collision=True) for _ in range(4)]
cca_opt.solve(encs[0], "fcca", "dual")
cca_opt.solve_many(encs, "fcca", "dual")
cca_opt.solve(encs[0], "scca", "analytic")
try:  # the certificate's bound, one program (an optional solver's backend)
    cca_opt.solve(encs[0], "fcca", "clarabel")
except cca_opt.BackendNotFound:
    pass
from cca_opt.pair.duality import dual_bound
from cca_opt.pair.geometry import choose_pieces
from cca_opt.fleet.robot_program import least_violation, project
z2, z1 = np.zeros((3, 2)), np.zeros(3)
dual_bound(z1 + 1, z1 + 1, z2, z2 + 1, z1 + 1, z1 + 1, z2 + [1.0, 0.0], z1, z1)
choose_pieces({"left": z1, "right": z1 + 1})
a, beta, on = np.zeros((2, 3, 2)) + [1.0, 0.0], np.ones((2, 3)), np.ones((2, 3), dtype=bool)
project(np.zeros((2, 2)), np.ones(2), a, beta, on)
least_violation(np.ones(2), a, beta, np.ones((2, 3)), on)
least_violation(np.ones(2), a, beta, np.ones((2, 3)), on, hard=on)
for name, n, kw in (("circle", 8, {}), ("doorway", 16, {}), ("blocks", None, {}), ("robotarium", 8, {}),
                    ("circle", 8, {"noise": 0.05, "estimator": "kalman"}), ("circle", 8, {"latency": 1}),
                    ("circle", 8, {"clocks": "unsynchronised"}), ("circle", 8, {"kinematics": "unicycle"})):
    sc = dataclasses.replace(get_fleet_scenario(name, n=n), duration=2.0)
    simulate_fleet(sc, "fcca", "dual", **kw)
c = cca_opt.Controller(radius=0.5, v_max=1.0, dt=0.1, kinematics="unicycle", omega_max=2.0)
c.step({"position": [0.0, 0.0], "velocity": [0.1, 0.0], "heading": 0.0, "goal": [4.0, 0.0]},
       [{"position": [2.0, 0.1], "velocity": [-0.5, 0.0], "radius": 0.5, "id": 1}])
"""


def build() -> dict:
    """Compile every kernel for :data:`PORTABLE` into :data:`SHIPPED`, afresh, and write :data:`MANIFEST`."""
    for f in SHIPPED.glob("*"):
        f.unlink()
    env = {**os.environ, "NUMBA_CPU_NAME": PORTABLE[0], "NUMBA_CPU_FEATURES": PORTABLE[1], _BUILDING: "1"}
    subprocess.run([sys.executable, "-c", WORKLOAD], env=env, check=True)
    manifest = built_for()
    MANIFEST.write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def built_for() -> dict:
    """What a shipped cache built here and now is for: Python, numba, the architecture, the sources' stamp."""
    import llvmlite.binding as ll

    return {"python": platform.python_version(), "python_tag": f"py{sys.version_info[0]}{sys.version_info[1]}",
            "numba": numba.__version__, "triple": ll.get_process_triple(), "cpu": list(PORTABLE),
            "sources": source_stamp(), "kernels": sorted(f.name for f in SHIPPED.glob("*.nbi")),
            "files": {f.name: _file_hash(f) for f in sorted(SHIPPED.glob("*.nb[ic]"))}}  # fmt: skip


def loadable_here() -> tuple[bool, dict]:
    """Whether the shipped cache is for this Python, numba and architecture (as :data:`MANIFEST` says), and these."""
    import llvmlite.binding as ll

    here = {"python_tag": f"py{sys.version_info[0]}{sys.version_info[1]}", "numba": numba.__version__,
            "triple": ll.get_process_triple()}  # fmt: skip
    try:
        built = json.loads(MANIFEST.read_text())
    except (OSError, ValueError):
        return False, here
    return all(built.get(k) == v for k, v in here.items()), here


def count_compiles() -> list:
    """A list to which every compile numba makes in this process from now on appends its function's name."""
    from numba.core import event

    names: list = []

    class Count(event.Listener):
        def on_start(self, ev):
            names.append(ev.data["dispatcher"].py_func.__qualname__)

        def on_end(self, ev):
            pass

    event.register("numba:compile", Count())
    return names


if __name__ == "__main__":
    out = build()
    print(f"{len(out['kernels'])} kernels compiled for {out['cpu'][0]} {out['triple']} into {SHIPPED}")
