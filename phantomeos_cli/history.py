"""The run's history: ``phantom-eos-run.csv``, one row per dump (time, N, and for T, P, cs: min,
median, max, mass-weighted mean, non-finite and flagged counts), written by the batch after every
dump and read by ``plot --kind history``."""
from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from .quantities import history_quantities

if TYPE_CHECKING:
    from .pipeline import DumpSummary

HISTORY_NAME = "phantom-eos-run.csv"
#: statistics per dump in the history, and the quantities they are of
#: the history's first columns, in the order files have always had (T first); any other quantity
#: the table marks for the history follows, in table order
_FIRST = ("temperature", "pressure", "sound_speed")
HISTORY_QUANTITIES = dict(sorted(history_quantities().items(),
                                 key=lambda kv: _FIRST.index(kv[0]) if kv[0] in _FIRST else len(_FIRST)))
HISTORY_STATS = ("min", "median", "max", "mean_mw", "n_nonfinite", "n_flagged")


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def history_row(s: DumpSummary) -> dict:
    """The run-summary row of one dump (see :data:`HISTORY_QUANTITIES`)."""
    from .analysis.display import time_unit

    tu = time_unit(s.units)  # the unit plots and checks show times in, chosen from utime for the whole run
    tval, tunit = (s.time * tu.factor if math.isfinite(s.time) else math.nan), tu.name
    row = {"dump": s.dump.name, "time_code": _jsonable(s.time), "time": _jsonable(tval), "time_unit": tunit,
           "udist": float(s.units.udist), "umass": float(s.units.umass), "utime": float(s.units.utime),
           "ieos": s.ieos, "n": s.n}
    n_flagged = sum(s.flags.values())
    for q, short in HISTORY_QUANTITIES.items():
        st = s.stats.get(q)
        if st is None:
            for k in HISTORY_STATS:
                row[f"{short}_{k}"] = None
            continue
        d = st.as_dict()
        row[f"{short}_min"] = d["min"]
        row[f"{short}_median"] = d["median"]
        row[f"{short}_max"] = d["max"]
        row[f"{short}_mean_mw"] = d["mean_mass_weighted"]
        row[f"{short}_n_nonfinite"] = st.n_nonfinite
        row[f"{short}_n_flagged"] = n_flagged
        if short == "T":
            row["T_p16"] = _jsonable(st.quantile(0.16)) if st.n_finite else None
            row["T_p84"] = _jsonable(st.quantile(0.84)) if st.n_finite else None
    for q in derived_history(tuple(s.stats)):  # derived quantities asked for (entropy, x_HII, ...)
        d = s.stats[q].as_dict()
        for k, key in (("min", "min"), ("median", "median"), ("max", "max"), ("mean_mw", "mean_mass_weighted")):
            row[f"{q}_{k}"] = d[key]
        row[f"{q}_n_nonfinite"] = s.stats[q].n_nonfinite
    return row


def derived_history(quantities: tuple) -> tuple:
    """The derived quantities among ``quantities``: the run history gets their min, median, max, mass-weighted
    mean and non-finite count (columns ``<name>_min`` ...), after the fixed columns."""
    from .quantities import DERIVED_OUTPUTS

    return tuple(q for q in quantities if q in DERIVED_OUTPUTS)


HISTORY_COLUMNS = (["dump", "time_code", "time", "time_unit", "udist", "umass", "utime", "ieos", "n"]
                   + [f"{short}_{k}" for short in HISTORY_QUANTITIES.values() for k in HISTORY_STATS]
                   + ["T_p16", "T_p84"])


def write_history(path: Path, rows: Iterable[dict]) -> None:
    """The run summary CSV, atomically (rows in dump order, numbers with 17 significant digits; text
    cells through :func:`phantomeos_cli.io.text.csv_text`: no spreadsheet formulas, no undecodable
    bytes)."""
    from .io.atomic import write_file_atomically
    from .io.text import csv_text

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    rows = list(rows)
    cols = list(HISTORY_COLUMNS) + list(dict.fromkeys(k for r in rows for k in r if k not in HISTORY_COLUMNS))
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(float(r[c])) if isinstance(r[c], float) else csv_text(r[c]))
                    for c in cols])
    write_file_atomically(path, buf.getvalue().encode(), [], option="the run folder")


#: the columns a run summary must have to be read (plot --kind history uses them)
REQUIRED_COLUMNS = ("dump", "time_code", "ieos", "n")
#: text columns; the rest are numbers (integers: ieos, n and the counts)
TEXT_COLUMNS = ("dump", "time_unit")


def _is_int_column(k: str) -> bool:
    return k in ("ieos", "n") or k.endswith(("n_nonfinite", "n_flagged"))


def read_history(path: Path) -> list[dict]:
    """Rows of a run summary CSV as dicts of numbers (empty cells None).  Anything else (an empty,
    header-only, truncated, binary or non-numeric file, a CSV of something else) is one
    :class:`~phantomeos_cli.errors.DumpReadError` line naming the file, the line and the fix."""
    from .errors import DumpReadError, one_line
    from .io.files import open_regular
    from .io.text import csv_text_back

    path = Path(path)
    fix = f"give the {HISTORY_NAME} that 'phantom-eos recompute RUN_DIR' writes, or the dumps themselves"

    def bad(what: str) -> DumpReadError:
        return DumpReadError(one_line(f"{path}: {what}; {fix}"))

    try:
        with open_regular(path, "run summary (CSV)") as fh:
            raw = fh.read()
    except OSError as exc:
        if isinstance(exc, DumpReadError):
            raise
        raise bad(f"cannot read ({exc.strerror or exc})") from None
    if b"\0" in raw:
        raise bad("is binary (NUL bytes), not a CSV text file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise bad(f"is not UTF-8 text (byte {exc.start})") from None
    if not text.strip():
        raise bad("is empty")
    try:
        table = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise bad(f"is not a readable CSV ({exc})") from None
    header = [h.strip() for h in table[0]]
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise bad(f"is not a run summary (no column {', '.join(missing)})")
    out = []
    for lineno, cells in enumerate(table[1:], start=2):
        if not cells:
            continue
        if len(cells) != len(header):
            raise bad(f"line {lineno} has {len(cells)} fields but the header has {len(header)} (truncated?)")
        row = {}
        for k, v in zip(header, cells):
            if k in TEXT_COLUMNS:
                row[k] = csv_text_back(v)
            elif v == "":
                row[k] = None
            else:
                try:
                    x = float(v)
                    if _is_int_column(k):
                        if not (math.isfinite(x) and x == int(x)):
                            raise ValueError(v)
                        x = int(x)
                except (ValueError, OverflowError):
                    kind = "an integer" if _is_int_column(k) else "a number"
                    raise bad(f"line {lineno}, column {k}: {v[:40]!r} is not {kind}") from None
                row[k] = x
        if row.get("n") is None or row.get("ieos") is None:
            raise bad(f"line {lineno}: n and ieos must not be empty")
        out.append(row)
    if not out:
        raise bad("has a header but no rows (no dump was recomputed into it)")
    return out
