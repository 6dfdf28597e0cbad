"""`mujoco.mjx`, imported without its notices on standard output.

mujoco-mjx prints "Failed to import warp: ..." and "Failed to import mujoco_warp: ..." on
stdout when the optional Warp backend is missing, which it is everywhere pinojax runs (it uses
MJX's JAX backend). Those two notices are dropped; anything else the import prints goes to
stderr, so that a command's standard output holds only what the command says.

Importing it also splits MJX's batched CPU factorizations below jaxlib's thread-pool fan-out
(`pinojax.engine._cpu_linalg`), without which large batches hang on the CPU.
"""

import contextlib
import io
import sys

from pinojax.engine import _cpu_linalg

_printed = io.StringIO()
with contextlib.redirect_stdout(_printed):
    from mujoco import mjx  # noqa: E402

for _line in _printed.getvalue().splitlines():
    if not _line.startswith(("Failed to import warp:", "Failed to import mujoco_warp:")):
        print(_line, file=sys.stderr)

_cpu_linalg.install()

__all__ = ["mjx"]
