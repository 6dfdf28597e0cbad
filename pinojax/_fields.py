"""Helpers of the settings dataclasses (`pinojax.config`, `pinojax.engine.sim_config`): the range
check every numeric field passes, and a field's extra command-line spellings."""

from __future__ import annotations

import math

import tyro


def check_ranges(config, ranges: dict) -> None:
    """Raise a one-line ValueError unless every field named in `ranges` {name: (low, high)} is
    a finite number within its closed range. Traced values (a vmapped sweep) are skipped."""
    for name, (low, high) in ranges.items():
        value = getattr(config, name)
        if isinstance(value, (str, bool)) or value is None:
            raise ValueError(f"{name} must be a number in [{low}, {high}], got {value!r}")
        if not isinstance(value, (int, float)):
            continue
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f"{name} must be a number in [{low}, {high}], got {value}")


def aliases(*names):
    """A field's extra command-line spellings, besides the one generated from its name."""
    return tyro.conf.arg(aliases=names)
