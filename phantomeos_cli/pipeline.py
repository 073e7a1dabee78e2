"""From a :class:`~phantomeos_cli.reader.Dump` to EOS values for its gas particles.

Steps: find and parse the run's .in file; decide ieos (``--set ieos`` > .in > header, as Phantom's
analysis tools take it from the .in file); resolve the model's parameters (``--set`` > .in >
header > default); select the particles Phantom's EOS handles (gas, itype 1, and boundary,
itype 3, which Phantom's get_partinfo treats as gas; h > 0); compute rho from h as Phantom's
``rhoh`` does, using the gas density in one-fluid dust dumps; call :func:`phantomeos_cli.compute`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .api import EOSResult, compute, normalise_quantities
from .errors import DumpReadError, MissingInputError, ParameterError, PhantomEOSError
from .eos.registry import EOSModel, as_ieos, get_model
from .io.infile import infile_for_dump, read_infile
from .params import Params, resolve
from .io.dump import IBOUNDARY, IGAS, Dump
from .io.read import read_dump


@dataclass
class DumpResult:
    """EOS values for a dump's gas particles, with everything needed to write and explain them."""

    dump: Dump
    ieos: int
    model: EOSModel
    result: EOSResult
    density: np.ndarray  # gas density used by the EOS, code units
    index: np.ndarray  # 1-based position in the dump of each row
    infile_path: Path | None
    warnings: list = field(default_factory=list)
    #: stored-vs-recomputed report ({quantity: {max_rel_diff, n_over, ...}}; see stored.py)
    stored: dict = field(default_factory=dict)
    #: extra root attributes for the HDF5 output (output.write_h5 writes each one)
    attrs: dict = field(default_factory=dict)

    @property
    def params(self) -> Params:
        return self.result.params


def gas_mask(dump: Dump) -> np.ndarray:
    """Particles Phantom's EOS handles: itype 1 or 3 (isgas in get_partinfo) with h > 0."""
    itype = dump.itype()
    h = np.asarray(dump.column("h"))
    return ((itype == IGAS) | (itype == IBOUNDARY)) & (h > 0)


def density_from_h(dump: Dump, mask: np.ndarray) -> np.ndarray:
    """rho = massoftype(itype) (hfact/|h|)^3 (part.F90: rhoh), from the stored float32 h in float64.

    The cube is x*x*x as gfortran evaluates ``**3``.  In one-fluid dust dumps the gas density
    rho (1 - sum dustfrac) is returned (cons2prim's gasfrac, small grains only, in species order)."""
    if "hfact" not in dump.header:
        raise DumpReadError(f"{dump.path}: header has no 'hfact'; cannot compute density from h "
                            f"(is this a complete Phantom dump?)")
    hfact = float(dump.header["hfact"])
    mot = dump.massoftype()
    itype = dump.itype()[mask]
    if mot.size == 0:
        raise DumpReadError(f"{dump.path}: header has no massoftype (Phantom's read_dump stops: 'ERROR reading "
                            f"massoftype'); cannot compute density from h; give a complete Phantom dump")
    if itype.min(initial=1) < 1 or itype.max(initial=1) > mot.size:
        raise DumpReadError(f"{dump.path}: header massoftype has {mot.size} types but the particles have types "
                            f"{', '.join(str(int(t)) for t in np.unique(itype))}; the dump is corrupt")
    pmass = mot[itype - 1]
    massless = np.unique(itype[pmass <= 0])
    if massless.size:
        raise DumpReadError(f"{dump.path}: header massoftype is 0 for particle type(s) "
                            f"{', '.join(str(int(t)) for t in massless)}, so rho = m (hfact/h)^3 would be 0; "
                            f"the header is corrupt or incomplete (re-copy or re-convert the dump)")
    h = np.abs(np.asarray(dump.column("h"))[mask].astype(np.float64))
    x = hfact / h
    rho = pmass * (x * x * x)
    if dump.is_one_fluid_dust():
        cols = small_grain_dustfrac_columns(dump)
        if cols:
            total = np.zeros_like(rho)
            for c in cols:
                total = total + np.asarray(dump.column(c), dtype=np.float64)[mask]
            rho = rho * (1.0 - total)
    return rho


_DUSTFRAC_NAME = re.compile(r"^dustfrac(?:_?(\d+))?$")


def small_grain_dustfrac_columns(dump: Dump) -> list[str]:
    """The dustfrac columns cons2prim sums, in species order: ``sum(dustfrac(1:ndustsmall))``.

    Phantom writes one 'dustfrac' array per dust species (small grains first, then large ones);
    the readers name them dustfrac, dustfrac_2, ... (native) or dustfrac1, dustfrac2, ... (HDF5).
    Only the first ``ndustsmall`` (header) enter the gas fraction; without that key all are used."""
    found = []
    for c in dump.dustfrac_columns():
        m = _DUSTFRAC_NAME.match(c)
        if m:
            found.append((int(m.group(1)) if m.group(1) else 1, c))
    cols = [c for _, c in sorted(found)]
    nsmall = dump.header.get("ndustsmall")
    if nsmall is not None:
        nsmall = max(int(nsmall), 0)
        if len(cols) < nsmall:
            # phantom2hdf5 writes each particle array under its tag; the ndustsmall arrays all have
            # the tag 'dustfrac', so the HDF5 twin keeps only the first of them (the others fail
            # with 'name already exists').  The gas fraction cannot be formed: refuse, do not guess.
            hint = (" (phantom2hdf5 keeps only the first of the repeated 'dustfrac' arrays); "
                    "recompute from the native dump instead" if dump.format == "hdf5" else "")
            raise MissingInputError(
                f"{dump.path}: one-fluid dust with ndustsmall = {nsmall} needs {nsmall} dustfrac arrays "
                f"but the file has {len(cols)}{hint}")
        cols = cols[:nsmall]
    return cols


def _run_stored_u(model: EOSModel, infile: Mapping) -> bool:
    """Did the run store u (a non-isothermal build)?  Certain when the EOS needs u (it cannot run in an
    ISOTHERMAL build); otherwise the .in tells: Phantom writes ipdv_heating/ishock_heating only when
    the build is not isothermal (write_options_eos)."""
    if "u" in model.needs:
        return True
    return any(k in infile for k in ("ipdv_heating", "ishock_heating"))


def decide_ieos(dump: Dump, infile: Mapping, overrides: Mapping, warnings: list, infile_path=None) -> int:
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
    """Warn when a parameter Phantom reads from the dump header is absent there and took its default.

    Phantom writes some keys only for the ieos the run used (istrat, alpha_z, beta_z, z0: ieos 7 only),
    so re-reading a dump with another ieos (from the .in or --set) meets headers without them.  For
    ieos 7 Phantom's read_dump then stops ('error extracting necessary information from file header':
    read_headeropts_eos keeps the status of its last extract, z0); we go on with the defaults, and say so."""
    missing = [s.name for s in model.parameters
               if s.header_key and s.header_key not in dump.header and params.sources.get(s.name) == "default"]
    if missing:
        stop = (" (Phantom's read_dump stops on such a dump for ieos 7)"
                if model.ieos == 7 and "z0" in missing else "")
        warnings.append(f"{', '.join(missing)}: not in the dump header{stop}; using Phantom's defaults "
                        f"({', '.join(f'{n}={params.values[n]!r}' for n in missing)}); give them with --set")


def recompute_dump(dump, *, infile=None, overrides: Mapping | None = None, quantities: Iterable[str] | None = None,
                   tables=None, strict: bool = False, compare_stored: bool = True) -> DumpResult:
    """EOS values for the gas particles of ``dump`` (a :class:`Dump` or a path).

    ``infile``: path of the run's .in file, a parsed dict, False to ignore any, or None to find it by
    Phantom's naming beside the dump.  ``overrides``: {name: value} (``--set``), including ``ieos``.
    ``compare_stored``: compare with the pressure/temperature the dump stores, if any (stored.py).
    Only the columns the EOS needs are read (h, itype, and u, positions, dustfrac when used).
    """
    if not isinstance(dump, Dump):
        dump = read_dump(dump)
    overrides = dict(overrides or {})
    warns: list[str] = []
    infile_path = None
    if infile is None:
        infile_path = infile_for_dump(dump.path)
        infile_dict = read_infile(infile_path) if infile_path else {}
        if infile_path is None:
            warns.append(f"no .in file found beside {dump.path.name}; parameters only in the .in file "
                         f"(mu, X, Z, ...) take Phantom's defaults; give --infile RUN.in")
    elif infile is False:
        infile_dict = {}
    elif isinstance(infile, Mapping):
        infile_dict = dict(infile)
    else:
        infile_path = Path(infile)
        infile_dict = read_infile(infile_path)

    ieos = decide_ieos(dump, infile_dict, overrides, warns, infile_path)
    try:
        model = get_model(ieos)
        quantities = normalise_quantities(model, quantities)
        ieos_source = "--set" if "ieos" in overrides else (".in" if "ieos" in infile_dict else "header")
        overrides.pop("ieos", None)
        params = resolve(model, header=dump.header, infile=infile_dict, overrides=overrides,
                         infile_name=str(infile_path or ".in"), strict=strict)
    except PhantomEOSError as exc:
        if str(dump.path) in str(exc):
            raise
        raise type(exc)(f"{dump.path}: {exc}") from None  # name the dump in every one-line error
    params.values["ieos"], params.sources["ieos"] = ieos, ieos_source
    _header_vs_infile(model, dump, infile_dict, params, warns)
    _header_keys_missing(model, dump, params, warns)
    no_units = [k for k in ("udist", "umass", "utime") if k not in dump.header]
    if no_units:
        # Phantom's read_dump: 'ERROR reading units from dump file, assuming default' (set_units(): all 1)
        warns.append(f"header has no {', '.join(no_units)}: code units taken as cgs (1), as Phantom's read_dump "
                     f"assumes; cgs values and T are wrong unless the run used cgs units")

    mask = gas_mask(dump)
    if not mask.any():
        raise DumpReadError(f"{dump.path}: no gas particles (itype 1 or 3 with h > 0) to compute an EOS for")
    rho = density_from_h(dump, mask)
    inputs = model.needs | model.optional
    kw = {}
    if "u" in inputs and dump.has("u"):
        kw["u"] = np.asarray(dump.column("u"), dtype=np.float64)[mask]
    elif "u" in inputs and dump.is_small_dump() and _run_stored_u(model, infile_dict):
        # A small dump never holds u.  Phantom's analysis reads it with read_smalldump and sets
        # vxyzu = 0, so in a build that stores u the EOS is evaluated with u = 0 (ieos 2: P = cs = T = 0;
        # ieos 20: its fatal stop).  We do the same, loudly: the numbers describe no physical state.
        kw["u"] = np.zeros(int(mask.sum()))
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
    if "xyz" in inputs:
        kw["xyz"] = dump.xyz()[mask]
    if "sinks" in inputs:
        kw["sinks"] = dump.sink_array()  # the model decides what too few sinks means (6, 14: an error)
    if "temperature" in inputs and dump.has("temperature"):
        kw["temperature"] = np.asarray(dump.column("temperature"), dtype=np.float64)[mask]
    if "u" in model.needs and "u" not in kw:
        raise MissingInputError(f"{dump.path}: ieos={ieos} ({model.name}) needs u but the dump stores none "
                                f"(an isothermal build?); check ieos with --set ieos=N")
    from .eos.tables import run_directories

    try:
        with run_directories([dump.path.parent]):
            res = compute(ieos, rho, units=dump.units, quantities=quantities, tables=tables, strict=strict,
                          resolved=params, **kw)
    except PhantomEOSError as exc:
        if str(dump.path) in str(exc):
            raise
        raise type(exc)(f"{dump.path}: {exc}") from None  # name the file in every one-line error
    warns.extend(params.warnings)
    warns.extend(res.warnings)
    dr = DumpResult(dump=dump, ieos=ieos, model=model, result=res, density=rho,
                    index=dump.index[mask], infile_path=infile_path, warnings=warns)
    if compare_stored:
        from .analysis import stored

        dr.stored = stored.compare_stored(dump, dr.index, res)
        if dr.stored:
            dr.attrs["stored_comparison"] = stored.to_json(dr.stored)
    return dr
