"""The problem's warm-up: compiling what the results phase needs while the generations run.

The warm-up thread spends most of its life inside XLA, where an interpreter that exits under it
aborts the process ("FATAL: exception not rethrown"). So it is not a daemon: an interpreter
that exits waits for it. A command-line program ends with `pinojax.cli.exit_process`, which
does not wait where a warm-up is still compiling: it flushes stdout and stderr and leaves at
once.
"""

from __future__ import annotations

import threading

import numpy as np

_THREADS: list[threading.Thread] = []
THREAD_NAME = "pinojax-warm-up"


def start_warm_up(problem, state) -> threading.Thread | None:
    """Start the problem's `warm_up` on a genome of `state` in a thread; its errors are dropped
    (the results phase meets them again, where they are reported)."""
    genes = np.asarray(state.population)[0, 0]

    def work():
        try:
            problem.warm_up(genes)
        except Exception:  # only a head start: the results phase compiles it again if needed
            pass

    thread = threading.Thread(target=work, name=THREAD_NAME)
    _THREADS[:] = [t for t in _THREADS if t.is_alive()] + [thread]
    thread.start()
    return thread


def warming_up() -> bool:
    """Whether a warm-up thread of this process is still running."""
    return any(thread.is_alive() for thread in _THREADS)
