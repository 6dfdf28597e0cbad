"""Objectives: episode metrics -> fitness, higher is better, by name.

Every objective maps a diverged (quarantined) robot, and any NaN, to -inf, so that selection
never picks it and it is counted rather than hidden.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from pinojax.rollout import EpisodeMetrics

_STABILITY_FLOOR_RAD = 1e-3  # guards eq. 13 against a robot whose upper body never turns


def distance(m: EpisodeMetrics) -> jax.Array:
    """Movability, eq. 10/11: horizontal distance of the centre of mass from its start [m]."""
    return m.distance_m


def forward(m: EpisodeMetrics) -> jax.Array:
    """Distance walked along +x [m] (a variant of eq. 10 that does not reward walking back)."""
    return m.forward_m


def efficiency(m: EpisodeMetrics) -> jax.Array:
    """Eq. 12: 1 / (1 + integral of sum_i |tau_i| dt)."""
    return 1.0 / (1.0 + m.torque_integral_nms)


def stability(m: EpisodeMetrics) -> jax.Array:
    """Eq. 13: 1 / integral of |upper-body angular velocity| dt (floored at 1e-3 rad)."""
    return 1.0 / jnp.maximum(m.angular_velocity_integral_rad, _STABILITY_FLOOR_RAD)


def pino(m: EpisodeMetrics) -> jax.Array:
    """Eq. 2, the PINO walking score: 800 - 1000 h_foot - 5 P_max - 0.1 E - 0.8 neck + 5 t."""
    return (800.0 - 1000.0 * m.foot_lift_max_m - 5.0 * m.power_max_w - 0.1 * m.energy_j
            - 0.8 * m.tilt_max_deg + 5.0 * m.time_alive_s)


REGISTRY: dict[str, Callable[[EpisodeMetrics], jax.Array]] = {
    "distance": distance, "forward": forward, "efficiency": efficiency,
    "stability": stability, "pino": pino,
}


def check_names(names) -> tuple[str, ...]:
    """The names, validated; a one-line ValueError naming the choices otherwise."""
    names = (names,) if isinstance(names, str) else tuple(names)
    unknown = [n for n in names if n not in REGISTRY]
    if unknown or not names:
        raise ValueError(f"unknown objective {', '.join(unknown) or '(none)'}; choose from "
                         f"{', '.join(REGISTRY)}")
    return names


def evaluate(names, metrics: EpisodeMetrics) -> jax.Array:
    """Fitness (..., K) for objectives `names`; diverged robots and NaN get -inf."""
    values = jnp.stack([REGISTRY[n](metrics) for n in check_names(names)], axis=-1)
    bad = metrics.diverged[..., None] | ~jnp.isfinite(values)
    return jnp.where(bad, -jnp.inf, values)
