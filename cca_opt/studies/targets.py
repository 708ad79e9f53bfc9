"""One target judged against what was measured.

Shared by the benchmark, the crowd benchmark and the perception study.
"""

from __future__ import annotations

import operator

_OPS = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt, "==": operator.eq}


def judge(target: str, measured: float, unit: str, limit: float, op: str) -> dict:
    """One target: met when ``measured op limit``; ``by`` says how far off a missed one is."""
    met = bool(_OPS[op](measured, limit))
    by = None
    if not met and limit not in (0, 0.0):
        by = float(measured / limit)
    return {"target": target, "measured": float(measured), "unit": unit, "limit": float(limit), "op": op,
            "met": met, "ratio_to_limit": by}  # fmt: skip
