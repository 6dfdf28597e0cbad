"""SIGINT and SIGTERM of a command-line program outside the handling of its run.

A run (`pinojax.runner.run`) handles both signals itself while it writes its folder
(`pinojax.runner.signals`). Before that (importing JAX takes seconds, building a robot problem
more) and after it, a command-line program ends at once on either signal, with one line that
names it and the status 128 + its number (130 for SIGINT, 143 for SIGTERM), instead of the
default action (no line at all for SIGTERM) or a KeyboardInterrupt: an exception raised there
can land inside an import (numpy turns it into an ImportError) or in a C++ extension's module
initialization (which aborts the process). Ending at once is safe where the program ends: every
write of a run folder survives a kill at any moment.

`catch(prog)` is the first thing `python -m pinojax` and the experiment scripts do; nothing but
the command-line programs installs it, so a notebook or a test calling the library keeps its
own handlers (and its KeyboardInterrupt). `saying` sets what the line says after the signal's
name (where the program was, and what to do).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

_state = {"prog": None, "text": ""}


def installed() -> bool:
    """Whether a command-line program has installed these handlers (`catch`)."""
    return _state["prog"] is not None


def catch(prog: str) -> None:
    """From now on SIGINT and SIGTERM end the process at once with one line naming `prog`
    (in the main thread; elsewhere a no-op)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, _handle)
        except ValueError:  # not the main thread
            return
    _state["prog"] = prog


def saying(text: str) -> None:
    """What the line says after `stopped by SIG...` from now on (starting with '; ' or ' ')."""
    _state["text"] = text


def _handle(signum, frame):
    leave_now(signum, _state["prog"], _state["text"])


def leave_now(signum: int, prog: str, text: str = "") -> None:
    """Print `prog: stopped by SIG...text` (one line) and end the process with 128 + `signum`,
    at once (os._exit: neither a half-done import nor XLA's threads can hold it up or abort)."""
    exit_now(f"{prog}: stopped by {signal.Signals(signum).name}{text}", 128 + signum)


def exit_now(line: str, status: int) -> None:
    """Print `line` to the process's stderr (file descriptor 2: sys.stderr may be held back
    for a while, as a checkpoint save does) and end the process with `status` at once."""
    try:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os.write(2, (line + "\n").encode())
    finally:
        os._exit(status)
