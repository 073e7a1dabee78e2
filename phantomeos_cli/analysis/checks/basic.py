"""The checks of what a dump holds and what the EOS needs: finite, negative, flagged, temperature
(plausible range), units, header_vs_infile, needs (docs/check.md gives each threshold and why)."""
from __future__ import annotations

import math

import numpy as np

from .report import FAIL, NA, PASS, WARN, Check


def finite_check(acc) -> Check:
    counts = {}
    parts = []
    for q, s in acc.stats.items():
        nn = {"NaN": s.n_nan, "+inf": s.n_posinf, "-inf": s.n_neginf}
        counts[q] = {k: v for k, v in nn.items()}
        parts += [f"{v} {k} {q}" for k, v in nn.items() if v]
    if parts:
        return Check("finite", FAIL, ", ".join(parts), counts)
    return Check("finite", PASS, f"no NaN or inf in {', '.join(acc.stats)}", counts)


def negative_check(acc) -> Check:
    yields_t = "temperature" in acc.model.yields
    numbers = {q: acc.stats[q].n_negative for q in ("density", "pressure", "sound_speed", "temperature")
               if q in acc.stats}
    hard = [f"{n} negative {q}" for q, n in numbers.items() if n and (q != "pressure" or yields_t)]
    soft = [f"{numbers['pressure']} negative pressure (tension, physical for an EOS of solids)"] \
        if numbers.get("pressure") and not yields_t else []
    if hard:
        return Check("negative", FAIL, "; ".join(hard + soft), numbers)
    if soft:
        # a pass, not a warning: a healthy Tillotson body below rho_0 is in tension (measured: 942 of 2206
        # particles at t = 0 of a Phantom run), and --strict must stay usable on such runs
        return Check("negative", PASS, soft[0] + "; no negative density, cs", numbers)
    return Check("negative", PASS, "no negative density, P, cs or T", numbers)


def flag_check(acc, length) -> Check:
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


def temperature_check(acc, t_range, physical: bool, suspects: str = "") -> Check:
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
                     f"{acc.t_out['below']} below, {acc.t_out['above']} above (T {s.min:.4g} .. {s.max:.4g} K)"
                     + (f": check {suspects}" if suspects else ""), numbers)
    return Check("temperature", PASS, f"T {s.min:.4g} .. {s.max:.4g} K, within {rng}", numbers)


def units_check(pl) -> Check:
    from ..display import has_physical_units

    u = pl.dump.units
    numbers = {"udist": u.udist, "umass": u.umass, "utime": u.utime}
    t_bearing = "temperature" in pl.model.yields and pl.model.temperature_range is not None
    if not has_physical_units(u):
        if t_bearing:
            # n/a, not a warning: a dimensionless test (a Sod tube) is a healthy run; what cannot be checked
            # is said here and in the assumptions, and --strict stays usable on such runs
            return Check("units", NA, "udist = umass = 1 (units of 1): T is only meaningful with physical units; "
                         "the temperatures reported here describe nothing physical and are not tested", numbers)
        return Check("units", PASS, "units of 1 (no temperature is computed)", numbers)
    return Check("units", PASS, f"udist = {u.udist:.6g} cm, umass = {u.umass:.6g} g, utime = {u.utime:.6g} s", numbers)


def infile_check(pl) -> tuple[Check, list]:
    """Header vs .in disagreements (ieos and the model's parameters); also the pipeline warnings
    that say the same (returned, so they are not repeated)."""
    from ...io.infile import read_infile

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


def needs_check(pl, sinks) -> Check:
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
