"""pinojax: co-evolution of robot bodies and their controllers on JAX and MuJoCo MJX.

Importing pinojax chooses MuJoCo's OpenGL backend (`MUJOCO_GL`) before MuJoCo is imported, so
that headless rendering works wherever EGL or OSMesa does (`pinojax.engine._gl`).
"""

from pinojax.engine import _gl

_gl.choose_backend()
