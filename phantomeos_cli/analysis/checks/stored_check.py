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


#: (dP/du)_rho / rho is at most this for the EOS that store P: gamma - 1 <= 2/3 for a gas (ieos 12, 20),
#: a + b = 2 for Tillotson's basalt defaults (its own aparam + bparam when larger)
DPDU_OVER_RHO = 2.0
C_COUR_DEFAULT = 0.3  # Phantom's default C_cour, where the header has none
ALLOWANCE_NAME = "2 C_cour (h/cs) |P divv| (dP/du/rho) / scale: the predictor's u change in one step"


def pressure_scale(cr) -> dict:
    """{'pressure': (name, rho cs^2)} for :meth:`StoredComparison.update`, when cs was recomputed."""
    res = cr.result
    if "sound_speed" not in res:
        return {}
    cs = np.asarray(res["sound_speed"], dtype=np.float64)
    return {"pressure": (SCALE_NAME, np.asarray(cr.density, dtype=np.float64) * cs * cs)}


def step_allowance(pl, cr, cols, scale) -> dict:
    """{'pressure': (name, per-particle allowance)}: how far one step's predicted u may move P.

    The stored P is P(rho, u_pred) with u_pred - u = dt (du/dt^n - du/dt^(n+1))/2, so |du| <= dt |du/dt|
    with dt <= C_cour h / cs (Courant) and du/dt ~ -(P/rho) divv (the PdV term), and |dP| =
    (dP/du)_rho |du|.  In units of the scale: 2 C_cour (h/cs) |P divv| (dP/du/rho) / scale (the 2
    doubling the bound for the step's artificial-viscosity heating).  Zero at t = 0 (Phantom's first
    force evaluation sees the dump's own u) and where the dump has no divv.
    """
    if not scale or "divv" not in cols or not pl.dump.header.get("time"):
        return {}
    res = cr.result
    cs = np.asarray(res["sound_speed"], dtype=np.float64)
    p = np.asarray(res["pressure"], dtype=np.float64)
    h = np.abs(cols["h"])
    ccour = float(pl.dump.header.get("C_cour", C_COUR_DEFAULT) or C_COUR_DEFAULT)
    g = DPDU_OVER_RHO
    if "aparam" in pl.params and "bparam" in pl.params:
        g = max(g, float(pl.params["aparam"]) + float(pl.params["bparam"]))
    with np.errstate(divide="ignore", invalid="ignore"):
        a = 2.0 * ccour * h / cs * np.abs(p * cols["divv"]) * g / np.maximum(np.abs(cr.stored["pressure"]),
                                                                            scale["pressure"][1])
    return {"pressure": (ALLOWANCE_NAME, np.where(np.isfinite(a), a, 0.0))}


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
