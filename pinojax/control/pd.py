"""Joint-space PD control saturated at the actuator torque limit."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def pd_torque(target_rad: jax.Array, angle_rad: jax.Array, velocity_rad_s: jax.Array,
              kp_nm_per_rad: float, kd_nms_per_rad: float, limit_nm: float) -> jax.Array:
    """Torque [N*m] that drives each joint towards its target, clipped to +-limit_nm.

    tau = clip(kp (target - angle) - kd velocity, -limit, limit). The target velocity is taken as
    zero, as a hobby servo does.
    """
    torque = kp_nm_per_rad * (target_rad - angle_rad) - kd_nms_per_rad * velocity_rad_s
    return jnp.clip(torque, -limit_nm, limit_nm)
