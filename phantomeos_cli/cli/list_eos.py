"""``phantom-eos list-eos``: every supported ieos, what it needs and yields."""
from __future__ import annotations

import click

from .options import library_errors


@click.command("list-eos")
@library_errors
def list_eos():
    """List every supported ieos with what it needs (tables too) and yields, and the derived quantities it
    gives."""
    from ..eos import all_models
    from ..eos.derived.spec import provided

    for ieos, m in all_models().items():
        click.echo(f"{ieos:>3}  {m.name}")
        inputs = sorted(m.needs - {"tables"})
        optional = sorted(m.optional - m.needs - {"tables"})
        click.echo(f"     needs {', '.join(inputs)}" + (f" (optional {', '.join(optional)})" if optional else "")
                   + f"; yields {', '.join(sorted(m.yields))}; parameters {', '.join(m.param_names()) or '-'}")
        if provided(m):
            click.echo(f"     derived (-q): {', '.join(provided(m))}")
        facts = [f"centre: {m.centre}" if m.centre else "", f"floor: {m.floor}^2 on P/rho" if m.floor else "",
                 _tables_fact(m), f"iterative (tolerance {m.tolerance:g})" if m.iterative else ""]
        facts = [f for f in facts if f]
        if facts:
            click.echo(f"     {'; '.join(facts)}")


def _tables_fact(m) -> str:
    """What list-eos says of an EOS that reads table files (the registry's needs_tables: declared as
    an input, needed or optional, or described in its ``tables`` field)."""
    if not m.needs_tables:
        return ""
    what = m.tables or "Phantom's table files"
    return f"tables: {what} (--tables DIR, $PHANTOM_EOS_TABLES, the run's folder or $PHANTOM_DIR)"
