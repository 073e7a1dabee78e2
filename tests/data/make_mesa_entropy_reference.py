"""Phantom's ieos 10 entropy (eos::entropy with ientropy 3) on the synthetic MESA tables of tests/data/tabulated.

    python tests/data/make_mesa_entropy_reference.py --driver PATH [--work DIR]

writes the synthetic tables (make_tabulated_reference.py's, the ones committed in
tests/data/tabulated/tables/ieos10) into DIR, runs the driver PATH from inside DIR for each composition of
:data:`CONFIGS` on the grid of :func:`grid`, and writes tests/data/tabulated/mesa_entropy.csv.

The driver (ours, not Phantom's; linked against Phantom's objects at commit f68ddd74, built outside the
project, see tests/data/tabulated/README.md) reads "X Z" then rows "rho eint" (cgs) from stdin, sets
eos's ieos = 10, calls init_eos_mesa(X, Z, ierr) (which reads the tables from the current directory) and
prints, per row, ``entropy(rho, 1., 1., 3, eint, ierr)`` (P and mu are unused when eint_in is given) and
ierr (getvalue_mesa's: 1 where it extrapolates or is in the table's outermost cells) with 17 digits.
"""
from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "tabulated" / "mesa_entropy.csv"
CONFIGS = {"X0.70_Z0.02": (0.7, 0.02), "X0.74_Z0.01": (0.74, 0.01)}


def grid() -> tuple[np.ndarray, np.ndarray]:
    """(rho, eint) cgs: log10 eint over the table's 12..16 and half a decade beyond, log V = 20 +
    log10 rho - 0.7 log10 eint over its 0..14 and beyond (interior, outermost cells, extrapolated)."""
    loge, logv = np.meshgrid(np.linspace(11.5, 16.5, 23), np.linspace(-0.5, 14.5, 31), indexing="ij")
    loge, logv = loge.ravel(), logv.ravel()
    return 10.0 ** (logv + 0.7 * loge - 20.0), 10.0 ** loge


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--driver", required=True)
    ap.add_argument("--work", default=None)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    from make_tabulated_reference import write_tables

    work = Path(a.work or tempfile.mkdtemp(prefix="mesa_entropy_"))
    write_tables(10, work)
    rho, eint = grid()
    rows = []
    for name, (X, Z) in CONFIGS.items():
        text = f"{X!r} {Z!r}\n" + "".join(f"{r:.17e} {e:.17e}\n" for r, e in zip(rho, eint))
        out = subprocess.run([a.driver], input=text, capture_output=True, text=True, cwd=work, check=True).stdout
        vals = [ln.split() for ln in out.splitlines() if ln.strip() and not ln.lstrip().startswith("reading")]
        if len(vals) != rho.size:
            raise SystemExit(f"driver gave {len(vals)} rows for {rho.size} inputs")
        for r, e, (s, ierr) in zip(rho, eint, vals):
            rows.append((name, X, Z, repr(float(r)), repr(float(e)), repr(float(s.replace("D", "E"))), int(ierr)))
    with open(OUT, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["config", "X", "Z", "rho", "eint", "entropy", "ierr"])
        w.writerows(rows)
    print(f"wrote {OUT} ({len(rows)} rows)")


if __name__ == "__main__":
    main()
