"""Fault injection for the fault tests: `PINOJAX_FAULT=<point>:<SIGNAL>` makes a process send
itself SIGNAL (e.g. SIGKILL, SIGTERM) when it reaches the named point of the results phase, so
that a test can stop a real run at an exact moment. Unset, `point` costs one dict lookup.

Points: results:start (before the final screening), results:staged (best/ and the figures
written to the staging folder), results:moving (half of them moved into place),
results:written (results.json written, before the video).
"""

import os
import signal


def point(name: str) -> None:
    spec = os.environ.get("PINOJAX_FAULT")
    if not spec:
        return
    where, _, sig = spec.rpartition(":")
    if where == name:
        os.kill(os.getpid(), getattr(signal, sig))
