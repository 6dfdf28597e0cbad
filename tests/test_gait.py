"""The gait measure on constructed foot-height sequences and episode summaries."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.engine import gait
from pinojax.engine.rollout import EpisodeMetrics
from pinojax.engine.sim_config import SimConfig

SIM = SimConfig(episode_s=5.0, control_every=1, timestep_s=0.001)
UP, DOWN, SHUFFLE = 0.02, 0.0, 0.002  # foot heights [m]: lifted, on the floor, barely lifted


def count(heights) -> int:
    """Steps counted over a sequence of (left, right) foot heights [m]."""
    counter = gait.start_counter()
    for pair in heights:
        counter = gait.count_steps(counter, jnp.asarray(pair, jnp.float64), SIM)
    return int(counter.steps)


def alternate(cycles: int):
    """Left up, left down, right up, right down, ... for `cycles` pairs of steps."""
    seq = []
    for _ in range(cycles):
        seq += [(UP, DOWN), (DOWN, DOWN), (DOWN, UP), (DOWN, DOWN)]
    return seq


def test_alternating_touchdowns_count_one_step_each():
    assert count(alternate(3)) == 6


def test_the_same_foot_twice_counts_once():
    assert count([(UP, DOWN), (DOWN, DOWN), (UP, DOWN), (DOWN, DOWN)]) == 1


def test_shuffling_below_the_clearance_counts_nothing():
    seq = [(SHUFFLE, DOWN), (DOWN, DOWN), (DOWN, SHUFFLE), (DOWN, DOWN)] * 3
    assert count(seq) == 0


def test_a_foot_still_in_the_air_has_not_stepped():
    assert count([(UP, DOWN), (DOWN, DOWN), (DOWN, UP)]) == 1


def test_a_foot_must_come_down_to_the_touchdown_height():
    hovering = 0.5 * (SIM.step_clearance_m + SIM.touchdown_height_m)
    assert count([(UP, DOWN), (hovering, DOWN), (hovering, UP), (hovering, hovering)]) == 0


def test_both_feet_landing_together_after_a_hop():
    # Both lifted, both land in the same observation: left first, then right alternates.
    assert count([(UP, UP), (DOWN, DOWN)]) == 2


def test_standing_still_counts_nothing():
    assert count([(DOWN, DOWN)] * 10) == 0


def walker(**changes) -> EpisodeMetrics:
    """A summary of a 5-s walk, 0.3 m forward in 12 steps, upright throughout."""
    zero = np.zeros(())
    base = dict(
        com_start_m=np.array([0.0, 0.0, 0.5]), com_end_m=np.array([0.3, 0.02, 0.49]),
        torque_integral_nms=zero, angular_velocity_integral_rad=zero, foot_lift_max_m=zero,
        power_max_w=zero, energy_j=zero, tilt_max_deg=np.asarray(8.0),
        time_alive_s=np.asarray(5.0), com_upright_m=np.array([0.3, 0.02, 0.49]),
        time_upright_s=np.asarray(5.0), com_height_min_m=np.asarray(0.47),
        steps=np.asarray(12), fell=np.asarray(False), stalled=np.asarray(False),
        diverged=np.asarray(False))
    base.update(changes)
    return EpisodeMetrics(**base)


@pytest.mark.parametrize("changes, walks", [
    ({}, True),
    ({"fell": np.asarray(True), "time_alive_s": np.asarray(3.0)}, False),
    ({"stalled": np.asarray(True), "time_alive_s": np.asarray(2.0)}, False),
    ({"steps": np.asarray(3)}, False),                                 # too few steps
    ({"com_end_m": np.array([0.05, 0.0, 0.49])}, False),               # 0.01 m/s: too slow
    ({"com_end_m": np.array([-0.3, 0.0, 0.49])}, False),               # backwards
    ({"time_upright_s": np.asarray(2.5)}, False),                      # lost its upright posture
])
def test_walks(changes, walks):
    assert bool(gait.walks(walker(**changes), SIM)) is walks


def test_walks_is_elementwise_over_a_population():
    one, other = walker(), walker(steps=np.asarray(0))
    batch = EpisodeMetrics(**{f.name: np.stack([getattr(one, f.name), getattr(other, f.name)])
                              for f in dataclasses.fields(EpisodeMetrics)})
    assert np.asarray(gait.walks(batch, SIM)).tolist() == [True, False]


@pytest.mark.parametrize("tilt, height, upright", [
    (10.0, 0.5, True), (31.0, 0.5, False), (10.0, 0.3, False)])
def test_upright(tilt, height, upright):
    assert bool(gait.is_upright(tilt, height, 0.5, SIM)) is upright


def test_gait_classes_of_walking_falling_standing_and_moving():
    """pareto.csv's gait column: the walker walks; the same episode ending in a fall falls;
    a robot that lasts but moves its centre of mass 3 cm stands still; one that lasts and
    moves 20 cm without steps moves."""
    episodes = [walker(), walker(fell=np.asarray(True), time_alive_s=np.asarray(3.0)),
                walker(com_end_m=np.array([0.03, 0.0, 0.5]), steps=np.asarray(0)),
                walker(com_end_m=np.array([0.2, 0.0, 0.5]), steps=np.asarray(0))]
    batch = EpisodeMetrics(**{f.name: np.stack([getattr(e, f.name) for e in episodes])
                              for f in dataclasses.fields(EpisodeMetrics)})
    assert gait.classify(batch, SIM).tolist() == ["walks", "falls", "stands still", "moves"]


@pytest.mark.parametrize("changes, movability", [
    ({}, 0.3),                                                          # a whole walk: 0.3 m
    ({"com_upright_m": np.array([0.8, 0.0, 0.5])}, 0.8),                # no cap on a fast walk
    ({"time_upright_s": np.asarray(2.5), "fell": np.asarray(True)}, 0.3 / 4),  # half: a quarter
    ({"com_upright_m": np.array([-0.2, 0.0, 0.5])}, -0.2),              # backwards: negative
])
def test_walking_movability(changes, movability):
    """Experiment C's default movability (`walk_distance`): the forward distance until the
    robot was last upright times the squared share of the 5-s episode it was upright."""
    from pinojax.problems import objectives

    assert float(objectives.walk_distance(walker(**changes), SIM)) == pytest.approx(movability)


@pytest.mark.parametrize("changes, score", [
    ({}, 0.3),                                                          # below the pace: walk's
    ({"com_upright_m": np.array([0.8, 0.0, 0.5]),
      "com_end_m": np.array([0.8, 0.0, 0.5])}, 0.5 + 0.5 * 0.3),        # 0.3 m beyond, at half
    ({"com_upright_m": np.array([0.8, 0.0, 0.5]), "com_end_m": np.array([0.8, 0.0, 0.5]),
      "steps": np.asarray(3)}, 0.5),                                    # not a walk: capped
    ({"com_upright_m": np.array([0.8, 0.0, 0.5]), "time_upright_s": np.asarray(2.5),
      "fell": np.asarray(True)}, 0.5 / 4),                              # a fall: walk's
])
def test_walk_on_pays_beyond_the_pace_only_for_a_walk(changes, score):
    """`walk_on`: the `walk` objective (0.5 m of credit at the 0.1 m/s pace in 5 s), plus half
    of each metre beyond the pace while the episode stays a walk."""
    from pinojax.problems import objectives

    m = walker(**changes)
    assert float(objectives.walk_on(m, SIM)) == pytest.approx(score)
    assert float(objectives.walk_on(m, SIM)) >= float(objectives.walk(m, SIM))


def test_a_robot_front_row_scores_its_unpushed_episode(monkeypatch):
    """pareto.csv's robot columns are of one unpushed episode: `unpushed_<objective>` is each
    objective's score of the same episode whose walks and gait columns they sit beside."""
    from pinojax import problems
    from pinojax.engine import rollout
    from pinojax.problems import objectives

    preset = problems.presets("coevolution")["default"]
    problem = problems.make(dataclasses.replace(preset,
                                                objectives=("walk_distance", "efficiency")))
    episodes = [walker(), walker(fell=np.asarray(True), time_alive_s=np.asarray(3.0),
                                 time_upright_s=np.asarray(2.5))]
    batch = EpisodeMetrics(**{f.name: np.stack([getattr(e, f.name) for e in episodes])
                              for f in dataclasses.fields(EpisodeMetrics)})
    monkeypatch.setattr(rollout, "evaluate_padded", lambda evaluate, genes: batch)
    columns = problem.describe(np.full((2, problem.genome.size), 0.5))
    for name in problem.objectives:
        np.testing.assert_allclose(columns[f"unpushed_{name}"],
                                   objectives.REGISTRY[name](batch, problem.sim), rtol=1e-6)
    assert columns["walks"].tolist() == [True, False]
    # upright for half the episode: a quarter of the distance's credit
    assert columns["unpushed_walk_distance"][1] == pytest.approx(
        columns["unpushed_walk_distance"][0] / 4)
