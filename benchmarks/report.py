"""Printing a benchmark's table: Markdown (``--markdown``, what docs/perf holds) or aligned text."""
from __future__ import annotations

from collections.abc import Sequence


def print_table(head: str, cols: Sequence[str], lines: Sequence[Sequence[str]], markdown: bool,
                width: int = 14) -> None:
    """``head``: the line saying when, where and under what load; ``lines``: rows of formatted cells."""
    if markdown:
        print(head + "\n")
        print("| " + " | ".join(cols) + " |")
        print("|" + "---|" * len(cols))
        for line in lines:
            print("| " + " | ".join(line) + " |")
    else:
        print("# " + head)
        print("  ".join(f"{c:>{width}}" for c in cols))
        for line in lines:
            print("  ".join(f"{c:>{width}}" for c in line))


def repeats_within(reps: int, first: float, seconds: float, most: int) -> int:
    """Repeats for a cell whose first one took ``first`` s: as many as fit in ``seconds`` (a script's
    --seconds), at least ``reps``, at most ``most``; ``seconds`` <= 0 keeps exactly ``reps``."""
    if seconds <= 0 or first <= 0:
        return reps
    return max(reps, min(most, int(seconds / first)))
