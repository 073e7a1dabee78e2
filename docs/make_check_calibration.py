"""Calibrate ``phantom-eos check`` as an instrument: every healthy run against deliberately wrong choices.

    python docs/make_check_calibration.py            # rewrites the calibration section of docs/check.md
    python docs/make_check_calibration.py --print    # prints the tables only

Healthy runs: every native dump in ../shared/dumps (when present), sample_dumps/ and the real Phantom runs
in tests/data (mpistar2_ieos2, mpidisc_ieos3, subrecords_ieos2, tillotson_ieos23, star_ieos12_small).
Each must give exit 0 (and, but for a warning it explains, with --strict).  Wrong choices, on the last
dump of each run (``--set`` on the run's own value):
mu (0.6 for a molecular run, 2.381 for an ionised one), polyk x100 and x0.01, qfacdisc + 0.25, gamma
(5/3 <-> 1.4), ieos (a neighbour family), X = 0.3.  A choice "changes the physics" when the recomputed
P, cs or T change at all (their min, median, max); one that changes nothing (a parameter the EOS does not
use, polyk when u is stored) is listed as such.  The table gives the verdict, the exit status without and
with --strict, the checks that caught it and whether the message names the parameter.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from phantomeos_cli.analysis.check import check_dump  # noqa: E402
from phantomeos_cli.pipeline import plan  # noqa: E402

SHARED = ROOT.parent / "shared" / "dumps"
START, END = "<!-- calibration:start -->", "<!-- calibration:end -->"
#: a neighbour family for the wrong-ieos case
OTHER_IEOS = {1: 3, 2: 12, 3: 1, 6: 3, 12: 2, 13: 14, 14: 3, 23: 2, 20: 12}


def runs() -> list[tuple[str, list[Path]]]:
    """(label, dumps in time order) per run folder."""
    folders = []
    if SHARED.is_dir():
        folders += sorted(p for p in SHARED.iterdir() if p.is_dir())
    folders.append(ROOT / "sample_dumps")
    folders += [ROOT / "tests" / "data" / n for n in ("mpistar2_ieos2", "mpidisc_ieos3", "subrecords_ieos2",
                                                       "tillotson_ieos23", "star_ieos12_small")]
    out = []
    for f in folders:
        dumps = sorted(p for p in f.iterdir() if re.fullmatch(r".+_\d{5}", p.name))
        if f.name == "sample_dumps":  # three runs of one dump each
            out += [(f"sample_dumps/{d.name}", [d]) for d in dumps]
        elif dumps:
            where = "shared" if f.parent == SHARED else "tests/data"
            out.append((f"{where}/{f.name}", dumps))
    return out


def _fmt(x) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def wrong_choices(dump: Path) -> list[tuple[str, dict]]:
    pl = plan(dump)
    p, ieos = pl.params, pl.ieos
    out = []
    mu = p.get("mu")
    mu_run = float(mu) if mu is not None else 2.381
    out.append(("mu", {"mu": "0.6" if mu_run > 1.5 else "2.381"}))
    pk = p.get("polyk")
    if pk is not None and float(pk) > 0:
        out.append(("polyk x100", {"polyk": _fmt(100 * float(pk))}))
        out.append(("polyk x0.01", {"polyk": _fmt(0.01 * float(pk))}))
    else:
        out.append(("polyk x100", {"polyk": "1.0"}))
        out.append(("polyk x0.01", {"polyk": "0.01"}))
    q = p.get("qfacdisc")
    out.append(("qfacdisc +0.25", {"qfacdisc": _fmt((float(q) if q is not None else 0.25) + 0.25)}))
    g = p.get("gamma")
    out.append(("gamma", {"gamma": "1.4" if g is None or abs(float(g) - 1.4) > 0.01 else "1.6666667"}))
    out.append(("ieos", {"ieos": str(OTHER_IEOS.get(ieos, 2))}))
    out.append(("X = 0.3", {"X": "0.3"}))
    return out


def _signature(rep) -> tuple:
    s = rep.statistics
    return tuple(s.get(q, {}).get(k) for q in ("pressure", "sound_speed", "temperature")
                 for k in ("min", "median", "max"))


def change(rep, base) -> str:
    """How far the wrong choice moved the mass-weighted mean of P, cs, T (ratios to the run's own)."""
    out = []
    for q, short in (("pressure", "P"), ("sound_speed", "cs"), ("temperature", "T")):
        a = base.statistics.get(q, {}).get("mean_mass_weighted")
        b = rep.statistics.get(q, {}).get("mean_mass_weighted")
        if a and b and a != b:
            out.append(f"{short} x{b / a:.3g}")
    return ", ".join(out) or "none"


def caught(rep) -> str:
    return ", ".join(f"{c.name} ({c.status})" for c in rep.problems()) or "-"


def names_parameter(rep, over: dict) -> str:
    words = " ".join(c.message for c in rep.problems())
    return "yes" if all(re.search(rf"\b{re.escape(k)}\b", words) for k in over) else "no"


def table() -> tuple[str, str, list]:
    healthy = ["| run | dump | status | exit | exit --strict | notes |", "|---|---|---|---|---|---|"]
    wrong = ["| run (last dump) | wrong choice | change (mass-weighted means) | status | exit | exit --strict | "
             "caught by | names it |", "|---|---|---|---|---|---|---|---|"]
    problems = []
    for label, dumps in runs():
        for d in dumps:
            rep = check_dump(d)
            e, es = rep.exit_status(), rep.exit_status(strict=True)
            note = caught(rep) if rep.problems() else ""
            healthy.append(f"| {label} | {d.name} | {rep.status} | {e} | {es} | {note} |")
            if e or es:
                problems.append(f"healthy {label}/{d.name}: exit {e}/{es}")
        last = dumps[-1]
        base = check_dump(last)
        for what, over in wrong_choices(last):
            rep = check_dump(last, overrides=over)
            setting = ", ".join(f"{k}={v}" for k, v in over.items())
            if rep.error is not None:
                wrong.append(f"| {label} | {what} (`{setting}`) | - | error | 3 | 3 | {rep.error[:80]} | - |")
                continue
            changes = _signature(rep) != _signature(base) or (what == "ieos")
            e, es = rep.exit_status(), rep.exit_status(strict=True)
            wrong.append(f"| {label} | {what} (`{setting}`) | {change(rep, base) if changes else 'none'} | "
                         f"{rep.status} | {e} | "
                         f"{es} | {caught(rep)} | {names_parameter(rep, over) if rep.problems() else '-'} |")
            if changes and es != 1:
                problems.append(f"undetected: {label} {what} ({setting})")
    return "\n".join(healthy), "\n".join(wrong), problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--print", action="store_true", help="print the tables, do not touch docs/check.md")
    args = ap.parse_args()
    healthy, wrong, problems = table()
    shared = "with" if SHARED.is_dir() else "WITHOUT"
    body = (f"{START}\n_Made by `python docs/make_check_calibration.py` ({shared} ../shared/dumps); do not edit by "
            f"hand._\n\n#### Healthy runs\n\n{healthy}\n\n#### Deliberately wrong choices\n\n{wrong}\n\n"
            f"Changes that alter P, cs or T and are not caught with --strict (each is discussed under "
            f"'What cannot be checked from a dump'): "
            f"{len([p for p in problems if p.startswith('undetected')])} "
            f"({'; '.join(p for p in problems if p.startswith('undetected')) or 'none'}).\n{END}")
    if args.print:
        print(body)
    else:
        doc = ROOT / "docs" / "check.md"
        text = doc.read_text()
        if START in text:
            text = text[:text.index(START)] + body + text[text.index(END) + len(END):]
        else:
            text = text.rstrip() + "\n\n" + body + "\n"
        tmp = doc.with_suffix(".md.tmp")
        tmp.write_text(text)
        tmp.replace(doc)
    for p in problems:
        print(p, file=sys.stderr)


if __name__ == "__main__":
    main()
