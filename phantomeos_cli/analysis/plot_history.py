"""The run's history figure: temperature statistics against time, from the run summary CSV or
from the dumps themselves."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import UnsupportedEOSError
from .plot_data import _plan
from .plot_style import DEFAULT_DPI, DEFAULT_SIZE, _finish, _new_figure, _plain_axis, is_constant, wants_log

# --------------------------------------------------------------------------------------------- history

def _eos_name(ieos) -> str:
    """The registry's name of ``ieos`` (a run summary CSV stores only the number)."""
    from ..eos import get_model

    try:
        return get_model(int(ieos)).name
    except (ValueError, TypeError, LookupError):
        return f"ieos {ieos}"

def history_from_summary(path) -> dict:
    """The same table from a run summary CSV written by ``phantom-eos recompute RUN_DIR``
    (phantom-eos-run.csv): nothing is recomputed."""
    from ..history import read_history
    from ..units import Units

    rows = []
    units = None
    for r in read_history(Path(path)):
        u = Units(float(r.get("udist") or 1.0), float(r.get("umass") or 1.0), float(r.get("utime") or 1.0))
        units = units or u
        nan = math.nan
        rows.append({"dump": r["dump"], "time": r["time_code"] if r["time_code"] is not None else nan, "n": r["n"],
                     "n_finite": r["n"] - (r.get("T_n_nonfinite") or 0),
                     **{k: (r.get(c) if r.get(c) is not None else nan) for k, c in
                        (("min", "T_min"), ("p16", "T_p16"), ("median", "T_median"), ("p84", "T_p84"),
                         ("max", "T_max"), ("mean_mass_weighted", "T_mean_mw"))},
                     "ieos": r["ieos"], "eos": _eos_name(r["ieos"]), "units": u})
    rows.sort(key=lambda r: (r["time"], r["dump"]))
    return {"rows": rows, "units": units}


def history_table(dumps, *, infile=None, overrides=None, tables=None, chunk=None, threads=None) -> dict:
    """T statistics of each dump (computed chunk by chunk): time (code), n, min, p16, median, p84, max,
    mass-weighted mean; rows sorted by time.  A run summary CSV (phantom-eos-run.csv) given as the only
    'dump' is read instead of recomputing."""
    from ..pipeline import DEFAULT_CHUNK
    from .stats import RunningStats

    if len(dumps) == 1 and str(getattr(dumps[0], "path", dumps[0])).endswith(".csv"):
        return history_from_summary(dumps[0])

    rows = []
    units = None
    for d in dumps:
        pl = _plan(d, ("temperature",), infile, overrides, tables)
        if "temperature" not in pl.model.yields:
            raise UnsupportedEOSError(f"ieos={pl.ieos} ({pl.model.name}) gives no temperature; no T history")
        units = units or pl.dump.units
        s = RunningStats()
        for cr in pl.results(chunk or DEFAULT_CHUNK, threads):
            if cr.n:
                s.update(cr.result["temperature"], cr.mass)
        rows.append({"dump": pl.dump.path.name, "time": float(pl.dump.header.get("time", math.nan)), "n": s.n,
                     "n_finite": s.n_finite, "min": s.min if s.n_finite else math.nan, "p16": s.quantile(0.16),
                     "median": s.median, "p84": s.quantile(0.84), "max": s.max if s.n_finite else math.nan,
                     "mean_mass_weighted": s.mean_mass_weighted, "ieos": pl.ieos, "eos": pl.model.name,
                     "units": pl.dump.units})
    rows.sort(key=lambda r: (r["time"], r["dump"]))
    return {"rows": rows, "units": units}


def history_figure(dumps, *, system: str = "physical", size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, **kwargs):
    """(Figure, info): T statistics against time over the dumps of a run."""
    from .display import time_unit

    tab = history_table(dumps, **kwargs)
    rows = tab["rows"]
    tu = time_unit(tab["units"], system)
    t = np.array([r["time"] for r in rows]) * tu.factor
    col = {k: np.array([r[k] for r in rows], dtype=float) for k in ("min", "p16", "median", "p84", "max",
                                                                    "mean_mass_weighted")}
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    mark = "o" if len(rows) < 40 else None
    ax.fill_between(t, col["p16"], col["p84"], color="tab:blue", alpha=0.25, linewidth=0, label="16-84 percentile")
    ax.plot(t, col["median"], color="tab:blue", lw=2, marker=mark, ms=4, label="median")
    ax.plot(t, col["mean_mass_weighted"], color="tab:orange", lw=1.5, ls="--", marker=mark, ms=3,
            label="mass-weighted mean")
    ax.plot(t, col["min"], color="0.3", lw=1, ls=":", label="min, max")
    ax.plot(t, col["max"], color="0.3", lw=1, ls=":")
    ax.set_xlabel(f"time t{tu.bracket()}")
    ax.set_ylabel("temperature $T$ [K]")
    allv = np.concatenate([v[np.isfinite(v)] for v in col.values()])
    if allv.size and wants_log(allv) and np.all(allv > 0):
        ax.set_yscale("log")
    else:
        _plain_axis(ax.yaxis)
        if allv.size and is_constant(allv):
            v0 = float(np.median(allv))
            ax.set_ylim(v0 - 0.05 * abs(v0), v0 + 0.05 * abs(v0))
    _plain_axis(ax.xaxis)
    from .plot_style import shown_name

    names = (f"{shown_name(rows[0]['dump'])} .. {shown_name(rows[-1]['dump'])}" if len(rows) > 1
             else shown_name(rows[0]["dump"]))
    ieos = sorted({r["ieos"] for r in rows})
    eos = rows[0]["eos"] if len(ieos) == 1 else "several EOS"
    ax.set_title(f"{names} ({len(rows)} dumps): temperature statistics against time\n"
                 f"ieos {', '.join(map(str, ieos))}, {eos}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    _finish(fig)
    data = {"dump": [r["dump"] for r in rows], "time_code": [r["time"] for r in rows], f"time_{tu.name}": list(t),
            "n": [r["n"] for r in rows], **{k: list(v) for k, v in col.items()}}
    return fig, {"kind": "history", "n_dumps": len(rows), "time_unit": tu.name, "rows": rows, "data": data}


