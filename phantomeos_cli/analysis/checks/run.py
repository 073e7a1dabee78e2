"""Run-level checks: ``jump``, the T statistics of consecutive dumps of a run."""
from __future__ import annotations

import math

from .report import NA, PASS, WARN, Check

#: a warning when a T statistic changes by this factor (or more) between consecutive dumps
JUMP_FACTOR = 10.0
JUMP_STATISTICS = ("median", "mean_mass_weighted", "max")


def add_jump_checks(reports: list, factor: float = JUMP_FACTOR) -> None:
    """Add a 'jump' check to each dump of a run: its T statistics against the previous dump's (in
    time order), a warning where one changes by ``factor`` or more."""
    ok = [r for r in reports if r.error is None]
    ok.sort(key=lambda r: (r.time.get("code") if r.time.get("code") is not None else math.inf, r.dump.name))
    prev = None
    for r in ok:
        t = r.statistics.get("temperature")
        if t is None:
            r.checks.append(Check("jump", NA, "no temperature", {}))
            continue
        if prev is None:
            r.checks.append(Check("jump", NA, "first dump of the run (in time order)", {"factor": factor}))
            prev = r
            continue
        pt = prev.statistics["temperature"]
        ratios, big = {}, []
        for k in JUMP_STATISTICS:
            a, b = pt.get(k), t.get(k)
            if a is None or b is None or not (a > 0 and b > 0):
                ratios[k] = None
                continue
            ratios[k] = b / a
            if max(b / a, a / b) >= factor:
                big.append(f"T {k.replace('_', ' ')} {a:.4g} -> {b:.4g} K (x{b / a:.3g})")
        numbers = {"previous": prev.dump.name, "factor": factor, "ratios": ratios}
        if big:
            r.checks.append(Check("jump", WARN, f"since {prev.dump.name}: " + "; ".join(big)
                                  + f" (a factor {factor:g} or more)", numbers))
        else:
            shown = ", ".join(f"{k.replace('_', ' ')} x{v:.3g}" for k, v in ratios.items() if v is not None)
            r.checks.append(Check("jump", PASS, f"since {prev.dump.name}: T {shown} (under x{factor:g})", numbers))
        prev = r
