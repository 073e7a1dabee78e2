"""Stop signals acted on during a long chunk: its kernel calls split into blocks of bounded work.

A compiled kernel cannot be interrupted, and Python runs a signal handler only once the kernel
returns: a chunk of an ieos 13 run with many sinks (each particle loops over every sink), or a
very large ``--chunk``, ignored SIGTERM for minutes.  A chunk whose work (particles x sinks for
an EOS that loops over the sinks, x :data:`ITERATIVE_COST` for an iterative one) exceeds
:data:`WORK_PER_CALL` is evaluated in consecutive row blocks instead, with a check for a stop
signal before each; the blocks' results are joined (every particle's value depends on that particle
alone, so the values are the same).  Chunks of ordinary runs stay one call.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .io.atomic import raise_if_stopped
from .io.dump import Chunk

#: the work units (particles, or particle-sink pairs) of one kernel call between two checks: about
#: 0.02-0.1 s of a closed-form kernel
WORK_PER_CALL = 1 << 24
#: what a particle of an iterative EOS costs, in closed-form particles (a default chunk of 262144
#: rows stays one call)
ITERATIVE_COST = 32


def rows_per_call(plan: Any) -> int:
    """The rows of one kernel call for ``plan`` (a :class:`~phantomeos_cli.planning.Plan`)."""
    cost = 1
    if plan.sinks is not None and "sinks" in (plan.model.needs | plan.model.optional):
        cost = max(1, int(np.shape(plan.sinks)[0]))
    if plan.model.iterative:
        cost *= ITERATIVE_COST
    return max(1, WORK_PER_CALL // cost)


def evaluate_responsively(plan: Any, chunk: Chunk, keep: np.ndarray | None = None) -> Any:
    """``plan.evaluate(chunk, keep)``, in row blocks of :func:`rows_per_call` rows with a check for a
    stop signal before each, when the chunk is larger than one block."""
    n = chunk.stop - chunk.start
    step = rows_per_call(plan)
    if n <= step:
        return plan.evaluate(chunk, keep)
    parts, offsets = [], []
    for a in range(0, n, step):
        raise_if_stopped()
        b = min(n, a + step)
        sub = type(chunk)(start=chunk.start + a, stop=chunk.start + b,
                          columns={k: v[a:b] for k, v in chunk.columns.items()}, index=chunk.index[a:b])
        parts.append(plan.evaluate(sub, None if keep is None else keep[a:b]))
        offsets.append(a)
    raise_if_stopped()
    return _join(parts, offsets, chunk, plan)


def _join(parts: list, offsets: list, chunk, plan):
    from .blocks import merge_results

    first = parts[0]
    res = merge_results([p.result for p in parts], plan.model, plan.dump.units, plan.params)
    stored = {q: np.concatenate([p.stored[q] for p in parts]) for q in first.stored}
    seconds = {k: float(sum(p.seconds.get(k, 0.0) for p in parts)) for k in first.seconds}
    itype = None if any(p.itype is None for p in parts) else np.concatenate([p.itype for p in parts])
    return type(first)(start=chunk.start, stop=chunk.stop,
                       rows=np.concatenate([p.rows + off for p, off in zip(parts, offsets)]),
                       index=np.concatenate([p.index for p in parts]),
                       density=np.concatenate([p.density for p in parts]), itype=itype,
                       massoftype=first.massoftype, result=res, stored=stored, seconds=seconds)
