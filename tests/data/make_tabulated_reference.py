"""Phantom's values for the tabulated EOS (ieos 10, 15, 16, 24) on small synthetic tables.

    python tests/data/make_tabulated_reference.py tables IEOS DIR
        write the synthetic table(s) of IEOS into DIR (deterministic; what the tests regenerate or read)
    python tests/data/make_tabulated_reference.py run IEOS --driver PATH [--work DIR]
        write the tables into DIR, run Phantom's equationofstate (through the driver PATH) on the input
        grid of :func:`grid` from inside DIR (Phantom's find_phantom_datafile looks in the current
        directory first, so its own readers read these tables), and write
        tests/data/tabulated/eosNN.csv + eosNN.json

The tables are written by phantomeos_cli.testing's writers (mesa_tables, helmholtz_tables,
shen_tables, lombardi_tables) in Phantom's own formats, from analytic models; the parameters are in
:data:`TABLES` and in the JSON with each file's sha256.  The driver is a small Fortran program
linked against Phantom's objects (commit f68ddd74; it is not part of this project: see
tests/data/tabulated/README.md for what it calls).  Its text protocol: a namelist file in, one line
``ROW i ponrho spsound temp gamma_local mu_local`` per input row out (flushed, %.17e), and
``FAILIDX i`` when Phantom stops with a fatal error at row i (the row is recorded as fatal and the
run resumed at i+1).  Everything Phantom printed between two rows is the row's message.

The CSV has the columns of ../shared/reference/eosNN.csv (see tests/data/reference/README.md) so
tests/phantom_reference.py reads both: mode 0 = module values (X_in, Z_in, gmw); the driver also
passes gamma_local and mu_local to read them back, and gamma_out / mu_out are filled only where
Phantom sets them (ieos 10: both).
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "tabulated"
PHANTOM_COMMIT = "f68ddd740b6234018b8ffb7bdfeb1a4d6a38bd15"
SOLARM, AU, SOLARR = 1.9891e33, 1.496e13, 6.9595e10
#: tables up to this size (bytes, all files of one ieos) are copied to tests/data/tabulated/tables/ieosNN
COMMIT_TABLES_BELOW = 400_000

#: per ieos: units, namelist, table writer arguments
TABLES = {
    24: {"units": ("DISC", AU, SOLARM), "namelist": {"lomfile": "eos_lom.dat", "gmw": 2.381},
         "writer": "phantomeos_cli.testing.lombardi_tables.write_lombardi_table",
         "kwargs": {"nx": 12, "ny": 14, "logrho": [-20.0, -4.0], "logT": [0.6, 4.0]},
         "model": "PowerLawGas() defaults"},
    15: {"units": ("STAR", SOLARR, SOLARM), "namelist": {},
         "writer": "phantomeos_cli.testing.helmholtz_tables.write_helm_table",
         "kwargs": {}, "model": ("AnalyticElectronGas() defaults on Phantom's 271 x 101 grid (the only size "
                                 "Phantom reads); Phantom's default composition C/O 50/50")},
    16: {"units": ("NS", 1e6, SOLARM), "namelist": {},
         "writer": "phantomeos_cli.testing.shen_tables.write_shen_table",
         "kwargs": {"nr": 328, "nt": 109, "ny": 53},
         "model": ("PolytropePlusIdeal() defaults on Phantom's 328 x 109 x 53 grid (the only size Phantom "
                   "reads); Shen's axis layout (T[0] = 0, Y_p[0] = 0, Y_p[1] = 0.05, n_B[0] = 1e-8 fm^-3)")},
    10: {"units": ("STAR", SOLARR, SOLARM), "namelist": {},
         "configs": {"star_X0.70_Z0.02": {"X_in": 0.7, "Z_in": 0.02}, "star_X0.74_Z0.01": {"X_in": 0.74, "Z_in": 0.01}},
         "writer": "phantomeos_cli.testing.mesa_tables.write_synthetic_tables",
         "kwargs": {"logE": [12.0, 16.0, 9], "logV": [0.0, 14.0, 15]},
         "model": ("fully ionised ideal gas + radiation, mu = mu_ionised(X, Z) per file (15 files); plus a "
                   "3x3 opacs.bindata of kappa = 1 (init_eos_mesa reads it; no part in P, T, cs)")},
}


def write_tables(ieos: int, d: Path) -> dict:
    """Write IEOS's synthetic tables into d; returns {file name: sha256}."""
    d.mkdir(parents=True, exist_ok=True)
    spec = TABLES[ieos]
    if ieos == 24:
        from phantomeos_cli.testing.lombardi_tables import write_lombardi_table
        kw = dict(spec["kwargs"])
        kw["logrho"], kw["logT"] = tuple(kw["logrho"]), tuple(kw["logT"])
        write_lombardi_table(d / spec["namelist"]["lomfile"], **kw)
        names = [spec["namelist"]["lomfile"]]
    elif ieos == 15:
        from phantomeos_cli.testing.helmholtz_tables import write_helm_table
        write_helm_table(d / "helm_data.tab")
        names = ["helm_data.tab"]
    elif ieos == 16:
        from phantomeos_cli.testing.shen_tables import write_shen_table
        write_shen_table(d / "eos_binary_table.dat", **spec["kwargs"])
        names = ["eos_binary_table.dat"]
    elif ieos == 10:
        from phantomeos_cli.testing import mesa_tables as mt
        kw = spec["kwargs"]
        mt.write_synthetic_tables(d, np.linspace(*kw["logE"]), np.linspace(*kw["logV"]))
        _write_mesa_opacs(d / "opacs.bindata")
        names = mt.phantom_filenames() + ["opacs.bindata"]
    else:
        raise SystemExit(f"no synthetic tables defined for ieos {ieos}")
    return {n: hashlib.sha256((d / n).read_bytes()).hexdigest() for n in names}


def _write_mesa_opacs(path: Path) -> None:
    """A tiny opacs.bindata in read_opacity_mesa's layout (gfortran sequential records): nz nx nr nt
    (int32), zs, xs, ts (log T), rs (log R), then for each Z, X, T one record of nr kappas."""
    def rec(b: bytes) -> bytes:
        m = np.array([len(b)], "<i4").tobytes()
        return m + b + m
    zs, xs, ts, rs = [0.0, 0.04], [0.0, 0.8], [3.0, 5.0, 7.0], [-8.0, -4.0, 0.0]
    out = rec(np.array([len(zs), len(xs), len(rs), len(ts)], "<i4").tobytes())
    for a in (zs, xs, ts, rs):
        out += rec(np.array(a, "<f8").tobytes())
    for _ in range(len(zs) * len(xs) * len(ts)):
        out += rec(np.ones(len(rs), "<f8").tobytes())
    path.write_bytes(out)


# ------------------------------------------------------------------------------------------------
# input grids (cgs, converted to code units with the units of TABLES)
# ------------------------------------------------------------------------------------------------
def _grid24(work=None):
    """(regime, rho_cgs, u_cgs, T_in) rows crossing every edge of the ieos 24 table."""
    from phantomeos_cli.testing.lombardi_tables import PowerLawGas, lombardi_grid
    kw = dict(TABLES[24]["kwargs"])
    kw["logrho"], kw["logT"] = tuple(kw["logrho"]), tuple(kw["logT"])
    t = lombardi_grid(**kw)
    m = PowerLawGas()
    rows = []
    rho_nodes, u_first = t[:, 0, 0], t[0, :, 2]
    lr = np.linspace(-21.0, -3.0, 13)  # one decade beyond each end
    lT = np.linspace(0.3, 4.3, 11)
    for a in lr:
        for b in lT:
            rho = 10.0 ** a
            T = 10.0 ** b
            u = float(m.energy(min(max(rho, rho_nodes[0]), rho_nodes[-1]), T))
            where = ("rho below table" if rho < rho_nodes[0] else "rho above table" if rho > rho_nodes[-1]
                     else "u below table" if u < u_first[0] else "u above table" if u > u_first[-1] else "in table")
            rows.append((f"grid {where}", rho, u, -1.0))
    for i in (0, 5, 11):  # table nodes exactly (the search's equality shortcut)
        for j in (0, 7, 13):
            rows.append((f"node i={i + 1} j={j + 1}", float(t[i, j, 0]), float(t[i, j, 2]), -1.0))
    rows.append(("hard: u = +0", 1e-12, 0.0, -1.0))
    rows.append(("hard: u = -0", 1e-12, -0.0, -1.0))
    rows.append(("hard: u < 0 (fatal)", 1e-12, -1e8, -1.0))
    rows.append(("hard: rho far below", 1e-30, 1e10, -1.0))
    rows.append(("hard: rho far above", 1e2, 1e10, -1.0))
    return rows


def _grid10(work=None):
    """(regime, rho_cgs, u_cgs, T_in) on a (logE, logV) grid half a step to two steps beyond every edge
    of the ieos 10 tables, plus table nodes (where the interpolation must return the node)."""
    kw = TABLES[10]["kwargs"]
    (e0, e1, ne), (v0, v1, nv) = kw["logE"], kw["logV"]
    he, hv = (e1 - e0) / (ne - 1), (v1 - v0) / (nv - 1)
    rows = []
    for le in np.concatenate([[e0 - 2 * he, e0 - 0.5 * he], np.linspace(e0 + 0.13, e1 - 0.11, 7), [e1 + 0.5 * he]]):
        for lv in np.concatenate([[v0 - 0.5 * hv], np.linspace(v0 + 0.21, v1 - 0.17, 8), [v1 + 0.5 * hv, v1 + 2 * hv]]):
            where = ("logE below table" if le < e0 else "logE above table" if le > e1
                     else "logV below table" if lv < v0 else "logV above table" if lv > v1 else "in table")
            rows.append((f"grid {where} logE={le:.4g} logV={lv:.4g}", 10.0 ** (lv + 0.7 * le - 20.0), 10.0 ** le, -1.0))
    for le in (e0, e0 + 4 * he, e1):
        for lv in (v0, v0 + 7 * hv, v1):
            rows.append((f"node logE={le:.4g} logV={lv:.4g}", 10.0 ** (lv + 0.7 * le - 20.0), 10.0 ** le, -1.0))
    # outermost cells (bilinear in Phantom) and just inside the edges
    for le, lv in ((e0 + 0.3 * he, v0 + 5.5 * hv), (e1 - 0.3 * he, v0 + 5.5 * hv), (e0 + 4.5 * he, v0 + 0.4 * hv),
                   (e0 + 4.5 * he, v1 - 0.4 * hv)):
        rows.append((f"outermost cell logE={le:.4g} logV={lv:.4g}", 10.0 ** (lv + 0.7 * le - 20.0), 10.0 ** le, -1.0))
    return rows


def _grid15(work):
    """(regime, rho_cgs, u_cgs, T_guess): u = e(rho, T) of the table (the project's energy_from_rhoT,
    only to place the inputs) on a (rho, T) grid beyond the table in rho (ye rho in [1e-12, 1e15]) and
    T ([1e3, 1e13] K), with guesses 0.7 T, T and 1.5 T; u beyond the table's energies; Phantom's stops."""
    from phantomeos_cli.eos.helmholtz import model as helm
    from phantomeos_cli.eos.helmholtz.physics import abar_zbar
    from phantomeos_cli.eos.helmholtz.table import read_helm_table
    tab = read_helm_table(work / "helm_data.tab")
    abar, zbar = abar_zbar([0.0, 0.0, 0.5, 0.5, 0.0, 0.0])
    ye = zbar / abar
    rows = []
    for lr in (-13.0, -11.2, -8.3, -4.1, 0.7, 3.3, 6.1, 9.7, 12.4, 14.9, 15.8):
        for lt in (3.2, 4.6, 6.3, 7.7, 9.1, 10.6, 12.4, 12.9):
            rho, T = 10.0 ** lr, 10.0 ** lt
            u = float(helm.energy_from_rhoT(tab, np.array([rho]), np.array([T]), abar, zbar)[0])
            where = "rho below table" if ye * rho < 1e-12 else "rho above table" if ye * rho > 1e15 else "in table"
            for g in (0.7, 1.0, 1.5):
                rows.append((f"{where} rho={rho:.3g} T={T:.3g} guess={g}T", rho, u, g * T))
    for rho, T in ((1e-2, 1e3), (1e5, 1e13), (1e2, 2e3), (1e8, 8e12)):  # near the T limits
        u = float(helm.energy_from_rhoT(tab, np.array([rho]), np.array([T]), abar, zbar)[0])
        for f in (0.5, 2.0):
            rows.append((f"T limit: u = {f} e(rho={rho:.3g}, T={T:.3g})", rho, f * u, T))
    rows.append(("hard: rho = 0 (Phantom stops)", 0.0, 1e15, 1e7))
    rows.append(("hard: T guess = 0 (Phantom stops)", 1.0, 1e15, 0.0))
    rows.append(("hard: after the stops", 1.0, 1e15, 1e7))
    return rows


def _grid16(work=None):
    """(regime, rho_cgs, T_K in the u slot, T_in): a (n_B, T) grid from below the table (n_B < 1e-8
    fm^-3: Phantom's edge extrapolation and ideal-gas continuations) to above it (n_B >= 1.496), T from
    T = 0 (the first, linear T cell) to above 74.989 MeV (Phantom: 'Invalid High Temperature')."""
    amu, fm = 1.660538921e-24, 1e-13
    mev = 1.1604e10
    rows = []
    for ln in (-9.5, -8.4, -8.0, -7.93, -6.1, -3.7, -1.2, -0.4, 0.1, 0.175, 0.3):
        for t in (0.0, 0.004, 0.09, 0.2, 0.5, 1.3, 6.2, 31.0, 74.0, 80.0):
            where = "n_B below table" if ln < -8 else "n_B above table" if ln >= math.log10(1.496) else "in table"
            where = "T above table" if t >= 74.989 else where
            rows.append((f"{where} log10 n_B={ln} T={t} MeV", 10.0 ** ln * amu / fm ** 3, t * mev, -1.0))
    return rows


GRIDS = {24: _grid24, 10: _grid10, 15: _grid15, 16: _grid16}


# ------------------------------------------------------------------------------------------------
# running the driver
# ------------------------------------------------------------------------------------------------
def _namelist(ieos: int, udist: float, umass: float, extra: dict, infile: str, istart: int) -> str:
    items = {"ieos": ieos, "udist": udist, "umass": umass, "infile": infile, "istart": istart, **extra}
    out = []
    for k, v in items.items():
        out.append(f"{k}='{v}'" if isinstance(v, str) else f"{k}={v!r}")
    return "&cfg\n " + ",\n ".join(out) + "\n/\n"


def _join(lines: list) -> str:
    """Phantom's messages for one row, repeats collapsed ('text (x3)')."""
    out: list = []
    for s in (ln.strip() for ln in lines):
        if not s:
            continue
        if out and out[-1][0] == s:
            out[-1][1] += 1
        else:
            out.append([s, 1])
    return " | ".join(s if n == 1 else f"{s} (x{n})" for s, n in out)


UNIT_NAMES = ("unit_density", "unit_pressure", "unit_velocity", "unit_ergg", "temperature_coef", "utime")


def run_driver(driver: Path, work: Path, ieos: int, rows_code: list, namelist: dict, udist: float, umass: float,
               header_only: bool = False):
    """[(status, message, values or None)] per row, and the driver's header lines (header_only: the
    unit factors Phantom set, {name: value}, from a one-row run)."""
    with open(work / "rows.txt", "w") as fh:
        fh.write(f"{len(rows_code)}\n")
        for r in rows_code:
            fh.write(" ".join(f"{v:.17e}" for v in r) + "\n")
    results: list = [None] * len(rows_code)
    header: dict = {}
    istart = 1
    while istart <= len(rows_code):
        (work / "cfg.nml").write_text(_namelist(ieos, udist, umass, namelist, "rows.txt", istart))
        # stdin closed: Phantom's Shen reader does read(5,*) after 'Invalid density' (EOF: it stops)
        p = subprocess.run([str(driver), "cfg.nml"], cwd=work, capture_output=True, text=True, timeout=3600,
                           stdin=subprocess.DEVNULL)
        pending: list = []
        last = istart - 1
        failed = None
        for line in (p.stdout + p.stderr).splitlines():
            if line.startswith("ROW "):
                f = line.split()
                i = int(f[1])
                vals = [float(x) for x in f[2:]]
                msg = _join(pending)
                results[i - 1] = ("ok_with_message" if msg else "ok", msg, vals)
                pending, last = [], i
            elif line.startswith("FAILIDX"):
                failed = int(line.split()[1])
            elif line.startswith("INIT ") or line.startswith("UNITS "):
                header[line.split()[0] + " "] = line
                if line.startswith("UNITS "):
                    pending = []
            elif line.strip() and not line.startswith("DONE"):
                pending.append(line)
        if header_only:
            return dict(zip(UNIT_NAMES, map(float, header["UNITS "].split()[1:]))), None
        if failed is None:
            if last != len(rows_code):
                raise SystemExit(f"driver stopped after row {last} without FAILIDX:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
            break
        msg = _join(pending)
        results[failed - 1] = (f"fatal_exit_{p.returncode}", msg, None)
        istart = failed + 1
    return results, header


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, str):
        return v
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.17e}"


COLUMNS = ["config", "case_id", "regime", "mode", "rho", "x", "y", "z", "u", "temp_in", "gamma_in", "mu_in",
           "X_local", "Z_local", "status", "ponrho", "spsound", "temperature", "pressure", "gamma_out", "mu_out",
           "messages"]
SETS_GAMMA_MU = {10: (True, True), 15: (False, False), 16: (False, False), 24: (False, False)}


def run(ieos: int, driver: Path, work: Path) -> None:
    if work.exists():
        shutil.rmtree(work)
    shas = write_tables(ieos, work)
    spec = TABLES[ieos]
    label, udist, umass = spec["units"]
    # Phantom's own unit factors (its utime differs from a Python sqrt(udist**3/(G umass)) by an ulp in
    # some units, which moves u by an ulp and T by far more where T(u) is ill-conditioned)
    probe, _ = run_driver(driver, work, ieos, [(1.0, 0.0, 0.0, 0.0, 1.0, 1.0)], {**spec["namelist"]}, udist,
                          umass, header_only=True)
    ut, unit_density, unit_ergg = probe["utime"], probe["unit_density"], probe["unit_ergg"]
    sets_g, sets_mu = SETS_GAMMA_MU[ieos]
    configs = spec.get("configs") or {f"{label.lower()}_synthetic": {}}
    meta_configs = {}
    all_results = []
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / f"eos{ieos:02d}.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(COLUMNS)
        for config, cfg_nl in configs.items():
            nl = {**spec["namelist"], **cfg_nl}
            grid = GRIDS[ieos](work)
            X, Z, gmw = nl.get("X_in", 0.74), nl.get("Z_in", 0.02), nl.get("gmw", 2.381)
            # inputs in code units; u slot: specific energy (ieos 16: temperature in K, Phantom's eni there)
            code = []
            for _, rho, u, tin in grid:
                ucode = u if ieos == 16 else u / unit_ergg
                code.append((rho / unit_density, 0.0, 0.0, 0.0, ucode, tin))
            results, header = run_driver(driver, work, ieos, code, nl, udist, umass)
            all_results += results
            units_line = header["UNITS "].split()[1:]
            drv_units = dict(zip(UNIT_NAMES, map(float, units_line)))
            assert drv_units["utime"] == ut and drv_units["unit_ergg"] == unit_ergg
            for k, ((regime, *_), inp, res) in enumerate(zip(grid, code, results)):
                status, msg, vals = res
                rho = inp[0]
                out = [""] * 6
                if vals is not None:
                    ponrho, cs, T, g, mu = vals
                    out = [ponrho, cs, T, ponrho * rho, g if sets_g else None, mu if sets_mu else None]
                w.writerow([config, k, regime, 0, *(_fmt(v) for v in inp[:6]), "", "", _fmt(X), _fmt(Z), status,
                            *(_fmt(v) for v in out), re.sub(r"\s+", " ", msg)])
            meta_configs[config] = {
                "namelist_parameters_set_before_init_eos": {
                    "ieos": ieos, "udist_in": udist, "umass_in": umass, "X_in": X, "Z_in": Z, "gmw": gmw,
                    **{k: v for k, v in nl.items() if k not in ("X_in", "Z_in", "gmw")}},
                "driver_header_after_init_eos": {"udist": udist, "umass": umass, **drv_units,
                                                 "init": header.get("INIT ", "").strip()},
            }
    meta = {
        "ieos": ieos,
        "made_by": "tests/data/make_tabulated_reference.py run (driver linked against Phantom's objects)",
        "phantom_commit": PHANTOM_COMMIT,
        "tables": {"writer": spec["writer"], "kwargs": spec["kwargs"], "model": spec["model"], "sha256": shas},
        "configs": meta_configs,
    }
    # small tables are committed beside the values; large ones are regenerated by the tests (sha256 checked)
    size = sum((work / n).stat().st_size for n in shas)
    keep = OUT / "tables" / f"ieos{ieos:02d}"
    if keep.exists():
        shutil.rmtree(keep)
    if size <= COMMIT_TABLES_BELOW:
        keep.mkdir(parents=True)
        for n in shas:
            shutil.copyfile(work / n, keep / n)
    meta["tables"]["committed"] = size <= COMMIT_TABLES_BELOW
    meta["tables"]["bytes"] = size
    (OUT / f"eos{ieos:02d}.json").write_text(json.dumps(meta, indent=1) + "\n")
    n_fatal = sum(r[0].startswith("fatal") for r in all_results)
    print(f"wrote {OUT / f'eos{ieos:02d}.csv'}: {len(all_results)} rows, {n_fatal} fatal, tables {size} bytes")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("tables")
    t.add_argument("ieos", type=int)
    t.add_argument("dir", type=Path)
    r = sub.add_parser("run")
    r.add_argument("ieos", type=int)
    r.add_argument("--driver", type=Path, required=True)
    r.add_argument("--work", type=Path, default=None)
    a = ap.parse_args(argv)
    if a.cmd == "tables":
        for name, sha in write_tables(a.ieos, a.dir).items():
            print(name, sha)
        return 0
    work = a.work or (a.driver.resolve().parent / f"work{a.ieos:02d}")
    run(a.ieos, a.driver.resolve(), work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
