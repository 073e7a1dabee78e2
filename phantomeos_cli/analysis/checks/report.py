"""The report of ``phantom-eos check``: :class:`Check` (one check) and :class:`DumpCheck` (every check of a
dump, what was assumed, the JSON and text forms), the statuses and exit codes."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SCHEMA = "phantom-eos-check"
#: 2: per dump ``assumptions`` (every --set override, every default, every check that did not apply and why);
#: the stored check's ``scale``; the physics checks ``disc_hydrostatic``, ``composition``, ``virial``
SCHEMA_VERSION = 2

EXIT_OK = 0  #: every check passed (warnings allowed, unless --strict)
EXIT_FAILED = 1  #: a check failed (or, with --strict, warned)
EXIT_USAGE = 2  #: click's usage errors
EXIT_UNREADABLE = 3  #: a dump could not be read or evaluated (wins over EXIT_FAILED)

PASS, WARN, FAIL, NA, ERROR = "pass", "warn", "fail", "n/a", "error"
_RANK = {NA: 0, PASS: 0, WARN: 1, FAIL: 2, ERROR: 3}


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
    #: what the verdict rests on besides the dump: [{kind, name, text, ...}], kind one of 'override'
    #: (a --set value), 'default' (Phantom's default replaced a value the run did not give), 'not_applied'
    #: (a check that did not apply, and why), 'assumed' (any other choice the checks made)
    assumptions: list = field(default_factory=list)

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
                       "warnings": list(self.warnings), "assumptions": list(self.assumptions)})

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
        if self.assumptions:
            out.append("  assumed:")
            out += [f"    - {a['text']}" for a in self.assumptions]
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
