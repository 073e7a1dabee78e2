"""Sanity check of a run's recomputed EOS values: :func:`check_dump` -> :class:`CheckReport`.

What is counted, per quantity (density, pressure, sound_speed, temperature, and gamma/mu where the
EOS yields them): NaN, +inf, -inf, negative and zero values; min/median/max over the finite values
(code units, T in K; cgs with ``system='cgs'``).  Also: particles at the cs_min floor for the locally
isothermal discs (the EOS whose registry entry names the floor: Phantom applies P/rho = max(P/rho, cs_min^2)),
particles the EOS flagged (Phantom fatal cases, unconverged solvers), and, when the dump stores
pressure or temperature, the worst relative difference stored vs recomputed (from
:mod:`phantomeos_cli.stored`, which also explains the differences expected from float32 h and
mid-step evaluation).

Verdict: ``OK``, or ``WARN`` with one reason per problem.  Reasons: NaN or inf in an output (the
"hard" problems), negative density/pressure/sound speed/temperature, flagged or unconverged
particles, stored values more than the stored tolerance away from recomputed ones, and the
pipeline's own warnings (no .in file found, header and .in disagree, ...).  Reaching the cs_min floor
and zero values are reported but are not problems by themselves (cs_min = 0 floors, zero-temperature
EOS).  :meth:`CheckReport.exit_status` maps the verdict to the CLI's exit code.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..quantities import QUANTITY_DIMENSIONS

#: outputs in which NaN/inf is a hard problem
OUTPUTS = ("pressure", "sound_speed", "temperature", "gamma", "mu")
#: quantities for which a negative value is suspicious
NON_NEGATIVE = ("density", "pressure", "sound_speed", "temperature")

EXIT_OK = 0
EXIT_HARD = 1  # NaN/inf in outputs under --strict, or a dump that cannot be checked
EXIT_WARN_STRICT = 3  # only warnings, under --strict


@dataclass
class QuantityCheck:
    """Counts and finite-value statistics of one quantity."""

    name: str
    units: str
    n: int
    n_nan: int
    n_posinf: int
    n_neginf: int
    n_negative: int
    n_zero: int
    min: float
    median: float
    max: float

    @property
    def n_nonfinite(self) -> int:
        return self.n_nan + self.n_posinf + self.n_neginf


@dataclass
class CheckReport:
    """Result of :func:`check_dump`; ``verdict`` is 'OK' or 'WARN' (``reasons`` says why)."""

    dump: Path
    ieos: int
    eos_name: str
    n_particles: int
    quantities: dict
    cs_min: float | None = None
    n_floor: int | None = None
    flags: dict = field(default_factory=dict)
    n_unconverged: int | None = None
    stored: dict = field(default_factory=dict)
    stored_line: str | None = None
    warnings: list = field(default_factory=list)
    reasons: list = field(default_factory=list)
    hard: list = field(default_factory=list)

    @property
    def verdict(self) -> str:
        return "WARN" if self.reasons else "OK"

    def exit_status(self, strict: bool = False) -> int:
        """0 for OK; 0 for WARN unless ``strict``; under ``strict`` 1 for NaN/inf in the outputs
        (hard problems) and 3 for other warnings."""
        if not strict or not self.reasons:
            return EXIT_OK
        return EXIT_HARD if self.hard else EXIT_WARN_STRICT

    def summary_line(self) -> str:
        head = f"{self.dump.name}: {self.verdict}"
        t = self.quantities.get("temperature")
        tpart = (f"; T {t.min:.4g} .. {t.max:.4g} K (median {t.median:.4g})"
                 if t is not None and np.isfinite(t.median) else "")
        line = f"{head}  ieos {self.ieos} ({self.eos_name}), {self.n_particles} particles{tpart}"
        if self.reasons:
            line += f"; {len(self.reasons)} warning(s): " + "; ".join(self.reasons)
        return line

    def detail_lines(self) -> list:
        out = [f"{self.dump}: ieos {self.ieos} ({self.eos_name}), {self.n_particles} particles"]
        w = max(len(n) for n in self.quantities) if self.quantities else 0
        for q in self.quantities.values():
            bad = (f"NaN {q.n_nan}, +inf {q.n_posinf}, -inf {q.n_neginf}, negative {q.n_negative}, "
                   f"zero {q.n_zero}")
            out.append(f"  {q.name:<{w}}  min {q.min:<11.5g} median {q.median:<11.5g} max {q.max:<11.5g}"
                       f"  {bad}  [{q.units}]")
        if self.n_floor is not None:
            frac = self.n_floor / self.n_particles if self.n_particles else 0.0
            out.append(f"  cs_min floor: {self.n_floor} particle(s) ({100 * frac:.3g}%) at P/rho = cs_min^2, "
                       f"cs_min = {self.cs_min:.6g} (code units)")
        out.append("  flagged: " + ("; ".join(f"{n} {r}" for r, n in self.flags.items()) if self.flags else "none"))
        if self.n_unconverged is not None:
            out.append(f"  unconverged: {self.n_unconverged}")
        if self.stored_line:
            out.append(f"  {self.stored_line}")
            for q, r in self.stored.items():
                out.append(f"    {q}: max rel diff {r['max_rel_diff']:.3g} at particle {r['worst_index']}, "
                           f"{r['n_over']} over {r['rtol']:g}, {r['n_compared']} compared, {r['n_skipped']} skipped")
        else:
            out.append("  stored pressure/temperature: none in the dump")
        for x in self.warnings:
            out.append(f"  warning: {x}")
        out.append(f"  verdict: {self.verdict}" + (" (" + "; ".join(self.reasons) + ")" if self.reasons else ""))
        return out


def _stats(name: str, arr: np.ndarray, units: str) -> QuantityCheck:
    a = np.asarray(arr, dtype=np.float64)
    fin = a[np.isfinite(a)]
    if fin.size:
        mn, md, mx = float(fin.min()), float(np.median(fin)), float(fin.max())
    else:
        mn = md = mx = float("nan")
    return QuantityCheck(name=name, units=units, n=int(a.size), n_nan=int(np.count_nonzero(np.isnan(a))),
                         n_posinf=int(np.count_nonzero(a == np.inf)), n_neginf=int(np.count_nonzero(a == -np.inf)),
                         n_negative=int(np.count_nonzero(a < 0)), n_zero=int(np.count_nonzero(a == 0)),
                         min=mn, median=md, max=mx)


def count_at_floor(dr) -> tuple[float | None, int | None]:
    """(floor, particles at it) for an EOS whose registry entry names a floor (cs_min of the locally
    isothermal discs); (None, None) otherwise.

    The models return cs = sqrt(P/rho) with P/rho = cs_min^2 exactly for floored particles, so the
    test is cs == sqrt(cs_min*cs_min) (exact); without cs, |P/rho - cs_min^2| <= 4 ulp."""
    floor = dr.model.floor
    if floor is None or floor not in dr.params.values:
        return None, None
    cs_min = float(dr.params.values[floor])
    floor2 = cs_min * cs_min
    if "sound_speed" in dr.result:
        return cs_min, int(np.count_nonzero(dr.result["sound_speed"] == np.sqrt(floor2)))
    if "pressure" in dr.result:
        with np.errstate(divide="ignore", invalid="ignore"):
            ponrho = dr.result["pressure"] / dr.density
        return cs_min, int(np.count_nonzero(np.abs(ponrho - floor2) <= 4 * np.spacing(floor2)))
    return cs_min, None


def check_dump(dr, *, system: str = "code") -> CheckReport:
    """Sanity-check a :class:`~phantomeos_cli.pipeline.DumpResult` (see the module docstring)."""
    from . import stored as stored_mod
    from ..units import dataset_units

    units = dr.dump.units
    cols = {"density": (dr.density, "density")}
    for q, arr in dr.result.items():
        cols[q] = (arr, QUANTITY_DIMENSIONS[q])
    qs = {}
    for name, (arr, dim) in cols.items():
        arr = np.asarray(arr, dtype=np.float64)
        if system == "cgs":
            arr = arr * units.cgs_factor(dim)
        qs[name] = _stats(name, arr, dataset_units(dim, units, system)[0])
    rep = CheckReport(dump=dr.dump.path, ieos=int(dr.ieos), eos_name=dr.model.name,
                      n_particles=int(np.asarray(dr.density).size), quantities=qs,
                      flags=dict(dr.result.flags), warnings=list(dr.warnings))
    rep.cs_min, rep.n_floor = count_at_floor(dr)
    if dr.result.converged is not None:
        rep.n_unconverged = int(np.count_nonzero(~np.asarray(dr.result.converged, dtype=bool)))

    # stored vs recomputed: recompute_dump already compared (DumpResult.stored); otherwise do it here
    st = getattr(dr, "stored", None)
    if not st and any(dr.dump.has(q) for q in stored_mod.STORED_QUANTITIES):
        st = stored_mod.compare_stored(dr.dump, dr.index, dr.result)
    rep.stored = dict(st or {})
    rep.stored_line = stored_mod.summary_line(rep.stored)

    for name in OUTPUTS:
        q = qs.get(name)
        if q is None:
            continue
        parts = [f"{n} {k}" for k, n in (("NaN", q.n_nan), ("+inf", q.n_posinf), ("-inf", q.n_neginf)) if n]
        if parts:
            rep.hard.append(f"{', '.join(parts)} {name}")
    rep.reasons.extend(rep.hard)
    for name in NON_NEGATIVE:
        q = qs.get(name)
        if q is not None and q.n_negative:
            rep.reasons.append(f"{q.n_negative} negative {name}")
    for reason, n in rep.flags.items():
        rep.reasons.append(f"{n} flagged: {reason}")
    if rep.n_unconverged and not any("converge" in r for r in rep.flags):
        rep.reasons.append(f"{rep.n_unconverged} unconverged")
    for q, r in rep.stored.items():
        if r["n_over"]:
            rep.reasons.append(f"stored {q} differs from recomputed by up to {r['max_rel_diff']:.3g} "
                               f"({r['n_over']} particle(s) over {r['rtol']:g})")
    rep.reasons.extend(rep.warnings)
    return rep
