"""What a verdict rests on besides the dump: every ``--set`` override (with the run's own value), every
Phantom default that replaced a value the run did not give, every check that did not apply and why;
and :func:`suspects`, the parameters a failed check names."""
from __future__ import annotations

from .report import NA

#: parameters that change T (and the composition) but not P or cs of a gas EOS
T_ONLY = frozenset({"mu", "X", "Z"})


def run_values(pl) -> dict:
    """The run's own value of each parameter (as if no --set were given): {name: (value, source)}."""
    from ...io.infile import read_infile
    from ...params import resolve

    infile = {}
    if pl.infile_path is not None:
        try:
            infile = read_infile(pl.infile_path)
        except Exception:  # noqa: BLE001 - the pipeline read it already
            infile = {}
    try:
        p = resolve(pl.model, header=pl.dump.header, infile=infile, overrides={})
    except Exception:  # noqa: BLE001 - a required parameter only --set gave
        return {}
    return {k: (p.values[k], p.sources[k]) for k in p.values}


def _v(x) -> str:
    return f"{x:.6g}" if isinstance(x, float) else str(x)


def parameter_assumptions(pl) -> list:
    """'override' and 'default' records of the resolved parameters."""
    from ...params import SOURCE_DEFAULT, SOURCE_SET

    out = []
    own = None
    for name, src in pl.params.sources.items():
        val = pl.params.values.get(name)
        if src == SOURCE_SET or (name == "ieos" and src == "--set"):
            if own is None:
                own = run_values(pl)
            if name == "ieos":
                hdr = pl.dump.header.get("ieos")
                was = f"the run's header says {int(hdr)}" if hdr is not None else "the run's own is unknown"
                out.append({"kind": "override", "name": name, "value": val, "run_value": hdr,
                            "text": f"ieos = {val} from --set ({was})"})
                continue
            rv = own.get(name)
            was = (f"the run's {rv[1]} has {_v(rv[0])}" if rv is not None and rv[1] != SOURCE_DEFAULT
                   else "the run gives none; Phantom's default would be " + _v(rv[0]) if rv is not None
                   else "the run's own value is unknown")
            out.append({"kind": "override", "name": name, "value": val, "run_value": rv[0] if rv else None,
                        "run_source": rv[1] if rv else None, "text": f"{name} = {_v(val)} from --set ({was})"})
        elif src == SOURCE_DEFAULT:
            spec = next((s for s in pl.model.parameters if s.name == name), None)
            if spec is not None and spec.infile_key:
                why = ("no .in file" if pl.infile_path is None
                       else f"{pl.infile_path.name} has no {spec.infile_key!r}")
            elif spec is not None and spec.header_key:
                why = f"the header has no {spec.header_key!r}"
            else:
                why = "neither the .in nor the header carries it: fixed in Phantom"
            out.append({"kind": "default", "name": name, "value": val,
                        "text": f"{name} = {_v(val)}: Phantom's default ({why})"})
    for name in pl.params.ignored:
        out.append({"kind": "override", "name": name, "value": None,
                    "text": f"--set {name}: not a parameter of ieos {pl.ieos}; ignored (it changes nothing here)"})
    return out


def not_applied(checks) -> list:
    return [{"kind": "not_applied", "name": c.name, "text": f"{c.name}: not applied: {c.message}"}
            for c in checks if c.status == NA]


def suspects(pl, which: str) -> str:
    """The parameters to look at, in words, overridden ones first with their --set value.
    ``which``: 'cs' (what sets P and cs), 'T' (what sets T and mu), 'all'."""
    names = [s.name for s in pl.model.parameters]
    if which == "cs":
        names = [n for n in names if n not in T_ONLY]
    elif which == "T":
        names = [n for n in names if n in T_ONLY] or ["X", "Z"]
    names.append("ieos")
    src = pl.params.sources
    over = [n for n in names if src.get(n) == "--set"]
    fixed = {sp.name for sp in pl.model.parameters if not sp.infile_key and not sp.header_key}
    dflt = [n for n in names if src.get(n) == "default" and n not in over and n not in fixed]
    rest = [n for n in names if n not in over and n not in dflt]
    where = "no .in file" if pl.infile_path is None else f"not in {pl.infile_path.name}"
    words = ([f"{n} (--set {n}={_v(pl.params.values[n])} replaced the run's value)" for n in over]
             + [f"{n} (Phantom's default {_v(pl.params.values[n])}: {where})" for n in dflt] + rest)
    return ", ".join(words)
