"""What every controller is: a pure init/step pair over its own params and state."""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Observation:
    """What a controller may read at one control update."""

    joint_angles_rad: jax.Array       # (J,)
    joint_velocities_rad_s: jax.Array  # (J,)
    foot_force_per_weight: jax.Array  # (2,) normal force on each foot / robot weight
    trunk_pitch_rad: jax.Array        # () forward lean of the root body (an IMU's pitch)
    trunk_roll_rad: jax.Array         # () lean of the root body to the robot's right
    time_s: jax.Array                 # () time since the episode began


class Controller(NamedTuple):
    """`init(params) -> state`; `step(params, state, observation, dt_s) -> (state, targets)`.

    Targets are joint angles [rad], tracked by the robot's saturated PD law.
    """

    init: Callable[[Any], Any]
    step: Callable[[Any, Any, Observation, float], tuple[Any, jax.Array]]
