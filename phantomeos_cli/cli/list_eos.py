"""``phantom-eos list-eos``: every supported ieos, what it needs and yields."""
from __future__ import annotations

import click

from .options import library_errors


@click.command("list-eos")
@library_errors
def list_eos():
    """List every supported ieos with what it needs and yields."""
    from ..eos import all_models

    for ieos, m in all_models().items():
        click.echo(f"{ieos:>3}  {m.name}")
        click.echo(f"     needs {', '.join(sorted(m.needs))}; yields {', '.join(sorted(m.yields))}; "
                   f"parameters {', '.join(m.param_names()) or '-'}")
