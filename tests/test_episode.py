"""The episode's rules (`pinojax.engine.episode`) on constructed readings, in NumPy and in JAX."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.engine import episode
from pinojax.engine.sim_config import SimConfig

SIM = SimConfig(timestep_s=0.001, episode_s=2.0, stall_time_s=0.5)
DT = SIM.control_dt_s


def reading(xp, t, x, *, feet=(0.0, 0.0), lowest=0.05, tilt=2.0, speed=0.5, qvel=0.1,
            z=0.5):
    return episode.StepReading(
        time_s=xp.asarray(t), com_m=xp.asarray([x, 0.0, z]),
        lowest_fall_point_m=xp.asarray([lowest, 0.2]), qpos=xp.zeros(7),
        qvel=xp.full(6, qvel), angular_speed_rad_s=xp.asarray(speed),
        tilt_deg=xp.asarray(tilt), foot_heights_m=xp.asarray(feet),
        torque_integral_nms=xp.asarray(0.01), energy_j=xp.asarray(0.02),
        power_max_w=xp.asarray(3.0 + x))


def walk(xp, steps, overrides=None):
    """`steps` control steps forward at 0.1 m/s with the feet lifting in turn; `overrides`
    maps a step index to keyword arguments of `reading` for that step."""
    overrides = overrides or {}
    tally = episode.start(xp, xp.asarray([0.0, 0.0, 0.5]), xp.float64)
    for k in range(1, steps + 1):
        phase = (k // 20) % 4  # left up, down, right up, down
        feet = {0: (0.01, 0.0), 1: (0.0, 0.0), 2: (0.0, 0.01), 3: (0.0, 0.0)}[phase]
        kwargs = dict(feet=feet, **overrides.get(k, {}))
        tally = episode.account(xp, tally, reading(xp, k * DT, 1e-4 * k, **kwargs), SIM)
    return tally


def as_numpy(tally):
    return jax.tree_util.tree_map(np.asarray, tally)


def test_a_walk_counts_its_steps_time_and_effort():
    tally = walk(np, 400)
    m = tally.metrics
    assert bool(tally.alive) and not (m.fell or m.stalled or m.diverged)
    assert int(m.steps) == 10  # a touchdown every 40 ms from 20 ms on, the feet alternating
    assert float(m.time_alive_s) == pytest.approx(400 * DT)
    assert float(m.forward_m) == pytest.approx(0.04)
    assert float(m.angular_velocity_integral_rad) == pytest.approx(400 * 0.5 * DT)
    assert float(m.energy_j) == pytest.approx(400 * 0.02)
    assert float(m.power_max_w) == pytest.approx(3.04)
    assert float(m.foot_lift_max_m) == pytest.approx(0.01)
    assert float(m.time_upright_s) == pytest.approx(400 * DT)


def test_a_fall_freezes_the_metrics_and_a_diverged_step_adds_nothing():
    fell = walk(np, 300, {150: {"lowest": -0.01}})
    m = fell.metrics
    assert not bool(fell.alive) and bool(m.fell) and not bool(m.stalled)
    assert float(m.time_alive_s) == pytest.approx(150 * DT)  # the falling step still counts
    assert float(m.forward_m) == pytest.approx(150e-4)
    diverged = walk(np, 300, {150: {"qvel": np.inf}})
    m = diverged.metrics
    assert bool(m.diverged) and not bool(m.fell)
    assert float(m.time_alive_s) == pytest.approx(149 * DT)  # its last finite step
    tilted = walk(np, 300, {100: {"tilt": 45.0}})
    assert bool(tilted.alive)  # leaning is not a fall, but the walk is upright only until then
    assert float(tilted.metrics.time_upright_s) == pytest.approx(99 * DT)
    assert float(tilted.metrics.tilt_max_deg) == 45.0


def test_standing_still_stalls_after_the_stall_time():
    tally = episode.start(np, np.asarray([0.0, 0.0, 0.5]), np.float64)
    for k in range(1, 1000):
        tally = episode.account(np, tally, reading(np, k * DT, 0.0), SIM)
        if not tally.alive:
            break
    assert bool(tally.metrics.stalled) and not bool(tally.metrics.fell)
    assert float(tally.metrics.time_alive_s) == pytest.approx(SIM.stall_time_s)


@pytest.mark.parametrize("overrides", [{}, {150: {"lowest": -0.01}}, {150: {"qvel": np.inf}},
                                       {100: {"tilt": 45.0}}],
                         ids=["walk", "fall", "diverge", "lean"])
def test_numpy_and_jax_give_the_same_tally(overrides):
    """The rules the C-engine replay runs in NumPy are the MJX rollout's, leaf by leaf."""
    ours = as_numpy(walk(jnp, 160, overrides))
    native = walk(np, 160, overrides)
    for (path, a), b in zip(jax.tree_util.tree_leaves_with_path(ours),
                            jax.tree_util.tree_leaves(native)):
        np.testing.assert_array_equal(a, b, err_msg=jax.tree_util.keystr(path))


def test_the_rules_batch_under_vmap():
    start = episode.start(jnp, jnp.asarray([0.0, 0.0, 0.5]), jnp.float64)
    readings = [reading(jnp, DT, 1e-4), reading(jnp, DT, 1e-4, lowest=-0.01)]
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *map(dataclasses.asdict, readings))
    account = jax.vmap(lambda r: episode.account(jnp, start, episode.StepReading(**r), SIM))
    tally = account(batch)
    np.testing.assert_array_equal(tally.alive, [True, False])
    np.testing.assert_array_equal(tally.metrics.fell, [False, True])
