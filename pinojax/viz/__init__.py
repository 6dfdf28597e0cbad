"""Figures and videos of a run: paper-style plots (`plots`), headless MuJoCo rendering (`render`).

Rendering needs an OpenGL backend: EGL (Mesa's software rasterizer without a GPU, NVIDIA's driver
with one) or OSMesa; `bash scripts/install_render_deps.sh` installs EGL on Debian. Writing .mp4
needs the `imageio` and `imageio-ffmpeg` packages; .gif and PNG need only Pillow. The rendering
names are loaded on first use, so plotting alone never imports MuJoCo.
"""

import importlib

from pinojax.viz.plots import plot_fitness, plot_joint_angles, plot_morphology, plot_pareto

_RENDER = ("RenderError", "filmstrip", "frame_indices", "render_trajectory", "select_gl_backend",
           "write_video")


def __getattr__(name):
    if name in _RENDER:
        return getattr(importlib.import_module("pinojax.viz.render"), name)
    raise AttributeError(f"module 'pinojax.viz' has no attribute {name!r}")


__all__ = ["plot_fitness", "plot_joint_angles", "plot_morphology", "plot_pareto", *_RENDER]
