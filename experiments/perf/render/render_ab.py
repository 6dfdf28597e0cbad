"""The quick run's best/ episode rendered as `show` renders its video (640 x 480, 30 fps), with
the offscreen buffer's multisampling at MuJoCo's 4 samples and at 0, 1 and 2: seconds a frame,
and how far the frames differ from the 4-sample ones (PERF.md, the results phase).

    python render_ab.py RUN/best
"""
import sys

import pinojax  # noqa: F401  (first: it chooses the headless OpenGL backend)

import time

import numpy as np

from pinojax.engine import mjcf
from pinojax.viz import render

best = sys.argv[1]
qpos = np.load(f"{best}/trajectory.npz")["qpos"][:5000]


def timed(samples):
    model = mjcf.load_model(f"{best}/robot.xml")
    model.vis.quality.offsamples = samples
    t = time.perf_counter()
    frames = render.render_trajectory(model, qpos, timestep_s=0.001, fps=30.0,
                                      track_body=model.body(1).name)
    seconds = time.perf_counter() - t
    print(f"offsamples {samples}: {len(frames)} frames in {seconds:.2f} s "
          f"({1000 * seconds / len(frames):.1f} ms a frame)", flush=True)
    return frames


reference = timed(4)
for samples in (0, 1, 2):
    diff = np.abs(reference.astype(int) - timed(samples).astype(int))
    print(f"  against 4 samples: mean {diff.mean():.3f}, max {diff.max()} (of 255)")
