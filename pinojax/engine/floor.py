"""The rough floor: a heightfield of random bumps, the same in MJX and in the C engine.

With `SimConfig.rough_max_m` > 0 a robot task's floor is a MuJoCo heightfield (`<hfield>`)
instead of the plane: a grid of vertices `CELL_M` apart over x in [-1, 5] m and y in
[-1.5, 1.5] m, its surface the triangles MuJoCo builds between them. Its elevation data is
per episode (`mjx.Model.hfield_data`, batched like any other model field; `hfield_data` of
the C engine's model), a value in [0, 1] a vertex times the grid's top height, `rough_max_m`,
above the plane's level z = 0. The robots start on a flat patch (`FLAT_RADIUS_M` around the
origin, elevation 0: the plane's level) and walk onto bumps whose heights are independent and
uniform between 0 and the episode's roughness (`bumps`). A model compiled with the grid but no
elevation data is the flat floor again, so a robot.xml of such a run replays on flat ground.

The episode's rules measure a foot's height and a fall capsule's clearance from the floor
under it (`height`), not from z = 0.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

GEOM = "rough_floor"
"""The name of the heightfield, its asset and its geom."""
CELL_M = 0.05
"""Spacing of the grid's vertices [m], along x and y."""
X_RANGE_M = (-1.0, 5.0)
"""The grid's extent along x, the walking direction [m]: off it there is no floor."""
Y_HALF_M = 1.5
"""... and its half extent along y [m]."""
FLAT_RADIUS_M = 0.25
"""Vertices within this distance of the origin (where the robot starts) stay at the plane's
level [m]."""
BASE_M = 0.05
"""Depth of the heightfield's base below its lowest level [m] (MuJoCo's size[3])."""

NCOL = round((X_RANGE_M[1] - X_RANGE_M[0]) / CELL_M) + 1
NROW = round(2 * Y_HALF_M / CELL_M) + 1


def mjcf(height_max_m: float, *, friction: float, timeconst_s: float) -> tuple[str, str]:
    """The MJCF of a rough floor whose bumps reach `height_max_m` [m]: (its `<hfield>` asset,
    its `<geom>`), with the plane floor's contact settings. The elevation is left to the
    episode: compiled, it is 0 (flat)."""
    half_x = (X_RANGE_M[1] - X_RANGE_M[0]) / 2
    asset = (f'<hfield name="{GEOM}" nrow="{NROW}" ncol="{NCOL}" '
             f'size="{half_x:.12g} {Y_HALF_M:.12g} {height_max_m:.12g} {BASE_M:.12g}"/>')
    geom = (f'<geom name="{GEOM}" type="hfield" hfield="{GEOM}" '
            f'pos="{X_RANGE_M[0] + half_x:.12g} 0 0" material="grid" contype="1" '
            f'conaffinity="2" friction="{friction:.12g} 0.005 0.0001" '
            f'solref="{timeconst_s:.12g} 1"/>')
    return asset, geom


@dataclasses.dataclass(frozen=True, eq=False)
class Grid:
    """Where a compiled model's rough floor is (static numbers, never traced)."""

    adr: int            # first index of its elevation in `hfield_data`
    nrow: int           # vertices along y
    ncol: int           # vertices along x
    x0_m: float         # world x of column 0
    y0_m: float         # world y of row 0
    dx_m: float
    dy_m: float
    z0_m: float         # world z of elevation 0
    top_m: float        # world height of elevation 1 above elevation 0

    @staticmethod
    def from_model(mj_model: mujoco.MjModel) -> Grid | None:
        """The rough floor of `mj_model`, or None if it has none (a plane floor)."""
        geom = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, GEOM)
        if geom < 0:
            return None
        field = mj_model.geom_dataid[geom]
        half_x, half_y, top, _ = mj_model.hfield_size[field]
        nrow, ncol = int(mj_model.hfield_nrow[field]), int(mj_model.hfield_ncol[field])
        x, y, z = mj_model.geom_pos[geom]
        return Grid(adr=int(mj_model.hfield_adr[field]), nrow=nrow, ncol=ncol,
                    x0_m=float(x - half_x), y0_m=float(y - half_y),
                    dx_m=float(2 * half_x / (ncol - 1)), dy_m=float(2 * half_y / (nrow - 1)),
                    z0_m=float(z), top_m=float(top))

    @property
    def size(self) -> int:
        return self.nrow * self.ncol

    def vertices_m(self) -> np.ndarray:
        """(nrow, ncol, 2) world (x, y) of each vertex [m], in `hfield_data`'s order."""
        x = self.x0_m + self.dx_m * np.arange(self.ncol)
        y = self.y0_m + self.dy_m * np.arange(self.nrow)
        return np.stack(np.meshgrid(x, y), axis=-1)

    def flat_patch(self) -> np.ndarray:
        """(nrow * ncol,) bool: the vertices of the flat start patch."""
        return (np.linalg.norm(self.vertices_m(), axis=-1) <= FLAT_RADIUS_M).ravel()


def elevation(model, grid: Grid | None):
    """The rough floor's elevation data (nrow * ncol,) of `model` (MJX's or the C engine's),
    or None on the plane (`grid` None)."""
    return None if grid is None else model.hfield_data[grid.adr:grid.adr + grid.size]


def bumps(xp, uniform, roughness_m, grid: Grid):
    """Elevation data (..., nrow * ncol) in [0, 1] of floors whose bumps are `uniform`
    (..., nrow * ncol) in [0, 1] times their roughness (...,) [m], flat on the start patch."""
    scale = xp.clip(xp.asarray(roughness_m) / grid.top_m, 0.0, 1.0)[..., None]
    return xp.where(xp.asarray(grid.flat_patch()), 0.0, uniform * scale)


def height(xp, grid: Grid | None, elevation, x, y):
    """Height of the floor [m] at world (x, y) (any matching shapes): 0 on a plane floor
    (`grid` None); on a rough floor, the surface of MuJoCo's triangles over the vertices'
    `elevation` (nrow * ncol,), each grid cell split along its diagonal from (col, row) to
    (col + 1, row + 1), as MuJoCo's and MJX's heightfield collisions split it. Off the grid,
    the nearest edge cell's plane extended."""
    if grid is None:
        return xp.zeros_like(x)
    u = (x - grid.x0_m) / grid.dx_m
    v = (y - grid.y0_m) / grid.dy_m
    col = xp.clip(xp.floor(u), 0, grid.ncol - 2).astype(xp.int32)
    row = xp.clip(xp.floor(v), 0, grid.nrow - 2).astype(xp.int32)
    fx, fy = u - col, v - row
    cells = elevation.reshape(grid.nrow, grid.ncol)
    h00, h10 = cells[row, col], cells[row, col + 1]
    h01, h11 = cells[row + 1, col], cells[row + 1, col + 1]
    upper = fy >= fx  # the triangle (col, row), (col + 1, row + 1), (col, row + 1)
    level = xp.where(upper, h00 + fx * (h11 - h01) + fy * (h01 - h00),
                     h00 + fx * (h10 - h00) + fy * (h11 - h10))
    return grid.z0_m + grid.top_m * level


def slope_gravity(xp, gravity, slope_rad):
    """Gravity (3,) [m/s^2] as a robot feels it, in the floor's frame, on a floor that descends
    along +x by `slope_rad` (negative: uphill): `gravity` turned about the y axis by that
    angle, so (0, 0, -g) becomes g (sin a, 0, -cos a). A batch of slopes (N,) gives (N, 3).
    `xp` is numpy or jax.numpy (the C engine's replay and the rollout use the same rule)."""
    cos, sin = xp.cos(slope_rad), xp.sin(slope_rad)
    return xp.stack([gravity[0] * cos - gravity[2] * sin, gravity[1] + 0.0 * cos,
                     gravity[0] * sin + gravity[2] * cos], axis=-1)
