"""``stored``: the pressure and temperature Phantom stored, against the recomputed ones.

When are they Phantom's EOS of the dump's own state?  Phantom writes ``eos_vars(igasP)`` and
``eos_vars(itemp)`` (readwrite_dumps.f90) as last set by cons2prim, which runs inside each force
evaluation (deriv).  In the leapfrog step that evaluation sees the new positions (so the density of
the dump's h) but the *predicted* u; the corrector then changes u, and the dump holds the corrected u.
So at t = 0 (the initial derivs) the stored values are the EOS of the dump's state up to the float32
h (~1e-6); later the pressure differs by (dP/du)_rho rho |u_pred - u| ~ rho cs^2 |du|/u: small against
the pressure scale rho cs^2, not against P itself where P crosses zero (Tillotson's tension).

So the pressure is compared on the scale max(|P_stored|, rho cs^2) (cs recomputed), the temperature
on |T_stored|; one tolerance, :data:`~phantomeos_cli.analysis.stored.STORED_RTOL`, for both.
"""
from __future__ import annotations

import numpy as np

from .report import FAIL, NA, PASS, Check

SCALE_NAME = "rho cs^2"


def pressure_scale(cr) -> dict:
    """{'pressure': (name, rho cs^2)} for :meth:`StoredComparison.update`, when cs was recomputed."""
    res = cr.result
    if "sound_speed" not in res:
        return {}
    cs = np.asarray(res["sound_speed"], dtype=np.float64)
    return {"pressure": (SCALE_NAME, np.asarray(cr.density, dtype=np.float64) * cs * cs)}


def stored_check(acc, suspects: str) -> Check:
    from ..stored import EXPECTED_WHY, STORED_RTOL

    if not acc.has_stored:
        return Check("stored", NA, "the dump stores no pressure or temperature", {})
    rep = acc.stored.report()
    over = {q: r["n_over"] for q, r in rep.items() if r["n_over"]}
    diffs = ", ".join(f"{q} {r['max_rel_diff']:.2g}" + (f" (on {r['scale']})" if "scale" in r else "")
                      for q, r in rep.items())
    if over:
        return Check("stored", FAIL, f"stored vs recomputed max diff {diffs}; " + ", ".join(
            f"{n} {q}" for q, n in over.items()) + f" over {STORED_RTOL:g}: check {suspects}", rep)
    return Check("stored", PASS, f"stored vs recomputed max diff {diffs} (within {STORED_RTOL:g}; "
                 f"expected: {EXPECTED_WHY})", rep)
