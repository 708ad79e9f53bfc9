"""CCA and IR-SIM's own RVO in the same IR-SIM worlds, one word of the world apart (``formulations/unicycle.md``).

Swaps across a circle of 4 m, robots of 0.2 m at 1 m/s (differential drive at 2 rad/s; or differential drive
and omnidirectional in turn), with CCA, with RVO, and half of each in one world, judged by IR-SIM: arrivals
within 0.1 m, the robots it flags in collision, the makespan; and the least gap between two robots' circles.
Needs ``pip install 'cca_opt[irsim]'``.

Usage: python validation/irsim_swap.py [N ...]   (default 8 12 16)
"""

import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from cca_opt.sim.irsim_behaviour import run_world, swap_world  # noqa: E402


def main(sizes) -> None:
    print("| robots | N | behaviour | arrived | in collision | makespan [s] | least gap [mm] | ms per robot-step |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for kinds, label in ((("diff",), "diff"), (("diff", "omni"), "diff + omni")):
            for n in sizes:
                for behaviour in ("cca", "rvo", ("cca", "rvo")):  # and half of each, in turn round the circle
                    name = behaviour if isinstance(behaviour, str) else " + ".join(behaviour)
                    path = Path(tmp) / f"{label}_{n}_{name.replace(' + ', '_')}.yaml"
                    path.write_text(yaml.safe_dump(swap_world(n, behaviour, kinds)))
                    start = time.perf_counter()
                    out = run_world(path, steps=600)
                    wall = time.perf_counter() - start
                    arrived = out["arrived"]
                    steps = np.nanmax(np.where(np.isfinite(arrived), arrived, 60.0)) / 0.1
                    span = f"{arrived.max():.1f}" if np.isfinite(arrived).all() else "never"
                    print(f"| {label} | {n} | {name} | {int(np.isfinite(arrived).sum())}/{n} | "
                          f"{len(out['collided'])} | {span} | {1000 * out['least_gap']:.1f} | "
                          f"{1000 * wall / steps / n:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [8, 12, 16])
