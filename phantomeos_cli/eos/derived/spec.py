"""Which EOS give which derived quantity, what each needs, and how it is computed from an EOS result.

A derived quantity is evaluated after the EOS, from the outputs it shares with it (temperature,
pressure, mu): the EOS is asked for those outputs only when a derived quantity needs them, and no
second temperature solve is made (ieos 12's and 20's entropy is Phantom's ``entropy(rho, P, mu, 2)``
at the EOS's own T, the root its re-solve of T from P finds to 1e-15: see
:func:`.entropy.entropy_gasrad_at`).  The per-particle work runs in the compiled kernels of this
package, in one pass per quantity over the particles (not fused into the EOS kernels' own pass: see
docs/derived.md).

Everything here is driven by :data:`DERIVED` (name -> :class:`Derived`); the quantity table
(:mod:`phantomeos_cli.quantities`) holds their dimensions, aliases and labels.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...errors import MissingInputError, UnsupportedEOSError
from ..registry import EOSModel, EOSState
from .kinematic_names import KINEMATIC

# The modules that compute the quantities (and their compiled kernels, ieos 20's among them) are imported
# by :func:`evaluate` only, when a derived quantity is asked for: a recompute of P, cs and T loads none of
# them (about 20 ms of a fresh process; benchmarks/bench_startup.py counts the modules loaded).

if TYPE_CHECKING:
    from ...params import Params

#: eos.f90 module defaults used for Saha's composition when the EOS has no X, Z of its own
X_DEFAULT, Z_DEFAULT = 0.74, 0.02
#: ieos whose entropy includes radiation (ientropy 2); every other EOS with a temperature uses ientropy 1
IENTROPY_2 = frozenset({12, 20})
#: ieos with no entropy: ientropy 3 (MESA's own entropy table) is not built; no gas temperature/mu
NO_ENTROPY = {15: "the Helmholtz EOS has no mean molecular weight parameter for Phantom's entropy formula",
              16: "a nuclear EOS: Phantom's gas entropy formula does not apply",
              25: "a zero-temperature degenerate gas: no entropy",
              11: "no mean molecular weight (ieos 11 has polyk only)",
              23: "no temperature"}
#: gas EOS with a temperature that get the Saha fractions (not 20: it has its own fit)
NO_SAHA = {16: "a nuclear EOS", 25: "a zero-temperature degenerate gas", 9: "a neutron-star piecewise polytrope",
           11: "zero pressure", 23: "a solid (Tillotson)"}
BETA_RAD_EOS = frozenset({10, 12, 15, 20})

FLAG_LOGQ = ("logQ outside get_xion's tuned range -6 < logQ < -3.5 (logQ = max(-14, log10 rho) - 2 log10 T + 12): "
             "Phantom's fit evaluated as it is, values kept")
FLAG_ANNULUS = ("{q}: the particle's annulus holds fewer than 8 particles, or kappa^2 < 0 there (or R = 0); NaN")
FLAG_SAHA = "ionisation_fraction: singular Jacobian (Phantom stops: 'Error inverting matrix'); NaN"


@dataclass(frozen=True)
class Derived:
    name: str
    #: (model) -> None where the model gives it, else the reason it does not (words)
    unavailable: Callable[[EOSModel], str | None]
    #: EOS outputs it is computed from
    needs: tuple
    #: what it needs, in words (for list-eos/info and errors)
    needs_text: str
    #: the Phantom routine it follows
    phantom: str


def _has_mu(model: EOSModel) -> bool:
    return "mu" in model.yields or "mu" in model.param_names()


def _entropy_unavailable(m: EOSModel) -> str | None:
    if m.ieos in NO_ENTROPY:
        return NO_ENTROPY[m.ieos]
    if "temperature" not in m.yields or not _has_mu(m):
        return "no temperature and mean molecular weight"
    return None


def _saha_unavailable(m: EOSModel) -> str | None:
    if m.ieos == 20:
        return None
    if m.ieos in NO_SAHA:
        return NO_SAHA[m.ieos]
    if "temperature" not in m.yields:
        return "no temperature"
    return None


def _has_cs(m: EOSModel) -> str | None:
    return None if "sound_speed" in m.yields else "no sound speed"


def _only(ieos: frozenset | set, what: str) -> Callable[[EOSModel], str | None]:
    return lambda m: None if m.ieos in ieos else what


_FRACTION_PHANTOM = "ieos 20: ionization_mod::get_xion; other gas EOS: ionization_mod::ionisation_fraction (Saha)"

DERIVED: dict[str, Derived] = {d.name: d for d in (
    Derived("entropy", _entropy_unavailable, ("pressure",),
            "P and mu (T re-derived from P as Phantom does; ieos 12, 20: the EOS's T; ieos 10: rho, u, tables)",
            "eos::entropy (ientropy 1; 2 for ieos 12 and 20; 3, the MESA tables' at (rho, u), for ieos 10)"),
    Derived("x_H2", _only({20}, "only ieos 20's HORMONE fit has molecular hydrogen (get_xion)"), ("temperature",),
            "T (and X, Z)", "ionization_mod::get_xion: 1 - xion(1)"),
    Derived("x_HII", _saha_unavailable, ("temperature",), "T, X, Z", _FRACTION_PHANTOM),
    Derived("x_HeII", _saha_unavailable, ("temperature",), "T, X, Z", _FRACTION_PHANTOM),
    Derived("x_HeIII", _saha_unavailable, ("temperature",), "T, X, Z", _FRACTION_PHANTOM),
    Derived("e_rec", _only({20}, "recombination energy is ieos 20's (get_erec_components)"), ("temperature",),
            "T, X, Z, irecomb", "ionization_mod::get_erec_components, summed"),
    Derived("kappa_bar", _only({24}, "opacities come from ieos 24's Lombardi table"), ("temperature",),
            "the Lombardi table", "eos_stamatellos::getopac_opdep: kappaBar"),
    Derived("kappa_part", _only({24}, "opacities come from ieos 24's Lombardi table"), ("temperature",),
            "the Lombardi table", "eos_stamatellos::getopac_opdep: kappaPart"),
    Derived("sound_speed_exact", _only({20}, "only ieos 20 has the opt-in exact derivative mode"), ("temperature",),
            "T, X, Z, irecomb", "eos_gasradrec's cs, with exact (complex-step) derivatives of the same fit"),
    Derived("gamma_exact", _only({20}, "only ieos 20 has the opt-in exact derivative mode"), ("temperature",),
            "T, X, Z, irecomb", "cs_exact^2 rho/P (Phantom's gamma with exact derivatives)"),
    *(Derived(k, _has_cs, ("sound_speed",), "velocities and positions (from a dump: recompute, plot)", w)
      for k, w in (("mach", "|v - v_ref|/cs; v_ref the local circular velocity (disc) or the centre of mass"),
                   ("h_over_r", "cs/(Omega R), Omega from the particles in annuli (analysis_disc_stresses)"),
                   ("toomre_q", "cs kappa/(pi G Sigma), Sigma, kappa from annuli (analysis_disc_stresses)"))),
    Derived("beta_rad", _only(BETA_RAD_EOS, "only EOS with radiation pressure (ieos 10, 12, 15, 20) have beta_rad"),
            ("temperature", "pressure"), "T and P", "(a T^4/3)/P"),
)}

_FRACTIONS = ("x_H2", "x_HII", "x_HeII", "x_HeIII")


def unavailable(name: str, model: EOSModel) -> str | None:
    """None where ``model`` gives the derived quantity ``name``; else a one-line reason."""
    why = DERIVED[name].unavailable(model)
    if why is None:
        return None
    givers = [str(i) for i, m in _models().items() if DERIVED[name].unavailable(m) is None]
    return (f"ieos={model.ieos} ({model.name}) cannot give {name}: {why} (needs {DERIVED[name].needs_text}; "
            f"given by ieos {', '.join(givers)})")


def provided(model: EOSModel) -> tuple:
    """The derived quantities ``model`` gives, in table order."""
    return tuple(n for n in DERIVED if DERIVED[n].unavailable(model) is None)


def _models():
    from ..registry import all_models

    return all_models()


def base_needs(names: tuple, model: EOSModel | None = None) -> set:
    """EOS outputs the derived ``names`` are computed from (by ``model``, when given)."""
    need: set = set()
    for n in names:
        need.update(DERIVED[n].needs)
    if "entropy" in names:
        need.add("mu")  # used when the model yields it (else the parameter)
        if model is None or model.ieos in IENTROPY_2:
            need.add("temperature")  # ientropy 2 at the EOS's own T
    return need


_SAHA_FRACTIONS = ("x_HII", "x_HeII", "x_HeIII")


def take_composition(model: EOSModel, quantities: tuple, overrides: dict) -> dict:
    """For an EOS without X, Z of its own asked for Saha fractions: pop X, Z (or X_in, Z_in) from the
    ``--set`` overrides and return them as the fractions' composition {'X', 'Z'} ({} if none given)."""
    if not set(quantities) & set(_SAHA_FRACTIONS) or "X" in model.param_names() or "xh" in model.param_names():
        return {}
    comp = {}
    for key, names in (("X", ("X", "X_in")), ("Z", ("Z", "Z_in"))):
        for nm in names:
            if nm in overrides:
                raw = overrides.pop(nm)
                try:
                    comp[key] = float(str(raw).replace("d", "e").replace("D", "e"))
                except ValueError:
                    raise MissingInputError(f"--set {nm}={raw!r}: not a number; give e.g. {key}=0.7") from None
    X, Z = comp.get("X", X_DEFAULT), comp.get("Z", Z_DEFAULT)
    if comp and not (0.0 <= X <= 1.0 and 0.0 <= Z <= 1.0 - X):
        raise MissingInputError(f"composition X={X}, Z={Z}: need 0 <= X <= 1 and 0 <= Z <= 1 - X")
    return comp


def _mesa_entropy(model: EOSModel, state: EOSState, p: Params, rho_cgs: np.ndarray) -> np.ndarray:
    """ieos 10's entropy: Phantom's ``entropy(rho, P, mu, 3, eint_in=u)``, the tables' column 9 at the
    particle's (rho, u) (:func:`phantomeos_cli.eos.mesa.model.entropy_cgs`), erg g^-1 K^-1."""
    from ..mesa import model as mesa

    X = mesa._scalar_composition(p.X, "X")
    Z = mesa._scalar_composition(p.Z, "Z")
    u_cgs = np.asarray(state.u, dtype=float) * state.units.unit_ergg
    return mesa.entropy_cgs(mesa.find_table_dir(state.extra.get("tables")), X, Z, rho_cgs, u_cgs)


def _per_particle(p, name: str, n: int):
    return np.broadcast_to(np.asarray(p.values[name], dtype=float), (n,)) if name in p.values else None


def composition(model: EOSModel, state: EOSState, p: Params, n: int) -> tuple[np.ndarray, np.ndarray, str | None]:
    """(X, Y, warning or None) for the fractions: the EOS's own X, Z; else compute(composition={'X', 'Z'});
    (``--set X=... Z=...`` on the command line, see :func:`take_composition`); else Phantom's module defaults
    X_in = 0.74, Z_in = 0.02 (said in a warning)."""
    X = _per_particle(p, "X", n)
    Z = _per_particle(p, "Z", n)
    if X is None and "xh" in p.values and "xhe" in p.values:  # Helmholtz (ieos 15): H and He mass fractions
        X = _per_particle(p, "xh", n)
        Z = (1.0 - X) - _per_particle(p, "xhe", n)
    note = None
    if X is None or Z is None:
        comp = state.extra.get("composition") or {}
        if "X" in comp or "Z" in comp:
            X = np.broadcast_to(np.asarray(comp.get("X", X_DEFAULT), dtype=float), (n,))
            Z = np.broadcast_to(np.asarray(comp.get("Z", Z_DEFAULT), dtype=float), (n,))
        else:
            X = np.full(n, X_DEFAULT)
            Z = np.full(n, Z_DEFAULT)
            note = (f"ieos={model.ieos}: ionisation fractions with Phantom's default composition X = {X_DEFAULT}, "
                    f"Z = {Z_DEFAULT} (eos.f90 X_in, Z_in); give the run's own with --set X=... --set Z=... "
                    f"(compute(composition={{'X': ..., 'Z': ...}}))")
    return X, (1.0 - X) - Z, note


def evaluate(names: tuple, model: EOSModel, state: EOSState, p: Params, out: dict, raw: dict,
             rho: np.ndarray) -> tuple:
    """{name: array} of the derived ``names`` (code units; fractions dimensionless; opacities cm^2/g), the
    flags {reason: mask} they add and warnings, from the EOS outputs ``out`` (code units) and the model's
    raw result."""
    from . import entropy as _entropy
    from . import exact20 as _exact20
    from . import kinematics as _kinematics
    from . import radiation as _radiation
    from . import saha as _saha
    from . import xion as _xion

    units = state.units
    n = rho.shape[0]
    res: dict = {}
    flags: dict = {}
    warns: list = []
    rho_cgs = rho * units.unit_density
    if "entropy" in names:
        mu = out["mu"] if "mu" in model.yields else np.asarray(p.mu, dtype=float)
        with np.errstate(all="ignore"):
            if model.ieos == 10:  # ientropy 3: the MESA tables' entropy at (rho, u)
                s = _mesa_entropy(model, state, p, rho_cgs)
            elif model.ieos in IENTROPY_2:  # at the EOS's own T: no second solve (entropy.entropy_gasrad_at)
                s = _entropy.entropy_gasrad_at(rho_cgs, out["temperature"], mu)
            else:
                s = _entropy.entropy(rho_cgs, out["pressure"] * units.unit_pressure, mu, 1)
        res["entropy"] = s / units.unit_ergg
    fr = [q for q in _FRACTIONS + ("e_rec",) if q in names]
    if fr:
        T = out["temperature"]
        X, Y, note = composition(model, state, p, n)
        if note and model.ieos != 20:
            warns.append(note)
        with np.errstate(all="ignore"):
            if model.ieos == 20:
                x = _xion.xion(rho_cgs, T, X, Y, int(p.irecomb), erec="e_rec" in names)
                lq = x["logQ"]
                bad = np.isfinite(lq) & ((lq <= _xion.LOGQ_VALID[0]) | (lq >= _xion.LOGQ_VALID[1]))
                if bad.any():
                    flags[FLAG_LOGQ] = bad
                if "e_rec" in names:
                    x["e_rec"] = x["e_rec"] / units.unit_ergg
            else:
                x = _saha.ionisation_fraction(rho_cgs, T, X, Y)
                sing = np.isnan(x["x_HII"]) & np.isfinite(T) & np.isfinite(rho_cgs)
                if sing.any():
                    flags[FLAG_SAHA] = sing
        for q in fr:
            res[q] = x[q]
    for q in ("kappa_bar", "kappa_part"):
        if q in names:
            if q not in raw:
                raise UnsupportedEOSError(f"ieos={model.ieos} ({model.name}) did not produce {q}")
            res[q] = np.asarray(raw[q], dtype=float)
    if "sound_speed_exact" in names or "gamma_exact" in names:
        X, Y, _ = composition(model, state, p, n)
        with np.errstate(all="ignore"):
            cs2, gam = _exact20.exact(rho_cgs, out["temperature"], X, Y, int(p.irecomb))
            if "sound_speed_exact" in names:
                res["sound_speed_exact"] = np.sqrt(cs2) / units.unit_velocity
        if "gamma_exact" in names:
            res["gamma_exact"] = gam
    kin = [q for q in KINEMATIC if q in names]
    if kin:
        ctx = state.extra.get("kinematics")
        if ctx is None:
            raise MissingInputError(f"{', '.join(kin)} need velocities and the whole disc (annuli of particles): "
                                    f"ask for them from a dump (phantom-eos recompute/plot, recompute_dump), "
                                    f"not compute()")
        res.update(_kinematics.evaluate(tuple(kin), ctx, state.extra["kinematics_xyz"],
                                        state.extra["kinematics_v"], out["sound_speed"]))
        if "mach" in kin:
            warns.append(ctx.v_ref_text)
        for q in kin:
            bad = ~np.isfinite(res[q]) & np.isfinite(out["sound_speed"])
            if bad.any():
                flags[FLAG_ANNULUS.format(q=q)] = bad
    if "beta_rad" in names:
        res["beta_rad"] = _radiation.beta_rad(out["temperature"], out["pressure"] * units.unit_pressure)
    return res, flags, warns


def markdown_table() -> list[str]:
    """The docs' table of derived quantities (docs/derived.md holds it; tests/test_derived.py checks it)."""
    from ...quantities import QUANTITIES
    from ...units import CGS_UNIT_NAMES, CODE_UNIT_TEXT

    rows = ["| name | meaning | units | as Phantom's | ieos | needs |", "|---|---|---|---|---|---|"]
    for n, d in DERIVED.items():
        q = QUANTITIES[n]
        ie = ", ".join(str(i) for i, m in _models().items() if d.unavailable(m) is None)
        unit = ("dimensionless" if q.dimension == "dimensionless" else "cm^2/g" if q.dimension == "opacity"
                else f"{CODE_UNIT_TEXT[q.dimension]}; {CGS_UNIT_NAMES[q.dimension]} in cgs")
        rows.append(f"| `{n}` | {q.label} | {unit} | {d.phantom} | {ie} | {d.needs_text} |")
    return rows
