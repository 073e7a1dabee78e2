"""Make tests/data/reference: a compact, deterministic subset of Phantom's reference values in ../shared.

    python tests/data/make_reference_subset.py [--shared ../shared] [--out tests/data/reference]

Reads (never writes) the shared validation folder (``reference/eosNN.csv`` + ``.json`` made by Phantom's
Fortran EOS, ``dumps/*/X.eosref.csv`` + ``.meta.txt``: per-particle values Phantom computed after reading
real dumps; see their README.md files) and writes:

* ``eosNN.csv``: the rows of ``reference/eosNN.csv`` selected by :func:`select_grid_rows` (all rows of
  the grids up to WHOLE_GRID_BELOW bytes), byte for byte
  (same header, same number strings), in their original order; ``eosNN.json``: copied whole.
* ``dumps/<case>/X.eosref.csv``: the rows selected by :func:`select_particle_rows`, byte for byte;
  ``X.eosref.meta.txt`` copied whole; for the dumps in :data:`WHOLE_DUMPS` the dump itself and the
  case's ``.in`` file, so the reader can be run end to end on them.
* ``MANIFEST.txt``: every file written, its size and sha256, and the rows kept of each source.

Deterministic: no randomness, the selection depends only on the source rows (run it twice, same bytes).
Nothing is selected by looking at phantom-eos results.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import io
import re
import shutil
import sys
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: rows kept of every bulk (config, mode, regime family): evenly spaced, both ends included
PER_FAMILY = 6
#: grids up to this size (bytes) are kept whole (all their rows)
WHOLE_GRID_BELOW = 100_000
#: and these whatever their size: test_idealplusrad holds the rows it leaves out of the tolerance check
#: (Phantom's pathological ones, all kept by the subset) under 5% of the grid, a share of the full grid
WHOLE_GRIDS = ("eos12.csv",)
#: rows kept of each real dump's per-particle CSV, evenly spaced in rank of rho (plus the extremes)
PER_DUMP = 64
#: dumps copied whole (small, and what the in-repo data did not yet cover end to end: sinks in the
#: header with a sink-centred EOS and accreted particles; an iterative EOS on a real star that stores
#: P and T from the run)
WHOLE_DUMPS = ("disc_ieos6_isink1/disc_00002", "star_ieos12/star_00002")

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def regime_family(regime: str) -> str:
    """A regime label with its numbers replaced by '#': 'gas-dominated beta=0.998 T_exact=1 guess=own'
    -> 'gas-dominated beta=# T_exact=# guess=own'."""
    return _NUMBER.sub("#", regime)


def _evenly(idx: list[int], k: int) -> list[int]:
    n = len(idx)
    if n <= k:
        return list(idx)
    return sorted({idx[round(j * (n - 1) / (k - 1))] for j in range(k)})


def select_grid_rows(rows: list[dict]) -> list[int]:
    """Indices of reference-grid rows to keep.

    Every row that is a hard case or a decided behaviour is kept: status other than plain ``ok``
    (fatal, warning, crash), a message printed, a regime starting with 'hard', and every (config, mode,
    regime family) group of at most PER_FAMILY rows (thresholds, overrides, wrappers, plain calls, ...).
    Of larger groups (the bulk grids) PER_FAMILY evenly spaced rows, first and last included, so every
    config, mode and regime family stays represented."""
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, r in enumerate(rows):
        groups[(r["config"], r["mode"], regime_family(r["regime"]))].append(i)
    keep: set[int] = set()
    for (_, _, fam), idx in groups.items():
        keep.update(idx if fam.startswith("hard") else _evenly(idx, PER_FAMILY))
    for i, r in enumerate(rows):
        if r["status"] != "ok" or r.get("messages"):
            keep.add(i)
    return sorted(keep)


def _f(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        return float("nan")


def select_particle_rows(rows: list[dict]) -> list[int]:
    """Indices of per-particle rows to keep: PER_DUMP evenly spaced in rank of rho (lowest and highest
    included), the extremes of u, P, cs, T and of the distance from the origin, the first and last row."""
    n = len(rows)
    keep = {0, n - 1}
    rho = [_f(r["rho"]) for r in rows]
    order = sorted(range(n), key=lambda i: (rho[i], i))
    keep.update(_evenly(order, PER_DUMP) if n > PER_DUMP else order)
    keys = {"u": None, "P": None, "cs": None, "T": None}
    for key in keys:
        vals = [(_f(r[key]), i) for i, r in enumerate(rows) if key in r]
        vals = [v for v in vals if v[0] == v[0]]
        if vals:
            keep.add(min(vals)[1])
            keep.add(max(vals)[1])
    r2 = [(_f(r["x"]) ** 2 + _f(r["y"]) ** 2 + _f(r["z"]) ** 2, i) for i, r in enumerate(rows)]
    keep.add(min(r2)[1])
    keep.add(max(r2)[1])
    return sorted(keep)


def _subset_csv(src: Path, dst: Path, select) -> tuple[int, int]:
    """Write the header and the selected lines of src to dst, byte for byte."""
    raw = src.read_bytes().decode()
    lines = raw.splitlines(keepends=True)
    # csv rows may not contain newlines here (messages are single-line); check it
    rows = list(csv.DictReader(io.StringIO(raw)))
    if len(rows) != len(lines) - 1:
        raise SystemExit(f"{src}: {len(rows)} csv rows but {len(lines) - 1} lines; multi-line fields are not handled")
    keep = select(rows)
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_bytes("".join([lines[0]] + [lines[i + 1] for i in keep]).encode())
    return len(keep), len(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=HERE.parents[1].parent / "shared")
    ap.add_argument("--out", type=Path, default=HERE / "reference")
    a = ap.parse_args(argv)
    ref, dumps, out = a.shared / "reference", a.shared / "dumps", a.out
    if not ref.is_dir() or not dumps.is_dir():
        print(f"make_reference_subset: {a.shared} has no reference/ and dumps/; pass --shared PATH", file=sys.stderr)
        return 2
    manifest = []
    for csv_path in sorted(ref.glob("eos[0-9][0-9].csv")):
        whole = csv_path.stat().st_size <= WHOLE_GRID_BELOW or csv_path.name in WHOLE_GRIDS
        kept, total = _subset_csv(csv_path, out / csv_path.name,
                                  (lambda rows: list(range(len(rows)))) if whole else select_grid_rows)
        shutil.copyfile(csv_path.with_suffix(".json"), out / csv_path.with_suffix(".json").name)
        manifest.append(f"# reference/{csv_path.name}: {kept} of {total} rows")
    for csv_path in sorted(dumps.glob("*/*.eosref.csv")):
        case, stem = csv_path.parent.name, csv_path.name[: -len(".eosref.csv")]
        dst = out / "dumps" / case
        kept, total = _subset_csv(csv_path, dst / csv_path.name, select_particle_rows)
        shutil.copyfile(csv_path.with_name(stem + ".eosref.meta.txt"), dst / (stem + ".eosref.meta.txt"))
        manifest.append(f"# dumps/{case}/{csv_path.name}: {kept} of {total} rows")
        if f"{case}/{stem}" in WHOLE_DUMPS:
            shutil.copyfile(csv_path.with_name(stem), dst / stem)
            for infile in csv_path.parent.glob("*.in"):
                shutil.copyfile(infile, dst / infile.name)
    for p in sorted(q for q in out.rglob("*") if q.is_file() and q.name not in ("MANIFEST.txt", "README.md")):
        manifest.append(f"{p.relative_to(out)} {p.stat().st_size} {hashlib.sha256(p.read_bytes()).hexdigest()}")
    (out / "MANIFEST.txt").write_text("\n".join(manifest) + "\n")
    print(f"wrote {out} ({sum(p.stat().st_size for p in out.rglob('*') if p.is_file())} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
