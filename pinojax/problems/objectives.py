"""Objectives: episode metrics (and the simulation setting) -> fitness, higher is better.

Every objective maps a diverged (quarantined) robot, and any NaN, to -inf, so that selection
never picks it and it is counted rather than hidden.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from pinojax.engine import gait
from pinojax.engine.rollout import EpisodeMetrics
from pinojax.engine.sim_config import SimConfig

_STABILITY_FLOOR_RAD = 1e-3  # guards eq. 13 against a robot whose upper body never turns


def distance(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Movability, eq. 10/11: horizontal distance of the centre of mass from its start [m]."""
    return m.distance_m


def forward(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Distance walked along +x [m] (a variant of eq. 10 that does not reward walking back)."""
    return m.forward_m


def walk(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """The default: eq. 10 counted only while the robot is upright, up to a walking pace, and
    scaled by the square of the share of the episode it stayed upright [m].

        min(forward_upright, pace x episode) x (time upright / episode)^2

    forward_upright is the forward (+x) displacement of the centre of mass until the last
    instant the robot was upright (`pinojax.engine.gait.is_upright`); pace is `sim.walk_pace_m_s`.
    Why not eq. 10 itself: a robot that falls scores the distance its centre of mass travels
    while falling, about its own height (a median 0.55 m for a held posture), which no 5-s walk
    of this robot beats. Here a fall adds nothing; the square makes a robot that falls halfway
    score a quarter of its distance; and the cap stops paying for speed beyond a walking pace.
    Measured on CPU runs of 64 x 40: with the plain share the best robots ran at 0.19 m/s and
    fell after 3.5 s; with the square but no cap one ran 5 s at 0.23 m/s, so close to falling
    that re-simulating it in another batch made it fall at 3.7 s.
    """
    episode_s = sim.episode_length_s
    credited = jnp.minimum(m.forward_upright_m, sim.walk_pace_m_s * episode_s)
    return credited * (m.time_upright_s / episode_s) ** 2


#: What `walk_on` pays for each metre a walk covers beyond the pace, against 1 below it.
WALK_ON_RATE = 0.5


def walk_on(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """`walk` that goes on paying once robots walk [m]: its capped credit, plus half of each
    metre beyond the pace for an episode that is a walk (`pinojax.engine.gait.walks`: the whole
    episode upright, alternating steps, no fall or stall).

        walk + 0.5 x max(0, forward_upright - pace x episode) x [walks]

    Under `walk` every walker at the pace ties (in the H100 run of 8 seeds every seed's best sat
    at the cap from generation 19-156 on, while walkers 0.6-1.0 m long were in its last
    generation). Here the farther walker wins, but at half the rate, and only while it stays a
    walk: a robot that runs until it falls earns no more than under `walk`.
    """
    episode_s = sim.episode_length_s
    beyond = jnp.maximum(m.forward_upright_m - sim.walk_pace_m_s * episode_s, 0.0)
    return walk(m, sim) + WALK_ON_RATE * beyond * gait.walks(m, sim)


def walk_distance(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Movability that credits walking (experiment C's default): the `walk` objective without
    its cap, forward_upright x (time upright / episode)^2 [m]. A fall adds nothing and a robot
    that falls halfway scores a quarter of its distance, as in `walk`; a faster walk scores
    more, so that the walkers of a front differ in movability and trade it against efficiency
    or stability (under `walk` every walker at the pace would tie)."""
    episode_s = sim.episode_length_s
    return m.forward_upright_m * (m.time_upright_s / episode_s) ** 2


def efficiency(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 12: 1 / (1 + integral of sum_i |tau_i| dt)."""
    return 1.0 / (1.0 + m.torque_integral_nms)


def stability(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 13: 1 / integral of |upper-body angular velocity| dt (floored at 1e-3 rad)."""
    return 1.0 / jnp.maximum(m.angular_velocity_integral_rad, _STABILITY_FLOOR_RAD)


def pino(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 2 as first read: 800 - 1000 h_foot - 5 P_max - 0.1 E - 0.8 neck + 5 t, with
    energy_max the peak mechanical power [W] and time the time alive [s] (a robot that stands
    still until the stall rule ends its episode earns it too)."""
    return (800.0 - 1000.0 * m.foot_lift_max_m - 5.0 * m.power_max_w - 0.1 * m.energy_j
            - 0.8 * m.tilt_max_deg + 5.0 * m.time_alive_s)


def time_walked_s(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 2's "time for which PINO can walk" [s]: the time upright, credited only as far as
    the robot walked,

        min(time upright, forward_upright / pace, steps x step credit),

    so a robot earns a second for each `sim.walk_pace_m_s` x 1 s its centre of mass moved
    forward while upright, and for each of its alternating steps (`pinojax.engine.gait`) at most
    `sim.walk_step_credit_s`. Standing still earns 0, walking back 0, sliding forward without
    lifting a foot 0."""
    progress = jnp.maximum(m.forward_upright_m, 0.0) / sim.walk_pace_m_s
    stepping = m.steps * sim.walk_step_credit_s
    return jnp.minimum(jnp.minimum(m.time_upright_s, progress), stepping)


def pino_walk(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 2 read so that walking earns its time term (experiment A's default):

        800 - 1000 h_foot - 5 e_max - 0.1 E - 0.8 neck + 5 t_walk

    h_foot: highest foot lift [m]; E: mechanical energy sum_i |tau_i qdot_i| integrated [J];
    neck: largest head tilt from vertical [deg]; t_walk: `time_walked_s`; e_max: the largest
    energy of one physics step [J] (peak power x timestep), so that eq. 2's energy_max and
    energy_sum are the maximum and the sum of one series, "the energy of robot" per step.
    Measured (experiments/PINO.md): read as eq. 2 is in `pino`, the evolved walkers' peak power
    of 6-13 W costs them 30-70 points and a robot that stays up 10 s without walking wins
    (the GA's best: 832.2); read here, the evolved walkers score 831.5-838.0 and a robot that
    stands still at most 800.
    """
    energy_max_j = m.power_max_w * sim.timestep_s
    return (800.0 - 1000.0 * m.foot_lift_max_m - 5.0 * energy_max_j - 0.1 * m.energy_j
            - 0.8 * m.tilt_max_deg + 5.0 * time_walked_s(m, sim))


#: Points pino_steady takes for each radian the upper body turned (eq. 13's integral).
STEADY_POINTS_PER_RAD = 2.0


def pino_steady(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """`pino_walk` less 2 points per radian of upper-body turning: eq. 2 with eq. 13's
    stability measure (the integral of |upper-body angular velocity| over the episode [rad])
    as one more penalty,

        pino_walk - 2 x integral |w_upper| dt.

    Why: under pino_walk the GA's walkers rock (0.6-1.15 rad/s at 2.9-3.1 Hz) while a slower,
    smaller-swaying variant of the same gait turns 0.43 rad/s and falls less. At 2 points per
    radian a 10-s walker pays 8-16 points and a robot that stands until the stall rule stops
    it less than one. Measured (experiments/PINO.md, "Turning less"): in a 4 x 32 x 30 run it
    did worse than pino_walk (one seed's best stands, the others fall more often), so it is
    an option, not experiment A's default.
    """
    return pino_walk(m, sim) - STEADY_POINTS_PER_RAD * m.angular_velocity_integral_rad


#: The upper body's mean turning rate at which `pino_smooth` credits a walked second nothing.
SMOOTH_RATE_ZERO_RAD_S = 1.0


def turning_rate_rad_s(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 13's integral per second alive: the upper body's mean angular speed [rad/s]."""
    return m.angular_velocity_integral_rad / jnp.maximum(m.time_alive_s, sim.timestep_s)


def pino_smooth(m: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Eq. 2 with each walked second worth less the more the upper body turns:

        pino_walk - 5 x t_walk x min(rate / 1 rad/s, 1)

    rate: `turning_rate_rad_s`, the mean |upper-body angular velocity| while alive. A walked
    second earns eq. 2's 5 points at no turning, 2 at 0.6 rad/s (the evolved 3-Hz walkers),
    none at 1 rad/s and above (the hand-designed march turns 0.94). Why not `pino_steady`'s
    points per radian: the integral grows with the time alive, so a penalty on it costs a
    walker more for every second it stays up, and a robot that stands until the stall rule
    stops it pays almost nothing; here turning only discounts the credit for walking, so
    walking still beats standing at any rate below 1 rad/s, and a walk that turns less
    wins by up to 5 points a second.
    """
    rate = jnp.minimum(turning_rate_rad_s(m, sim) / SMOOTH_RATE_ZERO_RAD_S, 1.0)
    return pino_walk(m, sim) - 5.0 * time_walked_s(m, sim) * rate


REGISTRY: dict[str, Callable[[EpisodeMetrics, SimConfig], jax.Array]] = {
    "walk": walk, "walk_on": walk_on, "walk_distance": walk_distance, "distance": distance, "movability": distance,
    "forward": forward, "efficiency": efficiency,
    "stability": stability, "pino": pino, "pino_walk": pino_walk, "pino_steady": pino_steady,
    "pino_smooth": pino_smooth,
}


def check_names(names) -> tuple[str, ...]:
    """The names, validated; a one-line ValueError naming the choices otherwise."""
    names = (names,) if isinstance(names, str) else tuple(names)
    unknown = [n for n in names if n not in REGISTRY]
    if unknown or not names:
        raise ValueError(f"unknown objective {', '.join(unknown) or '(none)'}; choose from "
                         f"{', '.join(REGISTRY)}")
    return names


def evaluate(names, metrics: EpisodeMetrics, sim: SimConfig) -> jax.Array:
    """Fitness (..., K) for objectives `names`; diverged robots and NaN get -inf."""
    values = jnp.stack([REGISTRY[n](metrics, sim) for n in check_names(names)], axis=-1)
    bad = metrics.diverged[..., None] | ~jnp.isfinite(values)
    return jnp.where(bad, -jnp.inf, values)
