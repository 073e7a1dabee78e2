"""``phantom-eos list-eos``: every supported ieos, what it needs and yields."""
from __future__ import annotations

import click

from .options import library_errors


@click.command("list-eos")
@library_errors
def list_eos():
    """List every supported ieos with what it needs and yields, and the derived quantities it gives."""
    from ..eos import all_models
    from ..eos.derived.spec import provided

    for ieos, m in all_models().items():
        click.echo(f"{ieos:>3}  {m.name}")
        click.echo(f"     needs {', '.join(sorted(m.needs))}; yields {', '.join(sorted(m.yields))}; "
                   f"parameters {', '.join(m.param_names()) or '-'}")
        if provided(m):
            click.echo(f"     derived (-q): {', '.join(provided(m))}")
        facts = [f"centre: {m.centre}" if m.centre else "", f"floor: {m.floor}^2 on P/rho" if m.floor else "",
                 f"tables: {m.tables}" if m.tables else "",
                 f"iterative (tolerance {m.tolerance:g})" if m.iterative else ""]
        facts = [f for f in facts if f]
        if facts:
            click.echo(f"     {'; '.join(facts)}")
