"""Paper-style figures of a run: fitness curve, joint angles, morphology, Pareto front.

Each function draws on its own `matplotlib.figure.Figure` rendered by the Agg backend (no
pyplot, so it never changes the backend of a notebook or script that imports it, and it works
with no display), writes one PNG and returns its path. All figures share one style: serif
fonts at paper sizes, no top/right spines, light grid, colour-blind-safe colours, 200 dpi.

Shapes: `N` generations, `T` timesteps, `J` joints, `P` solutions.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch


# Okabe-Ito colours, safe for colour-blind readers and in greyscale print
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
LEFT_FOOT_COLOR = "#56B4E9"
RIGHT_FOOT_COLOR = "#E69F00"

SINGLE_COLUMN_IN = 3.5
DOUBLE_COLUMN_IN = 7.0
DPI = 200

STYLE = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "axes.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.4,
    "lines.linewidth": 1.2,
    "legend.frameon": False,
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.03,
}


def _figure(width_in: float, height_in: float) -> Figure:
    figure = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, path: str | os.PathLike) -> Path:
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"figures are written as PNG; got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format="png")
    return path


def _finite_or_nan(values: np.ndarray) -> np.ndarray:
    """Float copy with +-inf (a diverged genome's fitness) replaced by NaN, drawn as a gap."""
    values = np.asarray(values, dtype=np.float64)
    return np.where(np.isfinite(values), values, np.nan)


def _same_length(name: str, values: np.ndarray, length: int) -> None:
    if len(values) != length:
        raise ValueError(f"{name} must have {length} entries (one a generation), got {len(values)}")


def plot_fitness(
    generations: Sequence[int] | np.ndarray,
    best: Sequence[float] | np.ndarray,
    mean: Sequence[float] | np.ndarray,
    path: str | os.PathLike,
    std: Sequence[float] | np.ndarray | None = None,
    *,
    ylabel: str = "fitness",
    title: str | None = None,
) -> Path:
    """Best and mean fitness per generation (as the paper's fig. 7), mean +- std shaded.

    Args:
      generations: (N,) generation numbers.
      best, mean: (N,) best and mean fitness of each generation (higher is better; +-inf, the
        mark of diverged genomes, is left out of the curves).
      path: output .png file.
      std: (N,) standard deviation of the population's fitness, shaded around the mean.
      ylabel: y-axis label with its unit, e.g. "distance walked (m)".
      title: optional title.

    Returns:
      The path written.
    """
    generations = np.asarray(generations)
    best, mean = _finite_or_nan(best), _finite_or_nan(mean)
    _same_length("best", best, len(generations))
    _same_length("mean", mean, len(generations))
    with matplotlib.rc_context(STYLE):
        figure = _figure(SINGLE_COLUMN_IN, 2.5)
        axes = figure.add_subplot()
        if std is not None:
            std = _finite_or_nan(std)
            _same_length("std", std, len(generations))
            axes.fill_between(
                generations, mean - std, mean + std, color=COLORS[1], alpha=0.2, linewidth=0,
                label="mean $\\pm$ std",
            )
        axes.plot(generations, best, color=COLORS[0], label="best")
        axes.plot(generations, mean, color=COLORS[1], linestyle="--", label="mean")
        axes.set_xlabel("generation")
        axes.set_ylabel(ylabel)
        if len(generations) > 1:
            axes.set_xlim(generations.min(), generations.max())
        axes.legend(loc="best")
        if title:
            axes.set_title(title)
        return _save(figure, path)


def _true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of True in a 1-D bool array, stop exclusive."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    changes = np.flatnonzero(np.diff(padded))
    return list(zip(changes[0::2], changes[1::2]))


def plot_joint_angles(
    times_s: Sequence[float] | np.ndarray,
    joint_angles_rad: np.ndarray,
    joint_names: Sequence[str],
    foot_contact: np.ndarray | None,
    path: str | os.PathLike,
    *,
    title: str | None = None,
) -> Path:
    """Joint angles over time, one panel per joint, with the foot contact phases shaded (fig. 9).

    Angles are drawn in degrees. A shaded band marks each span while the left (blue) or right
    (orange) foot touches the ground; where both touch (double support) the bands overlap.
    Up to 5 joints stack in one column, more go in two columns (left leg, then right leg, for
    pinojax's joint order).

    Args:
      times_s: (T,) time of each sample in seconds.
      joint_angles_rad: (T, J) joint angles in radians.
      joint_names: (J,) names for the panels.
      foot_contact: (T, 2) bool, left and right foot touching the ground; None draws no bands.
      path: output .png file.
      title: optional title over all panels.

    Returns:
      The path written.
    """
    times_s = np.asarray(times_s, dtype=np.float64)
    angles_deg = np.degrees(np.asarray(joint_angles_rad, dtype=np.float64))
    num_steps = len(times_s)
    if angles_deg.ndim != 2 or angles_deg.shape[0] != num_steps:
        raise ValueError(f"joint_angles_rad must be (T={num_steps}, J), got {angles_deg.shape}")
    num_joints = angles_deg.shape[1]
    if len(joint_names) != num_joints:
        raise ValueError(f"joint_names must have {num_joints} entries, got {len(joint_names)}")
    if foot_contact is not None:
        foot_contact = np.asarray(foot_contact, dtype=bool)
        if foot_contact.shape != (num_steps, 2):
            raise ValueError(f"foot_contact must be (T={num_steps}, 2), got {foot_contact.shape}")

    # A band lasts from its first sample to the sample after its last (the contact's duration)
    def span_end_s(stop: int) -> float:
        return times_s[stop] if stop < num_steps else times_s[-1]

    num_columns = 1 if num_joints <= 5 else 2
    num_rows = math.ceil(num_joints / num_columns)
    with matplotlib.rc_context(STYLE):
        width_in = SINGLE_COLUMN_IN if num_columns == 1 else DOUBLE_COLUMN_IN
        figure = _figure(width_in, 0.3 + 1.0 * num_rows)
        grid = figure.subplots(num_rows, num_columns, sharex=True, squeeze=False)
        for joint in range(num_rows * num_columns):
            # Fill down the columns: joints 0..rows-1 in the first one
            axes = grid[joint % num_rows, joint // num_rows]
            if joint >= num_joints:
                axes.set_visible(False)
                continue
            if foot_contact is not None:
                for side, color in ((0, LEFT_FOOT_COLOR), (1, RIGHT_FOOT_COLOR)):
                    for start, stop in _true_runs(foot_contact[:, side]):
                        axes.axvspan(times_s[start], span_end_s(stop), color=color, alpha=0.25,
                                     linewidth=0)
            axes.plot(times_s, angles_deg[:, joint], color="black", linewidth=0.9)
            axes.set_ylabel(f"{joint_names[joint]}\n(deg)")
            if num_steps > 1:
                axes.set_xlim(times_s[0], times_s[-1])
            if joint % num_rows == num_rows - 1 or joint == num_joints - 1:
                axes.set_xlabel("time (s)")
                axes.tick_params(labelbottom=True)
        if foot_contact is not None:
            figure.legend(
                handles=[
                    Patch(color=LEFT_FOOT_COLOR, alpha=0.4, label="left foot contact"),
                    Patch(color=RIGHT_FOOT_COLOR, alpha=0.4, label="right foot contact"),
                ],
                loc="outside upper center",
                ncols=2,
            )
        if title:
            figure.suptitle(title)
        return _save(figure, path)


def plot_morphology(
    generations: Sequence[int] | np.ndarray,
    lengths: np.ndarray,
    names: Sequence[str],
    path: str | os.PathLike,
    mean_lengths: np.ndarray | None = None,
    *,
    title: str | None = None,
) -> Path:
    """Link lengths of the best genome per generation (solid), optionally the population mean.

    Args:
      generations: (N,) generation numbers.
      lengths: (N, K) link lengths of the best genome in metres; K = 3 for pinojax's biped
        (upper body, thigh, shank).
      names: (K,) link names for the legend.
      path: output .png file.
      mean_lengths: (N, K) population-mean link lengths in metres, drawn dashed.
      title: optional title.

    Returns:
      The path written.
    """
    generations = np.asarray(generations)
    lengths = _finite_or_nan(lengths)
    if lengths.ndim != 2 or lengths.shape[0] != len(generations):
        raise ValueError(f"lengths must be (N={len(generations)}, K), got {lengths.shape}")
    if len(names) != lengths.shape[1]:
        raise ValueError(f"names must have {lengths.shape[1]} entries, got {len(names)}")
    if mean_lengths is not None:
        mean_lengths = _finite_or_nan(mean_lengths)
        if mean_lengths.shape != lengths.shape:
            raise ValueError(f"mean_lengths must be {lengths.shape}, got {mean_lengths.shape}")
    with matplotlib.rc_context(STYLE):
        figure = _figure(SINGLE_COLUMN_IN, 2.5)
        axes = figure.add_subplot()
        handles = []
        for link, name in enumerate(names):
            color = COLORS[link % len(COLORS)]
            handles += axes.plot(generations, lengths[:, link], color=color, label=name)
            if mean_lengths is not None:
                axes.plot(
                    generations, mean_lengths[:, link], color=color, linestyle="--",
                    linewidth=0.9,
                )
        if mean_lengths is not None:
            handles += [
                Line2D([], [], color="0.3", label="best genome"),
                Line2D([], [], color="0.3", linestyle="--", linewidth=0.9, label="population mean"),
            ]
        axes.legend(handles=handles, loc="best", ncols=2 if mean_lengths is not None else 1)
        axes.set_xlabel("generation")
        axes.set_ylabel("link length (m)")
        if len(generations) > 1:
            axes.set_xlim(generations.min(), generations.max())
        if title:
            axes.set_title(title)
        return _save(figure, path)


def plot_pareto(
    objectives: np.ndarray,
    front_mask: np.ndarray,
    names: Sequence[str],
    path: str | os.PathLike,
    title: str | None = None,
    marks: dict | None = None,
    knee: int | None = None,
) -> Path:
    """All solutions of a two-objective run and its non-dominated front (as the paper's fig. 10).

    Both objectives are higher-is-better (pinojax's convention), so the front lies to the upper
    right; it is drawn as the staircase that bounds the region it dominates. Solutions with a
    non-finite objective are left out and counted in the legend.

    Args:
      objectives: (P, 2) objective values of every solution.
      front_mask: (P,) bool, True for the non-dominated solutions.
      names: (2,) axis labels with units, e.g. ("movability (m)", "efficiency (1)").
      path: output .png file.
      title: optional title.
      marks: {label: (P,) bool} solutions to ring and label (e.g. "falls at once").
      knee: index of a solution to mark as the front's knee point.

    Returns:
      The path written.
    """
    objectives = np.asarray(objectives, dtype=np.float64)
    front_mask = np.asarray(front_mask, dtype=bool)
    if objectives.ndim != 2 or objectives.shape[1] != 2:
        raise ValueError(f"objectives must be (P, 2), got {objectives.shape}")
    if front_mask.shape != (objectives.shape[0],):
        raise ValueError(f"front_mask must be (P={objectives.shape[0]},), got {front_mask.shape}")
    if len(names) != 2:
        raise ValueError(f"names must have 2 entries, got {len(names)}")
    finite = np.all(np.isfinite(objectives), axis=1)
    num_left_out = int(np.sum(~finite))
    front = objectives[finite & front_mask]
    others = objectives[finite & ~front_mask]
    front = front[np.argsort(front[:, 0])]

    with matplotlib.rc_context(STYLE):
        figure = _figure(SINGLE_COLUMN_IN, 2.8)
        axes = figure.add_subplot()
        others_label = "dominated"
        if num_left_out:
            others_label += f" ({num_left_out} non-finite left out)"
        if len(others) or num_left_out:
            axes.scatter(
                others[:, 0], others[:, 1], s=8, color="0.6", linewidths=0, label=others_label
            )
        if len(front):
            axes.plot(
                front[:, 0], front[:, 1], drawstyle="steps-pre", color=COLORS[1], linewidth=0.8
            )
            axes.scatter(
                front[:, 0], front[:, 1], s=16, color=COLORS[1], edgecolors="black",
                linewidths=0.4, zorder=3, label=f"non-dominated ({len(front)})",
            )
        for k, (label, mask) in enumerate((marks or {}).items()):
            points = objectives[finite & np.asarray(mask, dtype=bool)]
            axes.scatter(points[:, 0], points[:, 1], s=60, facecolors="none",
                         edgecolors=COLORS[(2 + k) % len(COLORS)], linewidths=1.0, zorder=4,
                         label=f"{label} ({len(points)})")
        if knee is not None and finite[knee]:
            axes.scatter(*objectives[knee], s=90, marker="*", color=COLORS[0], zorder=5,
                         label="knee point")
        axes.set_xlabel(names[0])
        axes.set_ylabel(names[1])
        axes.legend(loc="best")
        if title:
            axes.set_title(title)
        return _save(figure, path)
