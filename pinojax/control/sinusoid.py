"""The sinusoidal trajectory generator of eq. 1 of the paper (experiment A).

Each joint's target velocity is a_i sin(w t + p1_i) + b_i cos(w t + p2_i); its target angle is
the integral of that from the initial angle, in closed form so that it never drifts:

    theta_i(t) = theta0_i + a_i/w (cos p1_i - cos(w t + p1_i)) + b_i/w (sin(w t + p2_i) - sin p2_i)
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from pinojax.control.base import Controller


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SinusoidParams:
    sin_gain_rad_s: jax.Array   # a_i (J,) [rad/s]
    cos_gain_rad_s: jax.Array   # b_i (J,) [rad/s]
    sin_phase_rad: jax.Array    # p1_i (J,)
    cos_phase_rad: jax.Array    # p2_i (J,)
    frequency_rad_s: jax.Array  # w, shared [rad/s]


def target_velocity(params: SinusoidParams, time_s) -> jax.Array:
    """Target joint velocities (J,) [rad/s] at time_s (eq. 1)."""
    w = params.frequency_rad_s
    return (params.sin_gain_rad_s * jnp.sin(w * time_s + params.sin_phase_rad)
            + params.cos_gain_rad_s * jnp.cos(w * time_s + params.cos_phase_rad))


def target_angle(params: SinusoidParams, initial_rad: jax.Array, time_s) -> jax.Array:
    """Target joint angles (J,) [rad]: the exact time integral of eq. 1 from initial_rad."""
    w = params.frequency_rad_s
    a, b, p1, p2 = (params.sin_gain_rad_s, params.cos_gain_rad_s, params.sin_phase_rad,
                    params.cos_phase_rad)
    return (initial_rad + a / w * (jnp.cos(p1) - jnp.cos(w * time_s + p1))
            + b / w * (jnp.sin(w * time_s + p2) - jnp.sin(p2)))


def make(initial_rad, walking_index) -> Controller:
    """Eq. 1 as a `Controller` of a robot with J joints: the joints `walking_index` (W,) follow
    `target_angle` from their initial angle; every other joint's target is its initial angle
    `initial_rad` (J,) [rad], so the PD law holds it there. Params: `SinusoidParams` of W
    joints. The controller has no state (an empty array)."""
    initial = jnp.asarray(initial_rad)
    walking = jnp.asarray(walking_index)

    def init(params):
        return jnp.zeros(())

    def step(params, state, obs, dt_s):
        start = initial.astype(obs.joint_angles_rad.dtype)
        moving = target_angle(params, start[walking], obs.time_s)
        return state, start.at[walking].set(moving)

    return Controller(init=init, step=step)
