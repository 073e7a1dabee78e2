"""What is decided once per dump (:func:`plan`: the .in file, ieos, parameters, the columns the EOS
needs, the selection) and how a chunk of file rows is evaluated with it (:class:`Plan`)."""
from __future__ import annotations

import os
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import parallel
from .api import EOSResult, normalise_quantities
from .density import (
    check_density_header,
    check_types,
    gas_density,
    gas_rows,
    row_masses,
    small_grain_dustfrac_columns,
)
from .eos.registry import EOSModel, as_ieos, get_model
from .errors import DumpReadError, MissingInputError, PhantomEOSError
from .io.dump import Chunk, Dump
from .io.frames import as_dump
from .io.infile import infile_for_dump, read_infile
from .params import Params, resolve

if TYPE_CHECKING:
    import pandas as pd

    from .selection import Selection

#: rows per chunk: large enough that per-chunk overhead is small (~0.1 ms against ~1 ms of work
#: at 4 ns/particle), small enough that a chunk's inputs and outputs (~100 bytes/particle, ~26 MB)
#: times the chunks in flight stay far below memory; ``--chunk`` changes it
DEFAULT_CHUNK = 1 << 18

FLAG_H_NONFINITE = "h is NaN or inf in the dump: no density; every output NaN (kept as a row, counted)"


@dataclass
class ChunkResult:
    """EOS values for the gas rows of one chunk of file rows [start, stop)."""

    start: int
    stop: int
    rows: np.ndarray  # positions within the chunk of the gas rows (0-based)
    index: np.ndarray  # their 1-based positions in the file
    density: np.ndarray
    itype: np.ndarray | None  # their types (None: all type 1)
    massoftype: np.ndarray
    result: EOSResult
    stored: dict  # {quantity: stored values of the gas rows} for the comparison
    seconds: dict  # {'read': s, 'density': s, 'eos': s} spent on this chunk

    @property
    def n(self) -> int:
        return int(self.index.shape[0])

    @property
    def mass(self) -> np.ndarray:
        """Particle masses of the gas rows, code units."""
        if self.itype is None:
            return np.full(self.n, self.massoftype[0])
        return self.massoftype[np.asarray(self.itype, dtype=np.int64) - 1]


def _run_stored_u(model: EOSModel, infile: Mapping) -> bool:
    """Did the run store u (a non-isothermal build)?  Certain when the EOS needs u (it cannot run in an
    ISOTHERMAL build); otherwise the .in tells: Phantom writes ipdv_heating/ishock_heating only when
    the build is not isothermal (write_options_eos)."""
    if "u" in model.needs:
        return True
    return any(k in infile for k in ("ipdv_heating", "ishock_heating"))


def decide_ieos(dump: Dump, infile: Mapping, overrides: Mapping, warnings: list,
                infile_path: str | os.PathLike | None = None) -> int:
    """``--set ieos`` > .in > header; warn when the header and the .in disagree."""
    hdr = dump.header.get("ieos")
    inf = infile.get("ieos")
    if inf is not None:
        inf = as_ieos(inf, f"{infile_path}: ieos")
    if "ieos" in overrides:
        return as_ieos(overrides["ieos"], "--set ieos")
    if inf is not None:
        if hdr is not None and int(hdr) != inf:
            warnings.append(f"ieos differs: header {int(hdr)}, {infile_path} {inf}; using the .in value "
                            f"(Phantom's analysis tools do the same); override with --set ieos=N")
        return inf
    if hdr is None:
        raise DumpReadError(f"{dump.path}: header has no 'ieos' and no .in file was found; "
                            f"give --infile RUN.in or --set ieos=N")
    return int(hdr)


def _header_vs_infile(model: EOSModel, dump: Dump, infile: Mapping, params: Params, warnings: list) -> None:
    """Warn where a parameter is in both header and .in with different values."""
    for spec in model.parameters:
        if spec.header_key and spec.infile_key and spec.header_key in dump.header and spec.infile_key in infile:
            try:
                a = float(dump.header[spec.header_key])
                b = float(str(infile[spec.infile_key]).replace("d", "e").replace("D", "e"))
            except ValueError:
                continue
            if not np.isclose(a, b, rtol=1e-6, atol=0):
                warnings.append(f"{spec.name}: header {a!r} vs .in {b!r}; using {params.sources[spec.name]} value")


def _header_keys_missing(model: EOSModel, dump: Dump, params: Params, warnings: list) -> None:
    """Warn when a parameter Phantom reads from the dump header is absent there and took its default
    (unless an input the dump has makes it unused: ParamSpec.unused_with).

    Phantom writes some keys only for the ieos the run used (istrat, alpha_z, beta_z, z0: ieos 7 only),
    so re-reading a dump with another ieos (from the .in or --set) meets headers without them; where
    Phantom then stops, the ParamSpec says so (missing_header_note); we go on with the defaults."""
    specs = [s for s in model.parameters
             if s.header_key and s.header_key not in dump.header and params.sources.get(s.name) == "default"
             and not (s.unused_with and dump.has(s.unused_with))]
    missing = [s.name for s in specs]
    if missing:
        notes = "; ".join(s.missing_header_note for s in specs if s.missing_header_note)
        stop = f" ({notes})" if notes else ""
        warnings.append(f"{', '.join(missing)}: not in the dump header{stop}; using Phantom's defaults "
                        f"({', '.join(f'{n}={params.values[n]!r}' for n in missing)}); give them with --set")


def _named(exc: PhantomEOSError, dump: Dump) -> PhantomEOSError:
    """The same error, its message starting with the dump's path (every one-line error names its file)."""
    return exc if str(dump.path) in str(exc) else type(exc)(f"{dump.path}: {exc}")


def _infile(dump: Dump, infile, warns: list):
    """(path or None, parsed dict) of the run's .in file (see :func:`plan`)."""
    if infile is None:
        path = infile_for_dump(dump.path)
        if path is None:
            warns.append(f"no .in file found beside {dump.path.name}; parameters only in the .in file "
                         f"(mu, X, Z, ...) take Phantom's defaults; give --infile RUN.in")
            return None, {}
        return path, read_infile(path)
    if infile is False:
        return None, {}
    if isinstance(infile, Mapping):
        return None, dict(infile)
    path = Path(infile)
    return path, read_infile(path)


@dataclass
class Plan:
    """Everything decided once for a dump; :meth:`evaluate` applies it to chunks of rows."""

    dump: Dump
    ieos: int
    model: EOSModel
    params: Params
    quantities: tuple
    infile_path: Path | None
    warnings: list
    u_mode: str | None  # 'column' (the dump's u), 'zero' (a small dump of a u-storing run), None
    use_xyz: bool
    sinks: np.ndarray | None
    use_temperature: bool  # the dump's stored temperature goes to the model (guess / state)
    dust_columns: list
    stored_columns: list  # stored EOS columns to compare with (pressure, temperature)
    tables: object = None
    strict: bool = False
    selection: object = None  # a phantomeos_cli.selection.Selection, or None: every gas particle
    sinks_all: np.ndarray | None = None  # sinks for the selection's r_sinkN
    kinematics: object = None  # eos.derived.kinematics.Context when mach, h_over_r or toomre_q is asked
    composition: dict | None = None  # X, Z for Saha's fractions of an EOS without its own (--set X=, Z=)
    before: object = None  # the selection's part decided from dump columns alone (selection_eos.py)
    after: object = None  # its part decided from EOS values (selection_eos.AfterEOS), or None

    @property
    def eos_quantities(self) -> tuple:
        """The quantities evaluated: those asked for, then those the selection's part after the EOS needs."""
        return self.quantities if self.after is None else self.after.evaluated(self.quantities)

    @property
    def temperature_start(self) -> str | None:
        """Where an iterative EOS starts its temperature solve (:func:`temperature_start`)."""
        return temperature_start(self.model, self.use_temperature)

    def kept_rows(self, chunk: Chunk) -> np.ndarray:
        """Bool mask of ``chunk``'s rows that are gas (h > 0) and that the selection, if any, keeps
        (``chunk`` holds at least :attr:`selection_columns`)."""
        keep = gas_rows(chunk.columns.get("itype"), chunk.columns["h"])
        if self.before is not None:
            keep &= self.before.mask(chunk.columns, chunk.index, self.sinks_all, self.dump.massoftype(),
                                        self.dump.units.udist, float(self.dump.header.get("hfact", float("nan"))))
        return keep

    @property
    def selection_columns(self) -> list[str]:
        """Columns read first, to decide which rows are evaluated (h and itype, and the selection's)."""
        cols = ["h"] + (["itype"] if "itype" in self.dump.source.dtypes else [])
        if self.before is not None:
            cols += sorted(c for c in self.before.columns if c in self.dump.source.dtypes)
        return list(dict.fromkeys(cols))

    @property
    def columns(self) -> list[str]:
        """File columns read for each chunk."""
        cols = ["h"]
        if "itype" in self.dump.source.dtypes:
            cols.append("itype")
        if self.u_mode == "column":
            cols.append("u")
        if self.use_xyz:
            cols += ["x", "y", "z"]
        if self.use_temperature:
            cols.append("temperature")
        cols += self.dust_columns + self.stored_columns
        if self.kinematics is not None:
            cols += ["x", "y", "z", "vx", "vy", "vz"]
        if self.after is not None:
            cols += sorted(c for c in self.after.columns if c in self.dump.source.dtypes)
        return list(dict.fromkeys(cols))

    def read(self, start: int, stop: int, have: dict | None = None) -> Chunk:
        """Rows [start, stop) of the plan's columns (``have``: columns already read for those rows)."""
        have = have or {}
        rest = [c for c in self.columns if c not in have]
        chunk = next(self.dump.chunks(rest, stop - start, start, stop))
        chunk.columns.update({k: v for k, v in have.items() if k in self.columns})
        return chunk

    def evaluate(self, chunk: Chunk, keep: np.ndarray | None = None) -> ChunkResult:
        """EOS values for the gas rows of ``chunk`` (and of those, the ones ``keep`` marks)."""
        from .api import evaluate
        from .eos.registry import EOSState
        from .eos.tables import run_directories

        t0 = time.perf_counter()
        c = chunk.columns
        h = c["h"]
        itype = c.get("itype")
        gas = gas_rows(itype, h)
        if keep is not None:
            gas &= keep
        n = int(np.count_nonzero(gas))
        every = n == h.shape[0]  # every row kept (gas only, no selection): the columns as read, views, no gather
        rows = np.arange(n) if every else np.flatnonzero(gas)
        take = slice(None) if every else rows
        hfact, mot = check_density_header(self.dump)
        it = None if itype is None else itype[take]
        check_types(self.dump, it)
        hr = h[take]
        bad_h = ~np.isfinite(hr)

        def col(name):
            return np.ascontiguousarray(c[name][take], dtype=np.float64)

        state = EOSState(rho=None, units=self.dump.units, quantities=frozenset(self.eos_quantities))
        if self.model.from_h and not self.dust_columns:
            # rho is formed in the model's compiled pass, fused with the EOS
            state.h, state.itype, state.massoftype, state.hfact = hr, it, mot, hfact
        else:
            total = None
            if self.dust_columns:
                total = np.zeros(n)
                for name in self.dust_columns:
                    total = total + col(name)
            rho = gas_density(row_masses(mot, it), hfact, hr, total)
            if bad_h.any():
                rho[bad_h] = np.nan
            state.rho = rho
        t1 = time.perf_counter()
        if self.u_mode == "column":
            state.u = col("u")
        elif self.u_mode == "zero":
            state.u = np.zeros(n)
        if self.use_xyz:
            if self.model.from_h:
                state.x, state.y, state.z = col("x"), col("y"), col("z")
            else:
                state.xyz = np.column_stack([c[k][take] for k in "xyz"]).astype(np.float64, copy=False)
        state.sinks = self.sinks
        if self.use_temperature:
            state.temperature = col("temperature")
        if self.tables is not None:
            state.extra["tables"] = self.tables
        if self.composition:
            state.extra["composition"] = self.composition
        if self.kinematics is not None:  # mach, h_over_r, toomre_q (eos/derived/kinematics.py)
            state.extra["kinematics"] = self.kinematics
            state.extra["kinematics_xyz"] = np.column_stack([col(k) for k in "xyz"])
            state.extra["kinematics_v"] = np.column_stack([col(k) for k in ("vx", "vy", "vz")])
        try:
            with run_directories([self.dump.path.parent]):
                res = evaluate(self.model, state, self.params, self.eos_quantities)
        except PhantomEOSError as exc:
            raise _named(exc, self.dump) from None
        if bad_h.any():
            _reflag(res, FLAG_H_NONFINITE, bad_h)
        if self.after is not None:  # the selection's part on EOS values
            res, rows, it = self.after.apply(self, c, rows, chunk.index, res, it)
        if self.strict and res.flags:
            from .errors import StrictModeError

            detail = "; ".join(f"{v} particle(s): {k}" for k, v in res.flags.items())
            raise StrictModeError(f"{self.dump.path}: ieos={self.ieos}: {detail} (drop --strict to get NaN for "
                                  f"these particles)")
        t2 = time.perf_counter()
        if rows.shape[0] != n:  # the selection's part on EOS values dropped rows
            take = rows
        stored = {q: np.asarray(c[q][take], dtype=np.float64) for q in self.stored_columns if q in res}
        return ChunkResult(start=chunk.start, stop=chunk.stop, rows=rows, index=chunk.index[take],
                           density=res.density, itype=it, massoftype=mot, result=res, stored=stored,
                           seconds={"read": 0.0, "density": t1 - t0, "eos": t2 - t1})

    def select(self, start: int, stop: int) -> tuple[int, int, np.ndarray | None, dict]:
        """(first, stop, keep, columns): the part of rows [start, stop) holding selected gas rows,
        which of its rows they are, and the columns read for it; only the selection's own columns
        (and h, itype) are read for this (first == stop: nothing selected, no EOS input is read)."""
        if self.before is None:
            return start, stop, None, {}
        c = next(self.dump.chunks(self.selection_columns, stop - start, start, stop))
        keep = self.kept_rows(c)
        hit = np.flatnonzero(keep)
        if hit.size == 0:
            return start, start, keep[:0], {}
        a, b = int(hit[0]), int(hit[-1]) + 1
        return start + a, start + b, keep[a:b], {k: v[a:b] for k, v in c.columns.items()}

    def evaluate_range(self, bounds: tuple[int, int]) -> ChunkResult:
        t0 = time.perf_counter()
        a, b, keep, have = self.select(*bounds)
        if a == b:
            return self._empty(a)
        chunk = self.read(a, b, have)
        t1 = time.perf_counter()
        from .responsive import evaluate_responsively  # in blocks, with stop checks, when the chunk is long

        out = evaluate_responsively(self, chunk, keep)
        out.seconds["read"] = t1 - t0
        return out

    def _empty(self, at: int) -> ChunkResult:
        """A chunk where nothing is selected: no rows, nothing read but the selection's columns."""
        from .api import EOSResult

        res = EOSResult({q: np.empty(0) for q in self.quantities})
        res.flags, res.flag_masks, res.warnings, res.extra = {}, {}, [], {}
        res.iterations = np.empty(0, dtype=np.int64) if self.model.iterative else None
        res.converged = np.empty(0, dtype=bool) if self.model.iterative else None
        res.density, res.ieos, res.units, res.params, res.model = (np.empty(0), self.ieos, self.dump.units,
                                                                    self.params, self.model)
        empty = np.empty(0, dtype=np.int64)
        return ChunkResult(start=at, stop=at, rows=empty, index=empty, density=np.empty(0), itype=None,
                           massoftype=self.dump.massoftype(), result=res, stored={},
                           seconds={"read": 0.0, "density": 0.0, "eos": 0.0})

    def ranges(self, chunk: int = DEFAULT_CHUNK) -> list[tuple[int, int]]:
        chunk, n = max(int(chunk), 1), self.dump.n_rows
        return [(a, min(a + chunk, n)) for a in range(0, n, chunk)]

    def results(self, chunk: int = DEFAULT_CHUNK, threads: int | None = None,
                width: parallel.WidthControl | None = None) -> Iterator[ChunkResult]:
        """Every chunk's result, in file order, on ``threads`` threads (at most threads + 1 chunks in memory),
        as many as ``width`` says chunk by chunk; arrays reused where ``memory.keep_block_memory`` is set."""
        func, w = (self.evaluate_range, None) if width is None else (width.timed(self.evaluate_range), width.width)
        return parallel.imap_ordered(func, self.ranges(chunk), parallel.thread_count(threads), width=w)


def _reflag(res: EOSResult, reason: str, mask: np.ndarray) -> None:
    """Count ``mask``'s particles under ``reason`` instead of the generic reasons compute() gave them."""
    masks = {k: m & ~mask for k, m in res.flag_masks.items()}
    masks[reason] = mask
    for arr in res.values():
        arr[mask] = np.nan
    res.density = np.where(mask, np.nan, res.density)
    res.flag_masks = {k: m for k, m in masks.items() if m.any()}
    res.flags = {k: int(np.count_nonzero(m)) for k, m in res.flag_masks.items()}


def temperature_start(model: EOSModel, stored: bool) -> str | None:
    """Where ``model``'s temperature solve starts, in words, given whether the dump's stored T is read
    (the output's root attribute ``temperature_start``, and ``info``'s "T start" line); None for an EOS
    that takes no temperature guess (registry ``temperature_input``)."""
    role = model.temperature_input
    if role == "guess":
        return ("the dump's stored temperature (a warm start)" if stored
                else "the EOS's own first guess (a cold start: the dump stores no temperature)")
    if role == "unused":
        return "no guess: the solve does not depend on one (a stored temperature is not read)"
    return None


def plan(dump: Dump | str | os.PathLike | pd.DataFrame | Sequence[pd.DataFrame], *,
         infile: str | os.PathLike | Mapping[str, Any] | bool | None = None, overrides: Mapping | None = None,
         quantities: Iterable[str] | None = None, tables: str | os.PathLike | None = None, strict: bool = False,
         compare_stored: bool = True, select: str | Selection | None = None) -> Plan:
    """Decide, once, how ``dump`` (a :class:`Dump`, a path or a sarracen DataFrame) is evaluated.

    ``infile``: path of the run's .in file, a parsed dict, False to ignore any, or None to find it by
    Phantom's naming beside the dump.  ``overrides``: {name: value} (``--set``), including ``ieos``.
    ``compare_stored``: compare with the pressure/temperature the dump stores, if any.  Only the
    columns the EOS needs are read (h, itype, and u, positions, dustfrac, stored T when used).
    ``select``: a selection (text, or a :class:`~phantomeos_cli.selection.Selection`): its columns
    are read first, chunk by chunk, and the EOS inputs only where it keeps rows.
    """
    dump, infile = as_dump(dump, infile)  # a path is read, a sarracen DataFrame converted (io/frames.py)
    overrides = dict(overrides or {})
    warns: list[str] = list(dump.warnings)
    infile_path, infile_dict = _infile(dump, infile, warns)
    try:
        ieos = decide_ieos(dump, infile_dict, overrides, warns, infile_path)
        model = get_model(ieos)
        quantities = normalise_quantities(model, quantities)
        ieos_source = "--set" if "ieos" in overrides else (".in" if "ieos" in infile_dict else "header")
        overrides.pop("ieos", None)
        from .eos.derived.kinematic_names import KINEMATIC, VELOCITY_COLUMNS
        from .eos.derived.spec import take_composition

        composition = take_composition(model, quantities, overrides)  # --set X, Z for Saha's fractions
        params = resolve(model, header=dump.header, infile=infile_dict, overrides=overrides,
                         infile_name=str(infile_path or ".in"), strict=strict)
    except PhantomEOSError as exc:
        raise _named(exc, dump) from None
    params.values["ieos"], params.sources["ieos"] = ieos, ieos_source
    _header_vs_infile(model, dump, infile_dict, params, warns)
    _header_keys_missing(model, dump, params, warns)
    no_units = [k for k in ("udist", "umass", "utime") if k not in dump.header]
    if no_units:
        # Phantom's read_dump: 'ERROR reading units from dump file, assuming default' (set_units(): all 1)
        warns.append(f"header has no {', '.join(no_units)}: code units taken as cgs (1), as Phantom's read_dump "
                     f"assumes; cgs values and T are wrong unless the run used cgs units")
    check_density_header(dump)
    if "h" not in dump.source.dtypes:
        raise DumpReadError(f"{dump.path}: the dump has no 'h' column; cannot compute density")
    inputs = model.needs | model.optional
    u_mode = None
    if "u" in inputs and dump.has("u"):
        u_mode = "column"
    elif "u" in inputs and dump.is_small_dump() and _run_stored_u(model, infile_dict):
        # A small dump never holds u.  Phantom's analysis reads it with read_smalldump and sets
        # vxyzu = 0, so in a build that stores u the EOS is evaluated with u = 0 (ieos 2: P = cs = T = 0;
        # ieos 20: its fatal stop).  We do the same, loudly: the numbers describe no physical state.
        u_mode = "zero"
        warns.append(f"{dump.path.name} is a small dump: Phantom writes no u in small dumps and its analysis "
                     f"tools then use u = 0, as done here (ieos={ieos}); recompute from a full dump for "
                     f"meaningful values")
    elif "u" in model.optional and dump.is_small_dump():
        warns.append(f"{dump.path.name} is a small dump (no u): ieos={ieos} evaluated without u, as an "
                     f"isothermal build does; if the run stored u, use a full dump")
    elif "u" in model.optional and _run_stored_u(model, infile_dict):
        # a full dump of a u-storing run (its .in has ipdv_heating) that holds no u: damaged or converted
        # without it; the isothermal-build form (ieos 2: polyk rho^gamma) describes another run
        warns.append(f"{dump.path.name} holds no u although the run stored it (its .in has ipdv_heating/"
                     f"ishock_heating): ieos={ieos} evaluated without u, as an isothermal build does; "
                     f"check the dump (or its phantom2hdf5 conversion)")
    if "u" in model.needs and u_mode is None:
        raise MissingInputError(f"{dump.path}: ieos={ieos} ({model.name}) needs u but the dump stores none "
                                f"(an isothermal build?); check ieos with --set ieos=N")
    use_xyz = "xyz" in inputs
    if use_xyz:
        missing = [k for k in "xyz" if k not in dump.source.dtypes]
        if missing:
            raise DumpReadError(f"{dump.path}: the dump has no '{missing[0]}' column; ieos={ieos} needs positions")
    sinks = dump.sink_array() if "sinks" in inputs else None  # the model decides what too few sinks means
    # an ieos whose solution starts from no guess (model.temperature_input 'unused') reads no T column
    use_temperature = "temperature" in inputs and dump.has("temperature") and model.temperature_input != "unused"
    dust = small_grain_dustfrac_columns(dump) if dump.is_one_fluid_dust() else []
    from .analysis.stored import STORED_QUANTITIES

    stored_cols = [q for q in STORED_QUANTITIES if compare_stored and q in quantities and dump.has(q)]
    selection = None
    if select is not None:
        from .selection_eos import prepare

        try:
            selection, before, after = prepare(select, dump, model)  # checked; split at the EOS
        except PhantomEOSError as exc:
            raise _named(exc, dump) from None
    pl = Plan(dump=dump, ieos=ieos, model=model, params=params, quantities=quantities, infile_path=infile_path,
              warnings=warns + list(params.warnings), u_mode=u_mode, use_xyz=use_xyz, sinks=sinks,
              use_temperature=use_temperature, dust_columns=dust, stored_columns=stored_cols, tables=tables,
              strict=strict, selection=selection)
    if selection is not None:
        pl.before, pl.after = before, after
        if selection.sinks_needed():
            pl.sinks_all = dump.sink_array()
    pl.composition = composition
    kin = [q for q in pl.eos_quantities if q in KINEMATIC]
    if kin:
        from .eos.derived import kinematics  # its kernels only when a kinematic quantity is asked for

        missing = [k for k in ("x", "y", "z", *VELOCITY_COLUMNS) if k not in dump.source.dtypes]
        if missing:
            raise DumpReadError(f"{dump.path}: the dump has no {', '.join(missing)} column(s); "
                                f"{', '.join(kin)} need(s) velocities "
                                f"and positions (a small dump has no velocities: use a full dump)")
        pl.kinematics = kinematics.prepare(pl, DEFAULT_CHUNK)
    return pl
