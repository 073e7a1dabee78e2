"""Native dumps read by sarracen (``engine='sarracen'``, and layouts the native reader leaves alone):
the same :class:`~phantomeos_cli.io.dump.Dump` as :mod:`.native` gives (tested equal)."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import DumpReadError
from ..units import Units
from .dump import Dump, canonical_header, check_header


def read_with_sarracen(path: Path) -> Dump:
    import sarracen  # heavy import: only when reading

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sarracen.read_phantom(str(path), separate_types="sinks", ignore_inactive=True)
    except AssertionError:
        raise DumpReadError(f"{path}: not a Phantom dump (sarracen could not determine the precision); "
                            f"give a native Phantom dump or its phantom2hdf5 .h5 twin") from None
    except Exception as exc:  # truncated or corrupt files raise many kinds of error
        raise DumpReadError(f"{path}: cannot read as a Phantom dump, the file may be truncated or corrupt "
                            f"({type(exc).__name__}: {exc})") from None
    if isinstance(res, list):
        sdf = res[0]
        sinks_df = res[1] if len(res) > 1 else None
    else:
        sdf, sinks_df = res, None
    header = canonical_header(sdf.params)
    check_header(path, header)
    columns = {c: sdf[c].to_numpy() for c in sdf.columns}
    index = np.asarray(sdf.index, dtype=np.int64) + 1
    sinks = {}
    if sinks_df is not None and len(sinks_df):
        sinks = {c: sinks_df[c].to_numpy() for c in sinks_df.columns}
    return Dump(path=path, format="phantom", header=header, units=Units.from_header(header),
                columns=columns, index=index, sinks=sinks)
