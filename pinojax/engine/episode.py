"""The rules of an episode, written once for both engines.

A robot's episode ends when it falls, stalls or diverges; until then every control step adds
to its metrics (`EpisodeMetrics`). This module holds those rules over plain arrays, with `xp`
the array namespace: `jax.numpy` in the MJX rollout (`pinojax.engine.rollout`, batched and compiled),
`numpy` in the C engine's replay (`pinojax.engine.replay`, one robot in float64). Each engine reads
the few quantities the rules need from its own state (`StepReading`) and hands them to
`account`, so the two engines cannot drift apart.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from pinojax.engine import floor, gait
from pinojax.engine.sim_config import SimConfig


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class EpisodeMetrics:
    """Per-episode results of one robot (add a leading (P,) axis for a population)."""

    com_start_m: jax.Array          # (3,) centre of mass at the start
    com_end_m: jax.Array            # (3,) centre of mass when the robot stopped or time ran out
    torque_integral_nms: jax.Array  # integral of sum_i |tau_i| dt  [N*m*s]
    angular_velocity_integral_rad: jax.Array  # integral of |upper-body angular velocity| dt [rad]
    foot_lift_max_m: jax.Array      # highest lift of a foot above the floor [m]
    power_max_w: jax.Array          # max over time of sum_i |tau_i qdot_i| [W]
    energy_j: jax.Array             # integral of sum_i |tau_i qdot_i| dt [J]
    tilt_max_deg: jax.Array         # largest tilt of the upper body from vertical [deg]
    time_alive_s: jax.Array         # time until the robot stopped (or the episode length) [s]
    com_upright_m: jax.Array        # (3,) centre of mass at the last instant it was upright
    time_upright_s: jax.Array       # that instant [s] (see `pinojax.engine.gait.is_upright`)
    com_height_min_m: jax.Array     # lowest height of the centre of mass while alive [m]
    steps: jax.Array                # int32: alternating steps (`pinojax.engine.gait.count_steps`)
    fell: jax.Array                 # bool: a part other than the feet touched the floor
    stalled: jax.Array              # bool: stayed in place for the stall time
    diverged: jax.Array             # bool: NaN/Inf or exploding state, quarantined

    @property
    def distance_m(self) -> jax.Array:
        """Horizontal distance of the centre of mass from its start (eq. 10) [m]."""
        return jnp.linalg.norm(self.com_end_m[..., :2] - self.com_start_m[..., :2], axis=-1)

    @property
    def forward_m(self) -> jax.Array:
        """Displacement of the centre of mass along +x [m]."""
        return self.com_end_m[..., 0] - self.com_start_m[..., 0]

    @property
    def forward_upright_m(self) -> jax.Array:
        """Displacement of the centre of mass along +x until it was last upright [m]."""
        return self.com_upright_m[..., 0] - self.com_start_m[..., 0]

    @property
    def speed_m_s(self) -> jax.Array:
        """Mean forward speed of the centre of mass while alive [m/s]."""
        return self.forward_m / jnp.maximum(self.time_alive_s, 1e-9)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Tally:
    """What the rules carry from one control step to the next: the metrics so far and the
    clocks and flags that decide when the episode ends."""

    metrics: EpisodeMetrics
    alive: jax.Array            # bool: neither fallen, stalled nor diverged yet
    stall_anchor_m: jax.Array   # (2,) COM position the stall clock measures from
    stall_anchor_s: jax.Array   # time the COM was last that far from the anchor [s]
    upright: jax.Array          # bool: upright at every control step so far
    step_counter: gait.StepCounter


@dataclasses.dataclass(frozen=True)
class StepReading:
    """What the rules read of the robot after one control step (either engine's state)."""

    time_s: object                 # simulation time [s]
    com_m: object                  # (3,) centre of mass of the root body's subtree [m]
    lowest_fall_point_m: object    # (F,) lowest point of each fall capsule above the floor [m]
    qpos: object                   # generalized positions (for the finite check)
    qvel: object                   # generalized velocities [m/s, rad/s]
    angular_speed_rad_s: object    # |angular velocity| of the floating base [rad/s]
    tilt_deg: object               # tilt of the upper body from vertical [deg]
    foot_heights_m: object         # (2,) lowest contact sphere of each foot above the floor [m]
    torque_integral_nms: object    # this control step's integral of sum |tau| dt [N*m*s]
    energy_j: object               # ... its mechanical energy [J]
    power_max_w: object            # ... and its largest mechanical power [W]


def lowest_fall_points(xp, capsule_z_m, axis_z, half_length_m, radius_m, floor_m=0.0):
    """Lowest point of each fall capsule above the floor [m]: its centre's height less
    |axis_z| x its half length less its radius (`axis_z` is the z component of the capsule's
    axis), less the floor's height under it, `floor_m` (`floor_under_capsules`)."""
    return capsule_z_m - xp.abs(axis_z) * half_length_m - radius_m - floor_m


def floor_under_capsules(xp, grid, elevation, centre_m, axis, half_length_m):
    """Height of the floor [m] under the lower end of each capsule's segment (its centre
    (F, 3) moved half its length along its axis (F, 3), downwards): `pinojax.engine.floor.height`
    there on a rough floor (`grid`, `elevation`), 0 on the plane (`grid` None)."""
    if grid is None:
        return 0.0
    down = -xp.where(axis[..., 2] >= 0, 1.0, -1.0)
    end = centre_m[..., :2] + (down * half_length_m)[..., None] * axis[..., :2]
    return floor.height(xp, grid, elevation, end[..., 0], end[..., 1])


def foot_heights(xp, grid, elevation, sphere_centre_m, radius_m):
    """Height of each foot's lowest contact sphere above the floor under it (2,) [m], of the
    spheres' centres (2, S, 3) and radii (2, S) (`grid` None: the plane)."""
    under = floor.height(xp, grid, elevation, sphere_centre_m[..., 0], sphere_centre_m[..., 1])
    return xp.min(sphere_centre_m[..., 2] - radius_m - under, axis=1)


def tilt_deg(xp, axis_z_z):
    """Tilt from vertical [deg] of a body whose local z axis has world z component `axis_z_z`."""
    return xp.degrees(xp.arccos(xp.clip(axis_z_z, -1.0, 1.0)))


def health(xp, reading: StepReading, sim: SimConfig):
    """(fell, diverged): a fall capsule below `sim.fall_clearance_m`; a non-finite state or a
    speed above `sim.max_speed`."""
    fell = xp.any(reading.lowest_fall_point_m < sim.fall_clearance_m)
    finite = xp.all(xp.isfinite(reading.qpos)) & xp.all(xp.isfinite(reading.qvel))
    diverged = ~finite | xp.any(xp.abs(reading.qvel) > sim.max_speed)
    return fell, diverged


def start(xp, com_m, dtype) -> Tally:
    """The tally at the initial state, whose centre of mass is `com_m` (3,)."""
    zero = xp.zeros((), dtype)
    metrics = EpisodeMetrics(
        com_start_m=com_m, com_end_m=com_m, torque_integral_nms=zero,
        angular_velocity_integral_rad=zero, foot_lift_max_m=zero, power_max_w=zero,
        energy_j=zero, tilt_max_deg=zero, time_alive_s=zero, com_upright_m=com_m,
        time_upright_s=zero, com_height_min_m=com_m[2], steps=xp.asarray(0, xp.int32),
        fell=xp.asarray(False), stalled=xp.asarray(False), diverged=xp.asarray(False))
    return Tally(metrics=metrics, alive=xp.asarray(True), stall_anchor_m=com_m[:2],
                 stall_anchor_s=zero, upright=xp.asarray(True),
                 step_counter=gait.start_counter(xp))


def account(xp, tally: Tally, reading: StepReading, sim: SimConfig) -> Tally:
    """The tally after one control step.

    The stall clock restarts whenever the centre of mass has moved more than
    `sim.stall_distance_m` from its anchor; a robot stalls when it has not for
    `sim.stall_time_s`. Metrics count only while alive and not diverged; a fall wins over a
    stall in the same step; a diverged step contributes nothing.
    """
    metrics = tally.metrics
    fell, diverged = health(xp, reading, sim)
    com, time_s = reading.com_m, reading.time_s
    moved = xp.linalg.norm(com[:2] - tally.stall_anchor_m) > sim.stall_distance_m
    anchor = xp.where(moved, com[:2], tally.stall_anchor_m)
    anchor_s = xp.where(moved, time_s, tally.stall_anchor_s)
    stalled = time_s - anchor_s >= sim.stall_time_s

    count = tally.alive & ~diverged
    feet = reading.foot_heights_m
    upright = tally.upright & gait.is_upright(reading.tilt_deg, com[2],
                                              metrics.com_start_m[2], sim)
    step_counter = jax.tree_util.tree_map(
        lambda new, old: xp.where(count, new, old),
        gait.count_steps(tally.step_counter, feet, sim, xp), tally.step_counter)

    def keep(new, old):
        return xp.where(count, new, old)

    metrics = EpisodeMetrics(
        com_start_m=metrics.com_start_m,
        com_end_m=keep(com, metrics.com_end_m),
        torque_integral_nms=keep(metrics.torque_integral_nms + reading.torque_integral_nms,
                                 metrics.torque_integral_nms),
        angular_velocity_integral_rad=keep(
            metrics.angular_velocity_integral_rad
            + reading.angular_speed_rad_s * sim.control_dt_s,
            metrics.angular_velocity_integral_rad),
        foot_lift_max_m=keep(xp.maximum(metrics.foot_lift_max_m, xp.max(feet)),
                             metrics.foot_lift_max_m),
        power_max_w=keep(xp.maximum(metrics.power_max_w, reading.power_max_w),
                         metrics.power_max_w),
        energy_j=keep(metrics.energy_j + reading.energy_j, metrics.energy_j),
        tilt_max_deg=keep(xp.maximum(metrics.tilt_max_deg, reading.tilt_deg),
                          metrics.tilt_max_deg),
        time_alive_s=keep(time_s, metrics.time_alive_s),
        com_upright_m=xp.where(count & upright, com, metrics.com_upright_m),
        time_upright_s=xp.where(count & upright, time_s, metrics.time_upright_s),
        com_height_min_m=keep(xp.minimum(metrics.com_height_min_m, com[2]),
                              metrics.com_height_min_m),
        steps=step_counter.steps,
        fell=metrics.fell | (count & fell),
        stalled=metrics.stalled | (count & ~fell & stalled),
        diverged=metrics.diverged | (tally.alive & diverged),
    )
    return Tally(metrics=metrics, alive=tally.alive & ~fell & ~stalled & ~diverged,
                 stall_anchor_m=anchor, stall_anchor_s=anchor_s, upright=upright,
                 step_counter=step_counter)
