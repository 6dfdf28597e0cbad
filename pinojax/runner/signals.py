"""How a run stops on SIGINT or SIGTERM.

The first signal asks the run to stop: the loop sees it between generations (also one that came
while the run opened its folder or compiled), saves a checkpoint and raises `RunStopped`; in
the results phase it stops the phase at once (`--resume` writes the results again). A second
signal ends the process at once, whatever the main thread is doing (compiling, say, where no
Python handler can run): a thread that watches the signals (`signal.set_wakeup_fd`) prints one
line and leaves with 128 + the signal's number. What it leaves is what a kill leaves, which a
resume continues exactly. In a command-line program (`pinojax._stops`) a signal in the results
phase ends the process the same way, at once and with one line, rather than by an exception
that could surface inside a C++ extension; before and after the run, the program's own
handler does.
"""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

from pinojax import _stops


class RunStopped(Exception):
    """A run stopped by SIGINT or SIGTERM: before its last generation, after saving a checkpoint
    of the last finished one (and its results so far), or while writing its results; `--resume`
    continues it exactly (and finishes the results)."""

    def __init__(self, folder: Path, generation: int, signal_number: int, *,
                 phase: str = "generations"):
        self.folder, self.generation, self.signal_number = folder, generation, signal_number
        self.phase = phase
        name = signal.Signals(signal_number).name
        if phase == "results":
            text = (f"stopped by {name} while writing the results of generation {generation}; "
                    f"finish them with --resume {folder}")
        elif phase == "ended":
            text = (f"stopped by {name} as the run ended: its results of generation "
                    f"{generation} are written")
        elif phase == "show":
            text = (f"stopped by {name} while drawing the best robot; the results are written: "
                    f"draw it with python -m pinojax show {folder}")
        else:
            text = f"stopped by {name} at generation {generation}; continue with --resume {folder}"
        super().__init__(text)

    @property
    def exit_status(self) -> int:
        """The shell's convention for a process ended by a signal: 128 + its number (130 for
        SIGINT, 143 for SIGTERM)."""
        return 128 + self.signal_number


class _StopNow(BaseException):
    """Raised by the signal handler in the results phase (a BaseException, like
    KeyboardInterrupt, so that no `except Exception` on the way swallows it)."""

    def __init__(self, signal_number: int):
        super().__init__(signal_number)
        self.signal_number = signal_number


class _StopRequest:
    """Turns SIGINT/SIGTERM into a flag the loop checks between generations, or, once
    `immediate` is set (the results phase), into `_StopNow` at once. A second signal ends the
    process at once (`_watch`), with one line naming `folder`."""

    def __init__(self, folder: Path | None = None, prog: str = "pinojax"):
        self.folder, self.prog = folder, prog
        self.requested = False
        self.immediate = False
        self.generation = None  # the results phase's generation, once `immediate`
        self.signal_number = None
        self._previous = {}
        self._wakeup = None

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread (e.g. some notebook kernels)
                return self
        read, write = os.pipe()
        os.set_blocking(write, False)
        try:
            previous = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
        except ValueError:
            os.close(read)
            os.close(write)
            return self
        watcher = threading.Thread(target=self._watch, args=(read,), daemon=True,
                                   name="pinojax-signals")
        watcher.start()
        self._wakeup = (previous, write, watcher)
        return self

    def _handle(self, signum, frame):
        if self.immediate and not self.requested:
            self.requested, self.signal_number = True, signum
            if _stops.installed():  # a program: it ends here (raised, it could abort in C++)
                from pinojax.io import results

                written = results.results_generation(self.folder) == self.generation
                stopped = RunStopped(self.folder, self.generation, signum,
                                     phase="show" if written else "results")
                _stops.exit_now(f"{self.prog}: {stopped}", stopped.exit_status)
            raise _StopNow(signum)
        if not self.requested:
            self.requested, self.signal_number = True, signum
        # A second one: the watcher ends the process

    def _watch(self, read: int) -> None:
        """Count the signals as the C handler writes them to `read`; end the process at the
        second (os._exit: neither the main thread nor XLA's threads can hold it up)."""
        count = 0
        try:
            while True:
                data = os.read(read, 16)
                if not data:
                    return  # the stop request ended
                for signum in data:
                    if signum not in (signal.SIGINT, signal.SIGTERM):
                        continue
                    count += 1
                    if count >= 2:
                        name = signal.Signals(signum).name
                        where = f"; continue with --resume {self.folder}" if self.folder else ""
                        _stops.exit_now(f"{self.prog}: stopped at once by a second "
                                        f"{name}{where}", 128 + signum)
        finally:
            os.close(read)

    def __exit__(self, *exc):
        if self._wakeup is not None:
            previous, write, watcher = self._wakeup
            signal.set_wakeup_fd(previous)
            os.close(write)  # ends the watcher
            watcher.join(timeout=5)
            self._wakeup = None
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}
        if self.folder is not None:  # what a program's own handler says from now on
            _stops.saying(f" after the run ended: its results are in {self.folder}"
                          if exc[0] is None else f"; continue with --resume {self.folder}")
