"""Figures and videos of a run: paper-style plots (`plots`), headless MuJoCo rendering (`render`).

Rendering needs an OpenGL backend: EGL (Mesa's software rasterizer without a GPU, NVIDIA's driver
with one) or OSMesa; `bash scripts/install_render_deps.sh` installs EGL on Debian. Writing .mp4
needs the `imageio` and `imageio-ffmpeg` packages; .gif and PNG need only Pillow.
"""

from pinojax.viz.plots import plot_fitness, plot_joint_angles, plot_morphology, plot_pareto
from pinojax.viz.render import (
    RenderError,
    filmstrip,
    frame_indices,
    render_trajectory,
    select_gl_backend,
    write_video,
)

__all__ = [
    "RenderError",
    "filmstrip",
    "frame_indices",
    "plot_fitness",
    "plot_joint_angles",
    "plot_morphology",
    "plot_pareto",
    "render_trajectory",
    "select_gl_backend",
    "write_video",
]
