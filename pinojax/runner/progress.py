"""A run's progress: tqdm's bar on a terminal, lines in a log."""

from __future__ import annotations

import sys

import numpy as np


def _progress_bar(enabled, start, total, log=print):
    """tqdm's bar on a terminal; where stderr is not one (a log file, a batch job), progress
    lines (`ProgressLines`) instead of the bar's frames; None when not `enabled`."""
    if not enabled:
        return None
    if not sys.stderr.isatty():
        return ProgressLines(start, total, log)
    from tqdm.auto import tqdm
    return tqdm(total=total, initial=start, unit="gen", dynamic_ncols=True)


class ProgressLines:
    """Progress as lines for a log: one every `every` generations (about ten a run) and at the
    last, "generation 5/15: best ... mean ... (2.1 s/gen)"."""

    def __init__(self, start: int, total: int, log=print, every: int | None = None):
        self.n, self.total, self.log = start, total, log
        self.every = every or max(1, total // 10)
        self.text = ""

    def set_postfix_str(self, text: str) -> None:
        self.text = text

    def update(self, count: int = 1) -> None:
        self.n += count
        if self.n % self.every == 0 or self.n == self.total:
            self.log(f"generation {self.n}/{self.total}: {self.text}")

    def close(self) -> None:
        pass


def _update_bar(bar, rows, wall):
    if bar is None:
        return
    best = max(r["fitness/best"] for r in rows)
    mean = np.mean([r["fitness/mean"] for r in rows])
    bar.set_postfix_str(f"best {best:.3f} mean {mean:.3f} ({wall:.1f} s/gen)")
    bar.update(1)

