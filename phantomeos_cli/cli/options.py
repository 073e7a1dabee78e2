"""What the commands share: the EOS options, library errors mapped to one-line messages, and
the expansion of folders into dumps.  Defined once, used by every command module."""
from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

from ..io.discover import DUMP_NAME as _DUMP_NAME  # noqa: F401 - the dump-name rule, as cli/check.py uses it
from ..quantities import QUANTITIES, canonical_name, outputs, plottable

if TYPE_CHECKING:
    from ..eos.registry import EOSModel

#: a command function (or a click command) the decorators below return as they take it
_F = TypeVar("_F", bound=Callable[..., Any])

#: the outputs -q lists in --help (quantities.QUANTITIES; aliases are accepted too)
QUANTITY_CHOICES = outputs()


def quantity_help(names: Iterable[str]) -> str:
    """'temperature (T, temp), pressure (P, pres), ...': names with their aliases, for --help."""
    return ", ".join(f"{n} ({', '.join(QUANTITIES[n].aliases)})" if QUANTITIES[n].aliases else n for n in names)


def plot_quantity(ctx: click.Context, param: click.Parameter, value: str) -> str:
    """``plot -q``: a plottable quantity of quantities.QUANTITIES, by name or alias (``-q pres``), as
    ``recompute -q`` takes it."""
    name = canonical_name(value)
    if name is None or name not in plottable():
        raise click.BadParameter(f"{value!r} is not a quantity a plot shows; choose one of "
                                 f"{quantity_help(plottable())}")
    return name


def library_errors(func: _F) -> _F:
    """Turn library and I/O errors into click errors (one line naming the file, exit 1).  A closed
    pipe is left to the entry point, which ends quietly (it was 'Error: : Broken pipe')."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from ..errors import PhantomEOSError, one_line

        try:
            return func(*args, **kwargs)
        except BrokenPipeError:
            raise
        except PhantomEOSError as exc:
            raise click.ClickException(one_line(str(exc))) from None
        except OSError as exc:
            where = exc.filename or _named_inputs(kwargs) or "a file"
            raise click.ClickException(one_line(f"{where}: {exc.strerror or exc}")) from None
        except MemoryError:
            names = _named_inputs(kwargs)
            several = len(kwargs.get("dumps") or ()) > 1
            hint = ("process fewer dumps at once (-j) or use a smaller --chunk" if several
                    else "free some memory, or use a smaller --chunk where the command has one")
            raise click.ClickException(one_line(f"{names or 'phantom-eos'}: out of memory; {hint}")) from None

    return wrapper


def _named_inputs(kwargs) -> str:
    """The dump(s) a command was given, for errors that carry no file name."""
    dumps = kwargs.get("dumps") or ((kwargs["dump"],) if kwargs.get("dump") else ())
    names = [str(d) for d in dumps]
    return ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")


def _check_tables_dir(ctx, param, value):
    """--tables must be a folder: a one-line error (click's own check printed the usage block)."""
    if value is not None and Path(value).exists() and not Path(value).is_dir():
        raise click.ClickException(f"--tables {value}: is a file; give the folder holding Phantom's table files "
                                   f"(a Phantom checkout, its data/eos, or the folder itself)")
    return value


def _check_infile(ctx, param, value):
    """--infile must be a regular file: a one-line error (click's own check printed the usage block;
    a FIFO hung in open())."""
    if value is not None and Path(value).is_dir():
        raise click.ClickException(f"--infile {value}: is a folder; give the run's .in file "
                                   f"(e.g. {Path(value) / 'disc.in'})")
    if value is not None and Path(value).exists():  # a missing one is read_infile's to report
        from ..errors import PhantomEOSError, one_line
        from ..io.files import check_regular_file

        try:
            check_regular_file(Path(value), "parameter (.in)")
        except PhantomEOSError as exc:
            raise click.ClickException(one_line(f"--infile {exc}")) from None
    return value


class OneLineUsageError(click.ClickException):
    """A usage error (exit 2) in one line: click's UsageError also prints the usage block."""

    exit_code = 2


def set_overrides(items: Iterable[str]) -> dict:
    """``--set NAME=VALUE ...`` as {name: text}; a malformed item or a name no EOS knows is a usage
    error (exit 2) before any work (an unknown name failed every dump, exit 1)."""
    from ..eos.registry import all_models, shared_parameter_names
    from ..errors import PhantomEOSError, one_line
    from ..params import _suggestion, known_parameters, parse_set_options

    try:
        out = parse_set_options(items)
    except PhantomEOSError as exc:
        raise OneLineUsageError(one_line(str(exc))) from None
    if not out:
        return out  # (no name to check: the families are not all loaded for nothing)
    if set(out) <= shared_parameter_names():
        return out  # ieos and the parameters every family shares (mu, gamma, polyk, ...): known without a family
    all_models()  # every family registered: their parameter names are known
    known = known_parameters()
    for key in out:
        if key not in known:
            raise OneLineUsageError(one_line(f"--set {key}=...: no EOS has a parameter {key!r}{_suggestion(key, known)}"
                                            f"; 'phantom-eos list-eos' lists each EOS's parameters"))
    return out


def echo(text: str, err: bool = False) -> None:
    """click.echo that survives a closed pipe (``phantom-eos ... | head -1``): once stdout or stderr
    is gone, further output to it is dropped and the work goes on.  ``text`` is one line: control
    characters in it (a newline in a file name) are printed as escapes."""
    from ..errors import one_line

    stream = "stderr" if err else "stdout"
    if stream in _CLOSED:
        return
    try:
        click.echo(one_line(text), err=err)
    except BrokenPipeError:
        _CLOSED.add(stream)
        import os
        import sys

        try:  # point the descriptor at /dev/null so Python's exit flush does not fail again
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, (sys.stderr if err else sys.stdout).fileno())
        except OSError:
            pass


_CLOSED: set = set()


def run_options(func: _F) -> _F:
    """Options of commands that work through many dumps or large ones."""
    func = click.option("--profile", is_flag=True,
                        help="Print a line per dump: seconds in read, density, EOS (summed over threads), write (on "
                             "its own thread, overlapping the next chunk's EOS), and particles/s.")(func)
    func = click.option("--quiet", is_flag=True,
                        help="No progress bar and no per-dump lines (warnings, errors and the final count "
                             "remain).")(func)
    func = click.option("--chunk", type=click.IntRange(min=1), default=None, metavar="ROWS",
                        help="Rows read and evaluated at a time (default 262144): memory is bounded by "
                             "chunk x (threads + 2) x ~100 bytes per worker (the chunks being read, evaluated and "
                             "written).")(func)
    func = click.option("--threads", type=click.IntRange(min=1), default=None, metavar="N",
                        help="Threads per process for the EOS kernels (default: $PHANTOM_EOS_THREADS, else the "
                             "cores available; results are identical for any N). A recompute to a file uses as "
                             "many of them as pay, from its chunks' times: one while writing the output is the "
                             "slower half (--profile counts the chunks on each).")(func)
    func = click.option("--scheduler", default=None, metavar="ADDRESS",
                        help="Send the dumps to a dask.distributed scheduler (tcp://HOST:PORT), or 'local' for a "
                             "cluster on this machine (pip install 'phantom-eos[dask]'). Workers read the dumps "
                             "and write the outputs on shared storage.")(func)
    func = click.option("-j", "--jobs", type=click.IntRange(min=1), default=None, metavar="N",
                        help="Worker processes, one dump each (default: the cores available). -j 1 runs in this "
                             "process.")(func)
    return func


def selection_options(func: _F) -> _F:
    """--select and --box, the same in every command that reads particles."""
    func = click.option("--box", default=None, metavar="XMIN,XMAX,YMIN,YMAX[,ZMIN,ZMAX]",
                        help="Only particles in this box (code units, or with a length unit: -10au,10au,...); "
                             "combined with --select.")(func)
    func = click.option("--select", "select", default=None, metavar="EXPR",
                        help="Only particles where EXPR holds, e.g. 'R < 10 au', 'abs(z) < 0.1*R', 'r_sink1 < 0.5', "
                             "'itype == 1', 'index in 1000:2000'. Names: the dump's columns, index, R, r, m, rho, "
                             "r_sinkN, R_sinkN; EOS outputs and derived quantities, recomputed, code units ('T > 1e4', "
                             "'x_HII > 0.5', 'entropy < 2e-6'); functions abs sqrt log10 log exp min max. Only the "
                             "selection's columns are read for every particle; EOS inputs only where its terms on "
                             "columns keep rows.")(func)
    return func


def selection_text(select: str | None, box: str | None) -> str | None:
    """The combined selection as text (parsed here, so a bad one is a one-line usage error)."""
    from ..selection import combine

    sel = combine(select, box)
    return sel.text if sel is not None else None


def ieos_where(predicate: Callable[[EOSModel], bool]) -> str:
    """'10, 15, 16, 24': the registered ieos whose model satisfies ``predicate``."""
    from ..eos import all_models

    return ", ".join(str(i) for i, m in all_models().items() if predicate(m))


class RegistryHelpOption(click.Option):
    """An option whose help text names ieos taken from the registry; filled in only when help is
    shown, so other commands do not load every EOS to build their help."""

    def __init__(self, *args, help_template: str, predicate, **kwargs):
        self.help_template, self.predicate = help_template, predicate
        super().__init__(*args, help=help_template.replace("{ieos}", "..."), **kwargs)

    def get_help_record(self, ctx: click.Context) -> tuple[str, str] | None:
        self.help = self.help_template.format(ieos=ieos_where(self.predicate))
        return super().get_help_record(ctx)


def parameter_options(func: _F) -> _F:
    """Options shared by every command that evaluates an EOS (defined once)."""
    func = click.option("--strict", is_flag=True,
                        help="Fail instead of writing NaN where Phantom would stop (fatal) or a solver fails.")(func)
    func = click.option("--tables", type=click.Path(), default=None, callback=_check_tables_dir, cls=RegistryHelpOption,
                        predicate=lambda m: m.needs_tables,
                        help_template="Folder with Phantom's EOS tables (ieos {ieos}): a Phantom checkout, its "
                                      "data/eos, or the folder itself. Default: $PHANTOM_EOS_TABLES.")(func)
    func = click.option("--set", "set_", multiple=True, metavar="NAME=VALUE",
                        help="Override a parameter (Phantom's names: ieos, mu, gamma, polyk, qfacdisc, X, Z, ...). "
                             "Beats the .in file, which beats the dump header, which beats Phantom's default. "
                             "Repeatable.")(func)
    func = click.option("--infile", type=click.Path(), default=None, callback=_check_infile,
                        help="The run's .in file (default: found beside the dump by Phantom's naming, "
                             "disc_00100 -> disc.in).")(func)
    return func


def expand_dumps(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Files as given, folders as their dumps, by the rule every command shares
    (:func:`phantomeos_cli.io.discover.expand_paths`: a native dump's .h5 twin is left out, with a warning)."""
    from ..errors import PhantomEOSError
    from ..io.discover import expand_paths

    try:
        found = expand_paths(paths)
    except PhantomEOSError as exc:
        raise click.ClickException(str(exc)) from None
    if found.twin_warning():
        echo(f"warning: {found.twin_warning()}", err=True)
    return found.dumps
