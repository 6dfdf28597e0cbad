"""The sinusoidal trajectory generator of eq. 1 of the paper (experiment A).

Each joint's target velocity is a_i sin(w t + p1_i) + b_i cos(w t + p2_i); its target angle is
an integral of that, in closed form so that it never drifts. The zero-mean integral is

    Theta_i(t) = -a_i/w cos(w t + p1_i) + b_i/w sin(w t + p2_i),

and the paper's target, integrated from the initial angle theta0_i, is
theta0_i + Theta_i(t) - Theta_i(0): an oscillation whose centre sits Theta_i(0) away from the
initial posture (up to the amplitude, for some phases). `make` offers that and the same
oscillation centred on the initial posture (theta0_i + Theta_i(t)), each optionally faded in
from the posture over the first seconds (the excursion scaled by min(1, t / fade_in_s)), so
that the first target is the posture the robot stands in.

Eq. 1 is linear in (a_i, b_i) at one shared w, so a weighted sum of such oscillations is one
again: `combine` builds the eq. 1 parameters of joints that follow linear combinations of a few
oscillating coordinates (a gait's sway, swing and lift), with phasors.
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


def oscillation(params: SinusoidParams, time_s) -> jax.Array:
    """The zero-mean integral Theta (J,) [rad] of eq. 1's velocity at time_s."""
    w = params.frequency_rad_s
    return (-params.sin_gain_rad_s / w * jnp.cos(w * time_s + params.sin_phase_rad)
            + params.cos_gain_rad_s / w * jnp.sin(w * time_s + params.cos_phase_rad))


def target_angle(params: SinusoidParams, initial_rad: jax.Array, time_s) -> jax.Array:
    """Target joint angles (J,) [rad]: the exact time integral of eq. 1 from initial_rad."""
    return initial_rad + oscillation(params, time_s) - oscillation(params, 0.0)


def fade_in(time_s, fade_in_s: float):
    """The share of the oscillation in the target at time_s: min(1, t / fade_in_s) (1 for a
    fade of 0 s)."""
    if fade_in_s <= 0:
        return jnp.ones_like(time_s)
    return jnp.minimum(time_s / fade_in_s, 1.0)


def make(initial_rad, walking_index, *, centred: bool = False, fade_in_s: float = 0.0,
         low_rad=None, high_rad=None) -> Controller:
    """Eq. 1 as a `Controller` of a robot with J joints. The joints `walking_index` (W,) follow
    their oscillation: integrated from the initial angle (the paper's, `centred` False) or
    centred on it, faded in over `fade_in_s` [s]; targets are clipped to [low_rad, high_rad]
    (J,) where given. Every other joint's target is its initial angle `initial_rad` (J,) [rad],
    so the PD law holds it there. Params: `SinusoidParams` of W joints. No state."""
    initial = jnp.asarray(initial_rad)
    walking = jnp.asarray(walking_index)
    bounds = None if low_rad is None else (jnp.asarray(low_rad)[walking],
                                          jnp.asarray(high_rad)[walking])

    def init(params):
        return jnp.zeros(())

    def step(params, state, obs, dt_s):
        start = initial.astype(obs.joint_angles_rad.dtype)
        excursion = oscillation(params, obs.time_s)
        if not centred:
            excursion = excursion - oscillation(params, 0.0)
        moving = start[walking] + fade_in(obs.time_s, fade_in_s) * excursion
        if bounds is not None:
            moving = jnp.clip(moving, bounds[0].astype(moving.dtype),
                              bounds[1].astype(moving.dtype))
        return state, start.at[walking].set(moving)

    return Controller(init=init, step=step)


def phasor(params: SinusoidParams) -> jax.Array:
    """Complex velocity phasors V (J,) of eq. 1: velocity(t) = Re(V exp(i w t)), where
    a sin(x + p1) + b cos(x + p2) gives V = a exp(i (p1 - pi/2)) + b exp(i p2)."""
    return (params.sin_gain_rad_s * jnp.exp(1j * (params.sin_phase_rad - jnp.pi / 2))
            + params.cos_gain_rad_s * jnp.exp(1j * params.cos_phase_rad))


def combine(coordinates: SinusoidParams, weights) -> SinusoidParams:
    """Eq. 1's parameters of J joints that each follow a weighted sum of C oscillating
    coordinates: joint j moves by sum_c weights[j, c] x coordinate c (weights (J, C), constant).
    Each joint's motion is one sinusoid at the same w, written as eq. 1's sin term alone
    (b_j = p2_j = 0), so the joints' velocities and zero-mean integrals are exactly the
    weighted sums of the coordinates'."""
    v = jnp.asarray(weights, jnp.result_type(float)) @ phasor(coordinates)
    zero = jnp.zeros(v.shape, coordinates.sin_gain_rad_s.dtype)
    return SinusoidParams(
        sin_gain_rad_s=jnp.abs(v).astype(zero.dtype),
        cos_gain_rad_s=zero,
        sin_phase_rad=(jnp.angle(v) + jnp.pi / 2).astype(zero.dtype),
        cos_phase_rad=zero,
        frequency_rad_s=coordinates.frequency_rad_s)
