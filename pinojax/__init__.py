"""pinojax: co-evolution of robot bodies and their controllers on JAX and MuJoCo MJX.

Importing pinojax chooses MuJoCo's OpenGL backend (`MUJOCO_GL`) before MuJoCo is imported, so
that headless rendering works wherever EGL or OSMesa does (`pinojax._gl`).
"""

from pinojax import _gl

_gl.choose_backend()
