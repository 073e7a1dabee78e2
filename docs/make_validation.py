"""Write docs/validation.md: the worst relative error of phantom-eos against Phantom's own numbers,
per ieos and quantity, recomputed now from the reference data.

    python docs/make_validation.py                 # ../shared beside the project, and tests/data
    python docs/make_validation.py --shared DIR    # another copy of the reference data
    python docs/make_validation.py --out FILE      # somewhere else than docs/validation.md

``python benchmarks/make_perf_docs.py`` runs it with every benchmark, all stamped with one commit
(``--commit``, default: git's HEAD).

Three tables, each made the way the tests make it (tests/phantom_reference.py and the per-EOS
tests' own parameter helpers), so the page shows the numbers the tests hold the models to:

1. ``SHARED/reference/eosNN.csv``: Phantom's equationofstate on grids of inputs, per ieos;
2. real Phantom dumps with Phantom's per-particle values (``*.eosref.csv``): ``SHARED/dumps`` and
   ``tests/data`` (the latter ships with the project);
3. the stored-vs-recomputed comparison of the dumps that store P or T.

Without ``SHARED`` the page says so and holds what ``tests/data`` gives.  Relative error is
|ours - Phantom| / max(|ours|, |Phantom|), 0 where equal (tests/phantom_reference.py).
"""
from __future__ import annotations

import argparse
import csv
import datetime as _dt
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

QUANTITIES = ("pressure", "sound_speed", "temperature", "gamma", "mu")
SHORT = {"pressure": "P", "sound_speed": "cs", "temperature": "T", "gamma": "gamma", "mu": "mu"}

def _excluded_ieos12(rows):
    import test_idealplusrad

    return test_idealplusrad._pathological(rows)[0]


def _unresolved_ieos20(rows):
    # tests/test_gasradrec.py::test_matches_phantom: below 1 K Phantom's stopping test is an absolute
    # 1e-15 K, so its T is not resolved relatively there (those rows are held to that absolute bound)
    return ~(rows["temperature"] >= 1.0)


#: how the tests compare each ieos's reference grid, where it differs from the default (every mode,
#: no extra parameters, every quantity, every row Phantom answered; tests/test_reference_closed_forms.py):
#: ``extra``: (test module, its helper giving parameters the namelist does not hold); ``modes``;
#: ``columns``: the quantities compared; ``exclude``: (rows -> mask of rows left out, why)
REFERENCE_RUNS = {
    8: {"columns": ("pressure", "sound_speed", "temperature"),
        "why": "gamma not compared: Phantom does not return it for ieos 8 (the reference echoes gamma_in)"},
    9: {"extra": ("test_piecewise", "preset_from_namelist"), "columns": ("pressure", "sound_speed", "temperature"),
        "why": "gamma not compared: Phantom does not return it for ieos 9 (the reference echoes gamma_in)"},
    12: {"exclude": _excluded_ieos12,
         "why": "rows left out as tests/test_idealplusrad.py leaves them out and checks them apart: rho = 0, "
                "u < 0, Phantom unconverged or NaN, u*rho subnormal in Phantom's residual"},
    20: {"exclude": _unresolved_ieos20,
         "why": "rows with Phantom's T < 1 K left out (its absolute 1e-15 K stopping test; tests/test_gasradrec.py "
                "holds them to that absolute bound)"},
    22: {"extra": ("test_hiir", "_uion_for_config"), "modes": (0, 1, 3),
         "why": "mode 2 (no u) left out: it stops Phantom (tested apart)"},
    23: {"extra": ("test_tillotson", "_materials")},
}


def _fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    if x == 0:
        return "0"
    if not np.isfinite(x):
        return str(x)
    return f"{x:.2g}"


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def reference_table(shared: Path) -> list[str]:
    """Table 1 (markdown lines), or a line saying the grids are absent."""
    import importlib

    import phantom_reference as pr

    from phantomeos_cli.eos import get_model, supported

    ref = shared / "reference"
    if not ref.is_dir():
        return [f"`{ref}` is absent on the machine this page was made on: no reference grid was compared."]
    pr.REFERENCE = ref
    pr.load.cache_clear()
    lines = ["| ieos | EOS | rows | " + " | ".join(f"worst {SHORT[q]}" for q in QUANTITIES) +
             " | rows left out | promised | within |",
             "|---|---|---|" + "---|" * len(QUANTITIES) + "---|---|---|"]
    notes = []
    for f in sorted(ref.glob("eos[0-9][0-9].csv")):
        ieos = int(f.stem[3:])
        if ieos not in supported():
            continue
        spec = REFERENCE_RUNS.get(ieos, {})
        modes = spec.get("modes", (0, 1, 2, 3))
        extra = None
        if "extra" in spec:
            module, helper = spec["extra"]
            extra = getattr(importlib.import_module(module), helper)
        rows, ours = pr.run_reference(ieos, modes=modes, extra_params=extra)
        sel = np.isin(np.asarray(rows["mode"]), modes)
        left_out = ~sel
        if "exclude" in spec:
            left_out = left_out | spec["exclude"](rows)
        report = pr.compare(rows, ours, select=~left_out, columns=spec.get("columns"))
        model = get_model(ieos)
        worst = max((r[0] for r in report.values()), default=float("nan"))
        count = max((r[2] for r in report.values()), default=0)
        cells = [_fmt(report[q][0]) if q in report else "" for q in QUANTITIES]
        ok = "yes" if worst <= model.tolerance else "**no**"
        mark = ""
        if "why" in spec:
            notes.append((ieos, spec["why"]))
            mark = f" [{len(notes)}]"
        lines.append(f"| {ieos} | {model.name} | {count} | " + " | ".join(cells) +
                     f" | {int(np.count_nonzero(left_out))}{mark} | {model.tolerance:g} | {ok} |")
    lines += [""] + [f"[{i}] ieos {k}: {w}." + ("  " if i < len(notes) else "") for i, (k, w) in enumerate(notes, 1)]
    return lines


def _load_ref(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] not in ("", "nan") else np.nan for r in rows]) for k in rows[0]}


def dump_cases(folders) -> list[tuple[Path, Path]]:
    out = []
    for folder in folders:
        if not folder.is_dir():
            continue
        for ref in sorted(folder.glob("*/*.eosref.csv")):
            stem = ref.name[: -len(".eosref.csv")]
            for dump in (ref.with_name(stem), ref.with_name(stem + ".h5")):
                if dump.exists():
                    out.append((dump, ref))
    return out


def dumps_tables(folders, root_names: dict) -> tuple[list[str], list[str]]:
    """Tables 2 and 3 (markdown lines)."""
    import phantom_reference as pr

    from phantomeos_cli.pipeline import recompute_dump

    t2 = ["| dump | ieos | N | worst rho | worst P | worst cs | worst T | worst gamma | worst mu | promised | within |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    t3 = ["| dump | ieos | quantity | particles compared | max rel diff | over `STORED_RTOL` |",
          "|---|---|---|---|---|---|"]
    for dump, ref in dump_cases(folders):
        want = _load_ref(ref)
        res = recompute_dump(dump)
        name = f"{root_names[next(f for f in root_names if f in dump.parents)]}/{dump.parent.name}/{dump.name}"
        if not np.array_equal(res.index, want["index"].astype(int)):
            t2.append(f"| {name} | {res.ieos} | {res.index.size} | rows differ from Phantom's | | | | | | | **no** |")
            continue
        checks = {"rho": ("rhogas" if "rhogas" in want else "rho", res.density),
                  "P": ("P", res.result["pressure"]), "cs": ("cs", res.result["sound_speed"])}
        if "temperature" in res.result:
            checks["T"] = ("T", res.result["temperature"])
        for key in ("gamma", "mu"):
            if key in res.result and f"{key}_eos" in want:
                checks[key] = (f"{key}_eos", res.result[key])
        errs = {k: float(pr.relative_error(ours, want[col]).max()) for k, (col, ours) in checks.items()}
        tol = max(res.model.tolerance, 1e-14)  # as tests/test_validate_dumps.py holds them
        ok = "yes" if max(errs.values()) <= tol else "**no**"
        t2.append(f"| {name} | {res.ieos} | {res.index.size} | " +
                  " | ".join(_fmt(errs.get(k)) for k in ("rho", "P", "cs", "T", "gamma", "mu")) +
                  f" | {tol:g} | {ok} |")
        for q, r in (res.stored or {}).items():
            t3.append(f"| {name} | {res.ieos} | {q} | {r['n_compared']} | {_fmt(r['max_rel_diff'])} | {r['n_over']} |")
    if len(t3) == 2:
        t3 = ["None of the dumps compared stores P or T."]
    return t2, t3


def derived_table(shared: Path) -> list[str]:
    """Section 4: the derived quantities against Phantom's own routines (tests/derived_reference.py)."""
    import derived_reference as dref
    from test_derived import TOL

    dref.DERIVED = shared / "reference" / "derived"
    dref.load.cache_clear()
    if not dref.have():
        return [f"`{dref.DERIVED}` absent: no derived quantity was compared."]
    lines = ["| file | Phantom routine | quantity | rows | worst, our kernel at Phantom's T | held to | "
             "worst, compute() from rho, u | held to |", "|---|---|---|---|---|---|---|---|"]
    routine = {"entropy.csv": "eos::entropy (ientropy 1: ieos 2; 2: ieos 12)",
               "saha.csv": "ionisation_fraction (T of ieos 2 and 12)",
               "ieos20_ionisation.csv": "get_xion, get_erec_components (ieos 20, irecomb 0-3)"}
    for name, qs in dref.FILES.items():
        k = dref.compare(name, "kernel")
        c = dref.compare(name, "compute")
        for q in qs:
            lines.append(f"| `{name}` | {routine[name]} | `{q}` | {k[q][1]} | {_fmt(k[q][0])} | "
                         f"{TOL[(name, 'kernel')]:.0e} | {_fmt(c[q][0])} | {TOL[(name, 'compute')]:.0e} |")
    lines += ["", f"Relative error |ours - Phantom| / max(|Phantom|, floor), floor {dref.FRACTION_FLOOR:g} for "
              "fractions (Phantom's far tails are rounding residue) and 1e-12 of the full-recombination energy "
              "for e_rec; rows with `expectation = match` only (the skipped ones sit exactly on the H2 fit's "
              "switch at log10 rho = -9.4, where one ulp of log10 decides the branch). \"kernel\": our routine "
              "at Phantom's own T and P (the routine alone). \"compute()\": our EOS's T or P feeds it, so the "
              "EOS's solver tolerance enters (ieos 20: 1e-10 in T)."]
    return lines


def derived_shipped_table() -> list[str]:
    """Section 4b: Phantom-made values shipped in tests/data/derived_phantom (see its README)."""
    import csv

    from phantomeos_cli import compute
    from phantomeos_cli.eos.derived import entropy, saha
    from phantomeos_cli.testing.lombardi_tables import lombardi_grid, write_lombardi_table

    data = ROOT / "tests" / "data" / "derived_phantom"

    def load(name):
        with open(data / name, newline="") as fh:
            rows = list(csv.DictReader(fh))
        return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}

    def rel(a, b, floor=0.0):
        return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), floor)))

    lines = ["| file | Phantom routine | quantity | rows | worst relative error |", "|---|---|---|---|---|"]
    d = load("saha.csv")
    o = saha.ionisation_fraction(d["rho_cgs"], d["T"], d["X"], d["Y"])
    for q, col in (("x_HII", "xh1"), ("x_HeII", "xhe1"), ("x_HeIII", "xhe2")):
        lines.append(f"| `saha.csv` | ionisation_fraction, X 0.5-0.9, Z 0-0.04 | `{q}` | {d['T'].size} | "
                     f"{_fmt(rel(o[q], d[col], 1e-12))} |")
    d = load("entropy.csv")
    for i in (1, 2):
        m = d["ientropy"] == i
        s = entropy.entropy(d["rho_cgs"][m], d["P_cgs"][m], d["mu"][m], i)
        lines.append(f"| `entropy.csv` | eos::entropy, ientropy {i} | `entropy` | {int(m.sum())} | "
                     f"{_fmt(rel(s, d['entropy'][m]))} |")
    with open(ROOT / "tests" / "data" / "tabulated" / "mesa_entropy.csv", newline="") as fh:
        mrows = list(csv.DictReader(fh))
    for cfg in dict.fromkeys(r["config"] for r in mrows):
        rs = [r for r in mrows if r["config"] == cfg]
        rho, eint, want = (np.array([float(r[k]) for r in rs]) for k in ("rho", "eint", "entropy"))
        tab = ROOT / "tests" / "data" / "tabulated" / "tables" / "ieos10"
        s = compute(10, rho, u=eint, params={"X": float(rs[0]["X"]), "Z": float(rs[0]["Z"])}, tables=tab,
                    quantities=["entropy"])["entropy"]
        lines.append(f"| `tabulated/mesa_entropy.csv` | eos::entropy, ientropy 3 (ieos 10, {cfg}, synthetic tables) | "
                     f"`entropy` | {rho.size} | {_fmt(rel(s, want))} ({int(np.sum(s == want))} of {rho.size} "
                     f"bit-identical) |")
    d = load("opacity.csv")
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        write_lombardi_table(tmp, lombardi_grid())
        r = compute(24, d["rho_cgs"], u=d["u_cgs"], tables=tmp, quantities=["kappa_bar", "kappa_part"])
    for q in ("kappa_bar", "kappa_part"):
        same = int(np.sum(r[q] == d[q]))
        lines.append(f"| `opacity.csv` | getopac_opdep (in range, off the table, nodes) | `{q}` | {d[q].size} | "
                     f"{_fmt(rel(r[q], d[q]))} ({same} of {d[q].size} bit-identical) |")
    lines += ["", "Saha fractions with an absolute floor of 1e-12 (rounding residue in the far tails). The "
              "opacity rows include Phantom's linear extrapolation off the table, negative on some rows."]
    return lines


def exact_mode_table(n: int = 60) -> list[str]:
    """Section 5: ieos 20's sound speed and gamma, Phantom-faithful and exact mode, against mpmath."""
    from oracles.derived import gasradrec_cs2_mpmath

    from phantomeos_cli import compute
    from phantomeos_cli.eos.gasradrec.ionization import eion_for

    rng = np.random.default_rng(20)
    rho = 10 ** rng.uniform(-14, 0, n)
    u = 10 ** rng.uniform(10.5, 15, n)
    r = compute(20, rho, u=u, params={"X": 0.7, "Z": 0.02},
                quantities=["temperature", "sound_speed", "sound_speed_exact", "gamma", "gamma_exact"])
    ok = np.isfinite(r["temperature"])
    err = {k: [] for k in ("cs", "cs_exact", "gamma", "gamma_exact")}
    for i in np.flatnonzero(ok):
        cs2, gam = gasradrec_cs2_mpmath(rho[i], r["temperature"][i], 0.7, 0.28, eion_for(0))
        err["cs"].append(abs(r["sound_speed"][i] / np.sqrt(cs2) - 1))
        err["cs_exact"].append(abs(r["sound_speed_exact"][i] / np.sqrt(cs2) - 1))
        err["gamma"].append(abs(r["gamma"][i] / gam - 1))
        err["gamma_exact"].append(abs(r["gamma_exact"][i] / gam - 1))
    med = {k: float(np.median(v)) for k, v in err.items()}
    mx = {k: float(np.max(v)) for k, v in err.items()}
    return ["| quantity | mode | points | worst relative error | median |", "|---|---|---|---|---|",
            f"| cs | Phantom's (default `sound_speed`) | {int(ok.sum())} | {_fmt(mx['cs'])} | {_fmt(med['cs'])} |",
            f"| cs | exact (`sound_speed_exact`) | {int(ok.sum())} | {_fmt(mx['cs_exact'])} | "
            f"{_fmt(med['cs_exact'])} |",
            f"| gamma | Phantom's (default `gamma`) | {int(ok.sum())} | {_fmt(mx['gamma'])} | {_fmt(med['gamma'])} |",
            f"| gamma | exact (`gamma_exact`) | {int(ok.sum())} | {_fmt(mx['gamma_exact'])} | "
            f"{_fmt(med['gamma_exact'])} |",
            "", f"{n} random (rho, u), log10 rho in [-14, 0], log10 u in [10.5, 15] (seed 20), X = 0.7, Z = 0.02, "
            "irecomb 0; the reference is the same fit differentiated by mpmath at 40 digits "
            "(tests/oracles/derived.py), at the temperature ieos 20's solve found. Phantom's cs is not the "
            "exact derivative of its own fit: its dxion lacks the 1/ln 10 of d log10 T/dT and its "
            "d(1/mu)/d ln rho is taken per log10 rho, so where fractions change it is off by up to the figure "
            "above; where they saturate the two agree to its forward differences (~1e-9)."]


def make_page(shared: Path, commit: str | None = None) -> str:
    import phantomeos_cli
    from phantomeos_cli.analysis.stored import STORED_RTOL

    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    shared_ok = shared.is_dir()
    data = ROOT / "tests" / "data"
    folders = ([shared / "dumps"] if shared_ok else []) + [data]
    root_names = {shared / "dumps": "shared/dumps", data: "tests/data"}
    t1 = reference_table(shared)
    t2, t3 = dumps_tables(folders, root_names)
    lines = [
        "# Validation against Phantom", "",
        f"Generated by `python docs/make_validation.py` on {now}, phantom-eos {phantomeos_cli.__version__} "
        f"(commit {commit or _git_commit()}), Python {platform.python_version()}, numpy {np.__version__}; "
        "nothing on this page is typed by hand. Rerun it after changing a model.", "",
        "Relative error is |ours - Phantom| / max(|ours|, |Phantom|) (0 where equal), the worst over every "
        "particle or input row Phantom answered. \"promised\" is the model's registry `tolerance`, what the "
        "tests hold it to (for dumps at least 1e-14).", "",
    ]
    if not shared_ok:
        lines += [f"!!! warning \"Reference data absent\"\n    `{shared}` (Phantom's reference grids and dumps, "
                  f"kept beside the project as `../shared`) was not present when this page was made: tables 1 "
                  f"and the `shared/dumps` rows are missing. The rows from `tests/data`, which ship with the "
                  f"project, are below.", ""]
    lines += ["## 1. Phantom's equationofstate on grids of inputs", "",
              "`shared/reference/eosNN.csv`: inputs and Phantom's outputs per configuration and mode "
              "(see that folder's README). Empty cells: the EOS does not yield the quantity, or Phantom's "
              "table has no value for it.", ""] + t1
    lines += ["", "## 2. Real Phantom dumps", "",
              "Dumps written by Phantom with the P, cs, T (and rho, gamma, mu) that Phantom's own EOS code "
              "computed after reading the same dump (`*.eosref.csv`), recomputed here from the dump file.",
              ""] + t2
    lines += ["", "## 3. Stored columns", "",
              f"Dumps that store `pressure` or `temperature` (Phantom writes them for some EOS), against our "
              f"recomputation from the dump: these are not a validation (Phantom stored them from its float64 "
              f"h and, after the first step, mid-step), see [the output file](output.md#stored-columns). "
              f"`STORED_RTOL` = {STORED_RTOL:g}.", ""] + t3
    lines += ["", "## 4. Derived quantities", "",
              "`shared/reference/derived`: Phantom's own entropy, Saha ionisation fractions, ieos 20's "
              "ionisation fractions and recombination energy (see that folder's README), against "
              "`phantomeos_cli.eos.derived`.", ""] + derived_table(shared)
    lines += ["", "Phantom-made values shipped with the project (`tests/data/derived_phantom`, see its README: "
              "other compositions, both entropy forms on random inputs, the Lombardi opacities):", ""]
    lines += derived_shipped_table()
    lines += ["", "## 5. ieos 20: Phantom's derivatives and the exact mode", "",
              "The opt-in `sound_speed_exact`, `gamma_exact` (complex-step derivatives of the same fit, "
              "[derived quantities](derived.md)) and the default, Phantom-faithful `sound_speed`, `gamma`, both "
              "against a 40-digit reference.", ""] + exact_mode_table()
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path,
                    default=Path(os.environ.get("PHANTOM_EOS_SHARED", ROOT.parent / "shared")))
    ap.add_argument("--out", type=Path, default=HERE / "validation.md")
    ap.add_argument("--commit", default=None, help="the commit stamped on the page (default: git's HEAD)")
    args = ap.parse_args(argv)
    text = make_page(args.shared, args.commit)
    args.out.write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
