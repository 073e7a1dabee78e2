"""A dump's time in physical units: years, days or seconds, chosen once from the run's time unit.

The unit is picked from ``utime`` (not from each dump's time), so every dump of a run is reported in
the same unit: years when utime is at least 0.01 yr, days when at least 0.01 day, else seconds.
Year = 365.25 days (Julian), as astronomers quote times.
"""
from __future__ import annotations

import math

YEAR_S = 365.25 * 86400.0
DAY_S = 86400.0


def time_unit(utime: float) -> tuple[str, float]:
    """(name, seconds per unit) for a run whose time unit is ``utime`` seconds."""
    if utime >= 0.01 * YEAR_S:
        return "yr", YEAR_S
    if utime >= 0.01 * DAY_S:
        return "day", DAY_S
    return "s", 1.0


def physical_time(t_code: float, utime: float) -> tuple[float, str]:
    """(time in the run's physical unit, unit name) for a time in code units."""
    name, secs = time_unit(utime)
    return (float(t_code) * utime / secs if math.isfinite(t_code) else math.nan), name
