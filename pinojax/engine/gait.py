"""Gait measurement: alternating steps from foot heights, and whether an episode is a walk.

A *step* is a touchdown of a foot that has been lifted at least `step_clearance_m` off the
floor since it last touched down, landing after the other foot's last counted step (or as the
first step of the episode). Shuffling a foot without lifting it, or lifting the same foot twice
in a row, counts nothing. A foot *touches down* when its lowest point comes within
`touchdown_height_m` of the floor.

A robot *walks* when it lasted the whole episode without falling, stalling or diverging, stayed
upright all along (upper body within `upright_tilt_deg` of vertical and its centre of mass at
least `upright_height_fraction` of its starting height), took at least `walk_min_steps` steps
and moved its centre of mass forward at `walk_min_speed_m_s` or more on average.

The functions work on arrays of any leading shape, of `jax.numpy` (the MJX rollout) or of
`numpy` (the C-engine replay, `xp=numpy`), so both engines and the tests share them.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from pinojax.engine.sim_config import SimConfig


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class StepCounter:
    """Per robot: which feet are in the air, the foot of the last step, and the step count."""

    lifted: jax.Array     # (2,) bool: the foot rose above the step clearance since touchdown
    last_foot: jax.Array  # () int32: 0 left, 1 right, -1 before the first step
    steps: jax.Array      # () int32: alternating steps so far


def start_counter(xp=jnp) -> StepCounter:
    """No foot lifted, no step yet (arrays of `xp`: jax.numpy or numpy)."""
    return StepCounter(lifted=xp.zeros(2, bool), last_foot=xp.asarray(-1, xp.int32),
                       steps=xp.asarray(0, xp.int32))


def count_steps(counter: StepCounter, foot_height_m: jax.Array, sim: SimConfig,
                xp=jnp) -> StepCounter:
    """The counter after one observation of the two feet's lowest points above the floor (2,)
    [m] (arrays of `xp`: jax.numpy or numpy). Should both feet land at once, the left one is
    taken first."""
    lifted = counter.lifted | (foot_height_m > sim.step_clearance_m)
    down = lifted & (foot_height_m <= sim.touchdown_height_m)
    last, steps = counter.last_foot, counter.steps
    for foot in (0, 1):
        new_step = down[foot] & (last != foot)
        steps = steps + new_step.astype(xp.int32)
        last = xp.where(down[foot], xp.int32(foot), last)
    return StepCounter(lifted=lifted & ~down, last_foot=last, steps=steps)


def is_upright(tilt_deg, com_height_m, start_height_m, sim: SimConfig):
    """Upper body within the upright tilt and centre of mass high enough (bool)."""
    return ((tilt_deg <= sim.upright_tilt_deg)
            & (com_height_m >= sim.upright_height_fraction * start_height_m))


def walks(metrics, sim: SimConfig):
    """Whether each episode (`rollout.EpisodeMetrics`, any leading shape) is a walk (bool)."""
    # An episode that did not fall, stall or diverge ran to its end (its float32 clock may read
    # a little less or more than the episode length).
    whole = ~metrics.fell & ~metrics.stalled & ~metrics.diverged
    upright = metrics.time_upright_s >= metrics.time_alive_s
    fast = metrics.forward_m >= sim.walk_min_speed_m_s * metrics.time_alive_s
    return whole & upright & (metrics.steps >= sim.walk_min_steps) & fast


#: How an episode ended, as pareto.csv's `gait` column says it (`classify`).
GAIT_CLASSES = ("walks", "falls", "stands still", "moves")


def classify(metrics, sim: SimConfig, still_m: float = 0.05):
    """Each episode's gait class (host side, a NumPy array of `GAIT_CLASSES`): "walks"
    (`walks`), else "falls", else "stands still" when its centre of mass moved less than
    `still_m` [m], else "moves" (it lasted without walking)."""
    import numpy as np

    walking = np.asarray(walks(metrics, sim))
    fell = np.asarray(metrics.fell)
    still = np.asarray(metrics.distance_m) < still_m
    return np.where(walking, "walks", np.where(fell, "falls",
                                               np.where(still, "stands still", "moves")))
