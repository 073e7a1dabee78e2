"""Sanity checks of a run's recomputed EOS values: :func:`check_dump` -> :class:`DumpCheck`,
:func:`check_run` -> a list of them with the run-level test added.  docs/check.md explains every
check, its threshold and why, the exit statuses and the JSON schema (:data:`SCHEMA_VERSION`).

Each dump is evaluated chunk by chunk (:meth:`phantomeos_cli.pipeline.Plan.results`): memory stays
bounded for any N.  Statistics come from :class:`~phantomeos_cli.analysis.stats.RunningStats`, the
stored comparison from :class:`~phantomeos_cli.analysis.stored.StoredComparison`; positions are read
per chunk only where a check needs them (the locally isothermal law, flagged particles).

A check's status is ``pass``, ``warn``, ``fail`` or ``n/a``; a dump's status is the worst of its
checks, or ``error`` when it could not be read or evaluated.  The per-EOS facts (plausible
temperatures, the centre, the floor, the prescribed law) come from the registry.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .stats import RunningStats

SCHEMA = "phantom-eos-check"
SCHEMA_VERSION = 1

EXIT_OK = 0  #: every check passed (warnings allowed, unless --strict)
EXIT_FAILED = 1  #: a check failed (or, with --strict, warned)
EXIT_USAGE = 2  #: click's usage errors
EXIT_UNREADABLE = 3  #: a dump could not be read or evaluated (wins over EXIT_FAILED)

PASS, WARN, FAIL, NA, ERROR = "pass", "warn", "fail", "n/a", "error"
_RANK = {NA: 0, PASS: 0, WARN: 1, FAIL: 2, ERROR: 3}

#: outputs checked for NaN/inf and negative values, with density (the gas density the EOS used)
CHECKED = ("density", "pressure", "sound_speed", "temperature", "gamma", "mu")

#: the recomputed cs may differ from the prescribed law by round-off only (the law is evaluated by
#: an independent restatement of the formula in the family module): relative tolerance
LAW_RTOL = 1e-12
#: a warning when this fraction of the gas (or more) sits at the cs_min floor
FLOOR_WARN_FRACTION = 0.25
#: a warning when the fitted d ln cs / d ln R about the centre differs from -q by more than this
SLOPE_TOLERANCE = 0.1
#: a warning when the gas centre of mass is this many median radii (or more) from the EOS's centre
OFFSET_WARN = 0.25
#: run level: a warning when a T statistic changes by this factor (or more) between consecutive dumps
JUMP_FACTOR = 10.0


@dataclass
class Check:
    """One check: its name, status, one line of words, and the numbers behind it (JSON-ready)."""

    name: str
    status: str
    message: str
    numbers: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"name": self.name, "status": self.status, "message": self.message, "numbers": _clean(self.numbers)}


@dataclass
class DumpCheck:
    """Every check of one dump (see the module docstring)."""

    dump: Path
    error: str | None = None
    ieos: int | None = None
    eos_name: str | None = None
    n_gas: int = 0
    time: dict = field(default_factory=dict)
    time_text: str = ""
    units: dict = field(default_factory=dict)
    infile: str | None = None
    statistics: dict = field(default_factory=dict)  # {quantity: RunningStats.as_dict() + 'units'}
    checks: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def status(self) -> str:
        if self.error is not None:
            return ERROR
        worst = max((_RANK[c.status] for c in self.checks), default=0)
        return {0: PASS, 1: WARN, 2: FAIL}[worst]

    def check(self, name: str) -> Check | None:
        return next((c for c in self.checks if c.name == name), None)

    def problems(self) -> list[Check]:
        return [c for c in self.checks if c.status in (WARN, FAIL)]

    def exit_status(self, strict: bool = False) -> int:
        s = self.status
        if s == ERROR:
            return EXIT_UNREADABLE
        if s == FAIL or (strict and s == WARN):
            return EXIT_FAILED
        return EXIT_OK

    def as_dict(self) -> dict:
        return _clean({"schema_version": SCHEMA_VERSION, "dump": str(self.dump), "name": self.dump.name,
                       "status": self.status, "error": self.error, "ieos": self.ieos, "eos_name": self.eos_name,
                       "n_gas": self.n_gas, "time": self.time, "units": self.units, "infile": self.infile,
                       "statistics": self.statistics, "checks": [c.as_dict() for c in self.checks],
                       "warnings": list(self.warnings)})

    def summary_line(self) -> str:
        if self.error is not None:
            return f"{self.dump.name}: ERROR  {self.error}"
        t = self.statistics.get("temperature")
        tpart = (f"; T {t['min']:.4g} .. {t['max']:.4g} K (median {t['median']:.4g})"
                 if t and t.get("median") is not None else "")
        line = (f"{self.dump.name}: {self.status.upper()}  ieos {self.ieos} ({self.eos_name}), {self.n_gas} gas "
                f"particles, {self.time_text}{tpart}")
        probs = self.problems()
        if probs:
            line += "; " + "; ".join(f"{c.name} {c.status}: {c.message}" for c in probs)
        return line

    def detail_lines(self) -> list[str]:
        if self.error is not None:
            return [f"{self.dump}: ERROR  {self.error}"]
        out = [f"{self.dump}: ieos {self.ieos} ({self.eos_name}), {self.n_gas} gas particles, {self.time_text}"]
        w = max(len(q) for q in self.statistics) if self.statistics else 0
        for q, s in self.statistics.items():
            out.append(f"  {q:<{w}}  min {_g(s['min'])}  median {_g(s['median'])}  max {_g(s['max'])}  "
                       f"NaN {s['n_nan']}, +inf {s['n_posinf']}, -inf {s['n_neginf']}, negative {s['n_negative']}, "
                       f"zero {s['n_zero']}  [{s['units']}]")
        for c in self.checks:
            out.append(f"  [{c.status:>4}] {c.name}: {c.message}")
        out.append(f"  status: {self.status.upper()}")
        return out


def _g(x) -> str:
    return f"{x:<11.5g}" if isinstance(x, (int, float)) else f"{'-':<11}"


def _clean(x):
    """JSON-ready: numpy scalars to Python, NaN/inf to None, tuples to lists."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_clean(v) for v in x.tolist()]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, Path):
        return str(x)
    return x


# --------------------------------------------------------------------------------------- accumulation
class _Accumulator:
    """What the checks need, gathered chunk by chunk."""

    def __init__(self, pl, centre, sinks):
        from .geometry import has_law
        from .stored import StoredComparison

        self.pl = pl
        self.model = pl.model
        self.centre = np.asarray(centre.position, dtype=float)
        self.sinks = sinks
        self.stats = {}
        self.stored = StoredComparison()
        self.has_stored = bool(pl.stored_columns)
        self.flags: dict = {}
        self.law = has_law(pl.model)
        self.n = 0
        self.result_warnings: list = []
        # law check
        self.law_max_rel = 0.0
        self.law_worst = -1
        self.law_nonfinite = 0
        self.n_floor = 0
        self.reg = np.zeros(6)  # n, sx, sy, sxx, sxy, syy of (ln R, ln cs), off the floor
        self.com = np.zeros(4)  # sum m x, m y, m z, m
        self.radius = RunningStats()
        floor = pl.model.floor
        self.cs_min = float(pl.params.get(floor, 0.0)) if floor else None
        self.t_out = {"below": 0, "above": 0}

    def positions(self, cr) -> np.ndarray:
        chunk = next(self.pl.dump.chunks(["x", "y", "z"], cr.stop - cr.start, cr.start, cr.stop))
        return np.column_stack([np.asarray(chunk.columns[k], dtype=np.float64)[cr.rows] for k in "xyz"])

    def update(self, cr, t_range) -> None:
        from .geometry import law_cs2

        res = cr.result
        n = cr.n
        if n == 0:
            return
        self.n += n
        mass = cr.mass
        cols = {"density": cr.density, **{q: res[q] for q in CHECKED[1:] if q in res}}
        for q, v in cols.items():
            self.stats.setdefault(q, RunningStats()).update(v, mass)
        for w in res.warnings:
            if w not in self.result_warnings:
                self.result_warnings.append(w)
        if t_range is not None and "temperature" in res:
            t = np.asarray(res["temperature"], dtype=float)
            self.t_out["below"] += int(np.count_nonzero(t < t_range[0]))
            self.t_out["above"] += int(np.count_nonzero(t > t_range[1]))
        if cr.stored:
            self.stored.update(cr.stored, res, cr.index)
        xyz = None
        if self.law or res.flag_masks:
            xyz = self.positions(cr)
        for reason, m in res.flag_masks.items():
            if not np.any(m):
                continue
            d = xyz[m] - self.centre
            r = np.sqrt((d * d).sum(axis=1))
            idx = cr.index[m]
            f = self.flags.setdefault(reason, {"count": 0, "index_min": math.inf, "index_max": -math.inf,
                                               "radius_min": math.inf, "radius_max": -math.inf})
            f["count"] += int(np.count_nonzero(m))
            f["index_min"] = min(f["index_min"], int(idx.min()))
            f["index_max"] = max(f["index_max"], int(idx.max()))
            fin = r[np.isfinite(r)]
            if fin.size:
                f["radius_min"] = min(f["radius_min"], float(fin.min()))
                f["radius_max"] = max(f["radius_max"], float(fin.max()))
        if self.law and "sound_speed" in res:
            cs = np.asarray(res["sound_speed"], dtype=float)
            law = np.sqrt(law_cs2(self.model, xyz, self.sinks, self.pl.params))
            ok = np.isfinite(cs) & np.isfinite(law) & (law > 0)
            self.law_nonfinite += int(np.count_nonzero(np.isfinite(cs) != np.isfinite(law)))
            if ok.any():
                rel = np.abs(cs[ok] - law[ok]) / law[ok]
                k = int(np.argmax(rel))
                if rel[k] > self.law_max_rel:
                    self.law_max_rel, self.law_worst = float(rel[k]), int(cr.index[ok][k])
            floor2 = self.cs_min * self.cs_min
            at_floor = cs == np.sqrt(floor2)
            self.n_floor += int(np.count_nonzero(at_floor))
            d = xyz - self.centre
            R = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
            fit = ok & ~at_floor & (R > 0) & (cs > 0)
            if fit.any():
                lx, ly = np.log(R[fit]), np.log(cs[fit])
                self.reg += [lx.size, lx.sum(), ly.sum(), (lx * lx).sum(), (lx * ly).sum(), (ly * ly).sum()]
            fm = np.isfinite(xyz).all(axis=1)
            self.com[:3] += (xyz[fm] * np.broadcast_to(mass, (n,))[fm, None]).sum(axis=0)
            self.com[3] += float(np.broadcast_to(mass, (n,))[fm].sum())
            self.radius.update(np.sqrt((d * d).sum(axis=1)))


# ----------------------------------------------------------------------------------------- the checks
def _finite_check(acc) -> Check:
    counts = {}
    parts = []
    for q, s in acc.stats.items():
        nn = {"NaN": s.n_nan, "+inf": s.n_posinf, "-inf": s.n_neginf}
        counts[q] = {k: v for k, v in nn.items()}
        parts += [f"{v} {k} {q}" for k, v in nn.items() if v]
    if parts:
        return Check("finite", FAIL, ", ".join(parts), counts)
    return Check("finite", PASS, f"no NaN or inf in {', '.join(acc.stats)}", counts)


def _negative_check(acc) -> Check:
    yields_t = "temperature" in acc.model.yields
    numbers = {q: acc.stats[q].n_negative for q in ("density", "pressure", "sound_speed", "temperature")
               if q in acc.stats}
    hard = [f"{n} negative {q}" for q, n in numbers.items() if n and (q != "pressure" or yields_t)]
    soft = [f"{numbers['pressure']} negative pressure (tension: possible for an EOS of solids)"] \
        if numbers.get("pressure") and not yields_t else []
    if hard:
        return Check("negative", FAIL, "; ".join(hard + soft), numbers)
    if soft:
        return Check("negative", WARN, soft[0], numbers)
    return Check("negative", PASS, "no negative density, P, cs or T", numbers)


def _flag_check(acc, length) -> Check:
    if not acc.flags:
        return Check("flagged", PASS, "no particle flagged by the EOS", {"total": 0, "reasons": {}})
    parts = []
    for reason, f in acc.flags.items():
        r = (f"r = {f['radius_min'] * length.factor:.4g} .. {f['radius_max'] * length.factor:.4g} {length.name}"
             if math.isfinite(f["radius_min"]) else "r unknown")
        parts.append(f"{f['count']} {reason} (index {f['index_min']} .. {f['index_max']}, {r} from {acc.centre_label})")
    numbers = {"total": sum(f["count"] for f in acc.flags.values()), "radius_unit": "code units",
               "reasons": {k: dict(v) for k, v in acc.flags.items()}}
    return Check("flagged", WARN, "; ".join(parts), numbers)


def _temperature_check(acc, t_range, physical: bool) -> Check:
    model = acc.model
    if "temperature" not in acc.stats:
        return Check("temperature", NA, f"ieos {model.ieos} yields no temperature", {})
    s = acc.stats["temperature"]
    if t_range is None:
        return Check("temperature", NA, f"ieos {model.ieos} ({model.name}): no plausible range, T means nothing "
                     f"here (give --tmin/--tmax to test one)", {"min": s.min, "max": s.max})
    numbers = {"tmin": t_range[0], "tmax": t_range[1], "min": s.min if s.n_finite else None,
               "max": s.max if s.n_finite else None, "n_below": acc.t_out["below"], "n_above": acc.t_out["above"]}
    if not physical:
        return Check("temperature", NA, "not tested: the dump is in units of 1, where T means nothing", numbers)
    bad = acc.t_out["below"] + acc.t_out["above"]
    rng = f"[{t_range[0]:g}, {t_range[1]:g}] K"
    if bad:
        return Check("temperature", FAIL, f"{bad} particle(s) ({100 * bad / max(s.n, 1):.3g}%) outside {rng}: "
                     f"{acc.t_out['below']} below, {acc.t_out['above']} above (T {s.min:.4g} .. {s.max:.4g} K)",
                     numbers)
    return Check("temperature", PASS, f"T {s.min:.4g} .. {s.max:.4g} K, within {rng}", numbers)


def _units_check(pl) -> Check:
    from .display import has_physical_units

    u = pl.dump.units
    numbers = {"udist": u.udist, "umass": u.umass, "utime": u.utime}
    t_bearing = "temperature" in pl.model.yields and pl.model.temperature_range is not None
    if not has_physical_units(u):
        if t_bearing:
            return Check("units", WARN, "udist = umass = 1 (units of 1): T is only meaningful with physical units; "
                         "the temperatures reported here describe nothing physical", numbers)
        return Check("units", PASS, "units of 1 (no temperature is computed)", numbers)
    return Check("units", PASS, f"udist = {u.udist:.6g} cm, umass = {u.umass:.6g} g, utime = {u.utime:.6g} s", numbers)


def _law_check(acc, length) -> Check:
    from .geometry import law_text

    model, p = acc.model, acc.pl.params
    if not acc.law:
        return Check("law", NA, f"ieos {model.ieos} prescribes no cs(R)", {})
    n = acc.n
    frac = acc.n_floor / n if n else 0.0
    n_fit, sx, sy, sxx, sxy, syy = acc.reg
    slope = corr = math.nan
    if n_fit >= 3:
        vx, vy, cxy = sxx - sx * sx / n_fit, syy - sy * sy / n_fit, sxy - sx * sy / n_fit
        if vx > 0:
            slope = cxy / vx
            corr = cxy / math.sqrt(vx * vy) if vy > 0 else math.nan
    q = float(p.get("qfacdisc", math.nan))
    median_r = acc.radius.median
    offset = math.nan
    if acc.com[3] > 0:
        offset = float(np.linalg.norm(acc.com[:3] / acc.com[3] - acc.centre))
    numbers = {"law": law_text(model), "centre": acc.centre_label, "centre_xyz": list(acc.centre),
               "max_rel_deviation": acc.law_max_rel, "worst_index": acc.law_worst, "rtol": LAW_RTOL,
               "n_nonfinite_mismatch": acc.law_nonfinite, "cs_min": acc.cs_min, "n_floor": acc.n_floor,
               "floor_fraction": frac, "slope_dlncs_dlnR": slope, "expected_slope": -q, "correlation": corr,
               "n_fit": int(n_fit), "gas_com_offset": offset, "median_radius": median_r}
    where = f"about {acc.centre_label}"
    if acc.law_max_rel > LAW_RTOL or acc.law_nonfinite:
        return Check("law", FAIL, f"recomputed cs differs from the prescribed law ({law_text(model)}) by up to "
                     f"{acc.law_max_rel:.3g} relative (particle {acc.law_worst}), over {LAW_RTOL:g}"
                     + (f"; {acc.law_nonfinite} finite/non-finite mismatches" if acc.law_nonfinite else ""), numbers)
    text = (f"cs follows the law {where} to {acc.law_max_rel:.2g}; d ln cs/d ln R = {slope:.4f} (law: {-q:.4g}), "
            f"correlation {corr:.4f}; {acc.n_floor} ({100 * frac:.3g}%) at the cs_min floor")
    warns = []
    if frac >= FLOOR_WARN_FRACTION:
        warns.append(f"{100 * frac:.3g}% of the gas at the cs_min floor (>= {100 * FLOOR_WARN_FRACTION:g}%): "
                     f"T there is the floor, not the law")
    if math.isfinite(slope) and math.isfinite(q) and abs(slope + q) > SLOPE_TOLERANCE:
        warns.append(f"fitted slope {slope:.3f} differs from -q = {-q:.4g} by more than {SLOPE_TOLERANCE:g}")
    if math.isfinite(offset) and median_r > 0 and offset >= OFFSET_WARN * median_r:
        warns.append(f"the gas centre of mass is {offset * length.factor:.3g} {length.name} from {acc.centre_label} "
                     f"({offset / median_r:.2g} median radii): the gas is not centred where the EOS is")
    if warns:
        return Check("law", WARN, "; ".join(warns) + f" ({text})", numbers)
    return Check("law", PASS, text, numbers)


def _stored_check(acc) -> Check:
    from .stored import EXPECTED_WHY, STORED_RTOL

    if not acc.has_stored:
        return Check("stored", NA, "the dump stores no pressure or temperature", {})
    rep = acc.stored.report()
    over = {q: r["n_over"] for q, r in rep.items() if r["n_over"]}
    diffs = ", ".join(f"{q} {r['max_rel_diff']:.2g}" for q, r in rep.items())
    if over:
        return Check("stored", FAIL, f"stored vs recomputed max rel diff {diffs}; " + ", ".join(
            f"{n} {q}" for q, n in over.items()) + f" over {STORED_RTOL:g}: check ieos and mu, gamma, X, Z", rep)
    return Check("stored", PASS, f"stored vs recomputed max rel diff {diffs} (within {STORED_RTOL:g}; "
                 f"expected: {EXPECTED_WHY})", rep)


def _infile_check(pl) -> tuple[Check, list]:
    """Header vs .in disagreements (ieos and the model's parameters); also the pipeline warnings
    that say the same (returned, so they are not repeated)."""
    from ..io.infile import read_infile

    if pl.infile_path is None:
        return Check("header_vs_infile", NA, "no .in file", {}), []
    try:
        inf = read_infile(pl.infile_path)
    except Exception:  # noqa: BLE001 - the pipeline read it already; a second failure is not news
        return Check("header_vs_infile", NA, "the .in file could not be re-read", {}), []
    diffs = {}
    hdr = pl.dump.header
    if "ieos" in hdr and "ieos" in inf:
        try:
            if int(hdr["ieos"]) != int(float(str(inf["ieos"]).replace("d", "e"))):
                diffs["ieos"] = {"header": int(hdr["ieos"]), "infile": inf["ieos"], "used": pl.ieos}
        except ValueError:
            pass
    for spec in pl.model.parameters:
        if spec.header_key and spec.infile_key and spec.header_key in hdr and spec.infile_key in inf:
            try:
                a = float(hdr[spec.header_key])
                b = float(str(inf[spec.infile_key]).replace("d", "e").replace("D", "e"))
            except ValueError:
                continue
            if not np.isclose(a, b, rtol=1e-6, atol=0):
                diffs[spec.name] = {"header": a, "infile": b, "used": pl.params.sources.get(spec.name)}
    covered = [w for w in pl.warnings if w.startswith("ieos differs:")
               or any(w.startswith(f"{n}: header ") for n in diffs)]
    if diffs:
        return Check("header_vs_infile", WARN, "; ".join(
            f"{k}: header {v['header']!r}, .in {v['infile']!r}" for k, v in diffs.items())
            + f" ({pl.infile_path.name} wins, as in Phantom's analysis tools)", diffs), covered
    return Check("header_vs_infile", PASS, f"header and {pl.infile_path.name} agree", {}), covered


def _needs_check(pl, sinks) -> Check:
    model = pl.model
    inputs = model.needs | model.optional
    numbers = {"needs": sorted(model.needs), "optional": sorted(model.optional), "u": pl.u_mode,
               "nsink": int(sinks.shape[0]), "infile": str(pl.infile_path) if pl.infile_path else None}
    warns, met = [], ["rho from h (hfact, massoftype)"]
    if "u" in inputs:
        if pl.u_mode == "column":
            met.append("u stored")
        elif pl.u_mode == "zero":
            warns.append("u = 0 (a small dump holds no u)")
        else:
            met.append("no u: evaluated as an isothermal build does")
    if "sinks" in inputs:
        c = model.centre or ""
        want = 2 if c.startswith("sinks 1 and 2") else 1
        if sinks.shape[0] < want:
            warns.append(f"{sinks.shape[0]} sink(s) where the EOS uses {want}")
        else:
            met.append(f"{sinks.shape[0]} sink(s)")
    if model.needs_tables:
        met.append("tables found")
    if pl.infile_path is None:
        warns.append("no .in file: .in-only parameters (mu, X, Z, ...) took Phantom's defaults")
    else:
        met.append(f".in file {pl.infile_path.name}")
    if warns:
        return Check("needs", WARN, "; ".join(warns) + f" (met: {', '.join(met)})", numbers)
    return Check("needs", PASS, ", ".join(met), numbers)


def check_dump(dump, *, infile=None, overrides=None, tables=None, tmin: float | None = None,
               tmax: float | None = None, chunk: int | None = None, threads: int | None = None,
               select=None) -> DumpCheck:
    """Check one dump (a path or a :class:`~phantomeos_cli.io.dump.Dump`).  Read or evaluation errors
    are returned in :attr:`DumpCheck.error` (status 'error'), not raised.  ``tmin``/``tmax`` [K]
    replace the registry's plausible range for the EOS (either alone keeps the other bound);
    ``select``: check only the particles a selection keeps (see :mod:`phantomeos_cli.selection`)."""
    from ..errors import PhantomEOSError
    from ..pipeline import DEFAULT_CHUNK, plan
    from ..quantities import QUANTITY_DIMENSIONS
    from ..units import code_unit_text
    from .display import has_physical_units, length_unit, time_record, time_text
    from .geometry import eos_centre

    path = Path(getattr(dump, "path", dump))
    rep = DumpCheck(dump=path)
    try:
        pl = plan(dump, infile=infile, overrides=overrides, tables=tables, strict=False, select=select)
        sinks = pl.dump.sink_array()
        centre = eos_centre(pl.model, pl.params, sinks)
        t_range = pl.model.temperature_range
        if tmin is not None or tmax is not None:
            lo, hi = t_range if t_range is not None else (0.0, math.inf)
            t_range = (float(tmin) if tmin is not None else lo, float(tmax) if tmax is not None else hi)
        acc = _Accumulator(pl, centre, sinks)
        acc.centre_label = centre.label
        for cr in pl.results(chunk or DEFAULT_CHUNK, threads):
            acc.update(cr, t_range)
    except (PhantomEOSError, OSError) as exc:
        rep.error = str(exc) if isinstance(exc, PhantomEOSError) else f"{exc.filename or path}: {exc.strerror or exc}"
        return rep
    except MemoryError:
        rep.error = "out of memory; give a smaller --chunk"
        return rep
    if acc.n == 0:
        rep.error = f"{pl.dump.path}: no gas particles (itype 1 or 3 with h > 0) to check"
        return rep
    units = pl.dump.units
    physical = has_physical_units(units)
    disc = pl.model.geometry == "disc" or sinks.shape[0] > 0
    length = length_unit(units, "physical", disc=disc)
    rep.ieos, rep.eos_name, rep.n_gas = pl.ieos, pl.model.name, acc.n
    rep.time = time_record(pl.dump.header.get("time"), units)
    rep.time_text = time_text(pl.dump.header.get("time"), units)
    rep.units = {"udist": units.udist, "umass": units.umass, "utime": units.utime, "physical": physical}
    rep.infile = str(pl.infile_path) if pl.infile_path else None
    for q, s in acc.stats.items():
        dim = "density" if q == "density" else QUANTITY_DIMENSIONS[q]
        d = s.as_dict()
        d["units"] = code_unit_text(dim)
        d["cgs_factor"] = units.cgs_factor(dim)
        rep.statistics[q] = d
    infile_check, covered = _infile_check(pl)
    rep.checks = [_finite_check(acc), _negative_check(acc), _flag_check(acc, length),
                  _temperature_check(acc, t_range, physical), _units_check(pl), _law_check(acc, length),
                  _stored_check(acc), infile_check, _needs_check(pl, sinks)]
    notes = [w for w in pl.warnings + acc.result_warnings if w not in covered and not w.startswith("no .in file")]
    rep.warnings = list(dict.fromkeys(pl.warnings + acc.result_warnings))
    if notes:
        rep.checks.append(Check("notes", WARN, "; ".join(notes), {"warnings": notes}))
    return rep


# ------------------------------------------------------------------------------------------ run level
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


def check_run(dumps, *, jump_factor: float = JUMP_FACTOR, **kwargs) -> list:
    """:func:`check_dump` for each dump, then the run-level jump test when there are several."""
    reports = [check_dump(d, **kwargs) for d in dumps]
    if len(reports) > 1:
        add_jump_checks(reports, jump_factor)
    return reports


def exit_status(reports, strict: bool = False) -> int:
    """3 if a dump could not be read or evaluated, else 1 if a check failed (or warned, with
    ``strict``), else 0."""
    codes = [r.exit_status(strict) for r in reports]
    if EXIT_UNREADABLE in codes:
        return EXIT_UNREADABLE
    return EXIT_FAILED if EXIT_FAILED in codes else EXIT_OK


def to_json(reports, strict: bool = False) -> dict:
    """The JSON document ``check --json`` prints (schema in docs/check.md)."""
    from .._version import __version__

    return {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "phantom_eos_version": __version__,
            "strict": bool(strict), "exit_status": exit_status(reports, strict),
            "dumps": [r.as_dict() for r in reports]}
