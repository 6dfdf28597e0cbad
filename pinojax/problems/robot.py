"""What every problem that evolves an MJX robot shares: the episode, its scores, the run folder.

A robot problem decodes a genome into what one episode needs (the controller's parameters, the
starting state and, where the body evolves, its lengths), and `RobotProblem` does the rest once:
the batched MJX rollout of a population under its random conditions, the fitness, the history's
episode and gait columns, the recorded episode of one genome and its replay in the C engine,
best/'s files (genome.json, robot.xml, trajectory.npz), pareto.csv's columns, the lines the
command line prints and the show (video, filmstrip, replay.json; `RobotSolution`). A subclass
is a frozen dataclass with `sim`, `objectives` and `robot` fields that calls `_build_robot()`
in `__post_init__` and gives:

    name, genome               its registered name and `GenomeLayout`
    controller                 the `pinojax.control` controller (built in `__post_init__`)
    pd_gains                   dict(kp=..., kd=..., torque_limit=...) of the servos
    controller_inputs(genes) -> (params, InitialState)   one genome's controller and start
    lengths(genes) -> (L,)     the body's lengths [m] (`Robot.length_names`) where it evolves

and overrides what it has more to say of: `task_summary` (its own history columns),
`episode_record`, `solution_fields`, `replay_keys`, `summary_lines`, `figures`, `show`, or
`population_inputs` / `genome_inputs` where it decodes a population faster than genome by genome.
"""

from __future__ import annotations

import abc

import dataclasses
import functools

import jax
import jax.numpy as jnp

from pinojax.engine import floor, gait, morphology, rollout
from pinojax.engine.conditions import Perturbation, randomize
from pinojax.ga import sanitize_fitness
from pinojax.problems import objectives
from pinojax.problems.base import Problem
from pinojax.problems.robot_show import (FILMSTRIP, FRONT_ENDS, GIF, JOINTS,  # noqa: F401
                                         KNEE_FILMSTRIP, REPLAY, SHOWN, STRIDE_FILMSTRIP,
                                         TRAJECTORY_ARRAYS, VIDEO)
from pinojax.problems.robot_solution import RobotSolution
from pinojax.robots import Layout, Robot
from pinojax.engine.sim_config import SimConfig


class RobotProblem(RobotSolution, Problem):
    """The members of `pinojax.problems.base.Problem` that every MJX robot problem shares (those
    of one genome on the host: `RobotSolution`)."""

    sim: SimConfig
    objectives: tuple[str, ...]
    robot: Robot

    native_objectives: tuple[str, ...] = tuple(objectives.REGISTRY)
    """The objectives the C engine's replay can score (`pinojax.engine.replay.native_episode`)."""
    shown: tuple[str, ...] = SHOWN
    """What `show` draws of best/, removed when the results are written again."""
    push_test_episode_s: float = 15.0
    """The episode of the graded push test (`pinojax.problems.push_test`) [s]."""
    varies_friction: bool = True
    """Whether the conditions of an evaluation may scale the floor's friction
    (`SimConfig.friction_scale_min` / `_max`); without it they are the pushes alone."""

    def _derive(self, **values) -> None:
        """Set attributes derived from the fields (the dataclass is frozen)."""
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def _build_robot(self) -> None:
        """Check the objective names; compile the robot into `mj_model`, its `layout` and the
        MJX `model` configured for `sim`."""
        if self.sim is None:
            raise ValueError(f"the problem {self.name} simulates a robot: its config needs "
                             "simulation settings (sim), not None")
        varied = (self.sim.friction_scale_min, self.sim.friction_scale_max) != (1.0, 1.0)
        if varied and not self.varies_friction:
            raise ValueError(f"the {self.name} problem does not vary the floor friction: leave "
                             "--friction-scale-min and --friction-scale-max at 1")
        self._derive(objectives=objectives.check_names(self.objectives))
        mj_model = self.robot.compile(rough_floor_m=self.sim.rough_max_m)
        self._derive(mj_model=mj_model, layout=Layout.from_model(self.robot, mj_model),
                     model=rollout.configure(mj_model, self.sim),
                     index=self.robot.morphology_index(mj_model))

    @property
    def dtype(self):
        """The simulation's float type (the MJX model's)."""
        return self.model.opt.timestep.dtype

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def sample_conditions(self, key: jax.Array, count: int):
        """Random conditions of `count` genomes' evaluation: pushes as `SimConfig.push_max_m_s`
        says and, where the problem `varies_friction`, floor frictions scaled uniformly between
        `friction_scale_min` and `_max`, slopes (`slope_max_deg`) and link masses
        (`mass_scale_max`) and rough floors (`rough_max_m`) where set (a `Perturbation`);
        None when nothing varies. A
        leading (count,) axis, one draw a genome; with `SimConfig.episodes_per_genome` K > 1,
        (count, K): the same K draws for every genome. With `SimConfig.conditions_seed` >= 0
        the draws come from that seed, whatever `key` is: one fixed set for every generation."""
        if self.sim.conditions_seed >= 0:
            key = jax.random.key(self.sim.conditions_seed)
        episodes = self.sim.episodes_per_genome
        if episodes == 1:
            return self._draw_conditions(key, count)
        drawn = self._draw_conditions(key, episodes)
        return None if drawn is None else jax.tree_util.tree_map(
            lambda x: jnp.broadcast_to(x[None], (count, *x.shape)), drawn)

    def _draw_conditions(self, key: jax.Array, count: int):
        """`count` independent draws of the conditions (leading (count,) axis), or None."""
        sim, dtype = self.sim, self.dtype
        pushed, sloped = sim.push_max_m_s > 0, sim.slope_max_deg > 0
        floor_or_body = sloped or sim.mass_scale_max > 0 or sim.rough_max_m > 0
        if self.varies_friction:
            low, high = sim.friction_scale_min, sim.friction_scale_max
            if not pushed and low == high == 1.0 and not floor_or_body:
                return None
            key_push, key_friction = jax.random.split(key)
            friction = jax.random.uniform(key_friction, (count,), dtype, low, high)
        else:
            if not floor_or_body:
                return rollout.random_pushes(key, count, sim, dtype) if pushed else None
            key_push, friction = key, jnp.ones((count,), dtype)
        push = (rollout.random_pushes(key_push, count, sim, dtype) if pushed
                else jax.vmap(lambda _: rollout.no_push(dtype))(jnp.arange(count)))
        slope = None
        if sloped:  # its own stream: the other draws are those of a flat floor
            most = jnp.deg2rad(jnp.asarray(sim.slope_max_deg, dtype))
            slope = jax.random.uniform(jax.random.fold_in(key, 2), (count,), dtype, -most, most)
        mass = None
        if sim.mass_scale_max > 0:  # one factor a body (the world's stays 1), its own stream
            low, high = 1.0 - sim.mass_scale_max, 1.0 + sim.mass_scale_max
            mass = jax.random.uniform(jax.random.fold_in(key, 3), (count, self.model.nbody),
                                      dtype, low, high).at[:, 0].set(1.0)
        elevation = None
        if sim.rough_max_m > 0:  # a roughness an episode, then its bumps: their own streams
            grid = self.layout.floor
            roughness = jax.random.uniform(jax.random.fold_in(key, 4), (count,), dtype, 0.0,
                                           sim.rough_max_m)
            heights = jax.random.uniform(jax.random.fold_in(key, 5), (count, grid.size), dtype)
            elevation = floor.bumps(jnp, heights, roughness, grid).astype(dtype)
        return Perturbation(push=push, friction_scale=friction, slope_rad=slope,
                            mass_scale=mass, floor_elevation=elevation)

    def evaluate(self, population: jax.Array, conditions=None) -> rollout.EpisodeMetrics:
        """Episode metrics of a population (P, G): one batched MJX rollout, each robot under
        its conditions (P,) if given (`sample_conditions`): metrics (P, ...); under conditions
        (P, K), K episodes a genome in the same batch: metrics (P, K, ...).

        A genome with a gene outside [0, 1] (or not finite), which the GA never makes but a
        caller may, decodes to something outside the layout's ranges (a negative link length,
        say): it is flagged `diverged`, so it scores -inf whatever its episode did.
        """
        size = population.shape[0]
        episodes = _episodes_per_genome(conditions)
        if episodes > 1:  # genome-major: the K episodes of a genome side by side
            population = jnp.repeat(population, episodes, axis=0)
            conditions = jax.tree_util.tree_map(
                lambda x: x.reshape(size * episodes, *x.shape[2:]), conditions)
        outside = ~jnp.all((population >= 0) & (population <= 1), axis=-1)  # NaN: False
        models, in_axes, params, initial = self.population_inputs(population.astype(self.dtype))
        push = conditions
        if isinstance(conditions, Perturbation):  # the floor and body of each robot's episode
            push = conditions.push
            models, in_axes = randomize(models, in_axes, conditions,
                                        friction=self.varies_friction, grid=self.layout.floor)
        metrics = rollout.simulate_population(self.episode, models, in_axes, params, initial,
                                              push)
        metrics = dataclasses.replace(metrics, diverged=metrics.diverged | outside)
        if episodes > 1:
            metrics = jax.tree_util.tree_map(
                lambda x: x.reshape(size, episodes, *x.shape[1:]), metrics)
        return metrics

    @abc.abstractmethod
    def controller_inputs(self, genes: jax.Array):
        """One genome's (G,) controller parameters and starting state (`rollout.InitialState`)."""

    def population_inputs(self, population: jax.Array):
        """The episodes of a population (P, G): (models, in_axes, controller parameters,
        starting states), one body per genome where the body evolves (the robot's morphology
        edit of the nominal model, `lengths`), else the one model; `evaluate` adds the
        conditions."""
        params, initial = jax.vmap(self.controller_inputs)(population)
        if not self.evolves_body:
            return self.model, None, params, initial
        edit = functools.partial(self.robot.edit_fields, self.model, self.index)
        models, in_axes = morphology.build_models(self.model, edit,
                                                  jax.vmap(self.lengths)(population))
        return models, in_axes, params, initial

    def genome_inputs(self, genes: jax.Array):
        """One genome's (G,) model (its body), controller parameters and starting state."""
        params, initial = self.controller_inputs(genes)
        if not self.evolves_body:
            return self.model, params, initial
        fields = self.robot.edit_fields(self.model, self.index, self.lengths(genes))
        return morphology.edit_model(self.model, fields), params, initial

    distance_metric = "distance_m"
    """The `EpisodeMetrics` distance of a walker that the history reports
    (gait/walker_distance_best_m): distance_m, or forward_m."""

    def summary(self, fitness, metrics: rollout.EpisodeMetrics, population) -> dict:
        """The episode and gait columns of one generation (of its best genome by the first
        objective, and of the whole population; of each genome's first episode where it has
        several, `SimConfig.episodes_per_genome`) and the task's own (`task_summary`)."""
        metrics = self.first_episodes(metrics)  # of several a genome: the first
        best = jnp.argmax(sanitize_fitness(fitness[:, 0]))
        walking = gait.walks(metrics, self.sim)
        distance = getattr(metrics, self.distance_metric)
        return {
            "episode/time_alive_best_s": metrics.time_alive_s[best],
            "episode/time_alive_mean_s": jnp.mean(metrics.time_alive_s),
            "episode/fell": jnp.sum(metrics.fell),
            "episode/stalled": jnp.sum(metrics.stalled),
            "episode/diverged": jnp.sum(metrics.diverged),
            "episode/steps_best": metrics.steps[best],
            "gait/walkers": jnp.sum(walking),
            "gait/best_walks": walking[best],
            "gait/walker_distance_best_m": jnp.max(jnp.where(walking, distance, 0.0)),
            **self.task_summary(metrics, best, population),
        }

    def task_summary(self, metrics: rollout.EpisodeMetrics, best, population) -> dict:
        """The task's own history columns of a generation, of the first episodes' `metrics`
        (P, ...), the index `best` of its best genome and the `population` (P, G); none by
        default."""
        return {}

    @staticmethod
    def first_episodes(metrics: rollout.EpisodeMetrics) -> rollout.EpisodeMetrics:
        """Metrics (P, ...) of each genome's first episode, of metrics (P, ...) or (P, K, ...)."""
        if metrics.time_alive_s.ndim == 1:
            return metrics
        return jax.tree_util.tree_map(lambda x: x[:, 0], metrics)

    def fitness(self, metrics: rollout.EpisodeMetrics) -> jax.Array:
        """(P, n) scores under the n `self.objectives`; a diverged episode gets -inf. Of metrics
        (P, K, ...), the mean over each genome's K episodes (-inf if any diverged)."""
        values = objectives.evaluate(self.objectives, metrics, self.sim)
        return values if metrics.time_alive_s.ndim == 1 else jnp.mean(values, axis=1)

    def memory_bytes(self, count: int) -> int:
        """About twice the simulation state and the model of each robot: XLA's buffers for the
        biped's generation step measured 39 KB per genome on the CPU (population 16 -> 64)
        against 24 KB of state and model (`rollout.robot_bytes`), float32; times the
        episodes a genome."""
        robots = count * self.sim.episodes_per_genome
        return int(2 * robots * rollout.robot_bytes(self.model))

    @property
    def hypervolume_reference(self) -> tuple[float, ...]:
        """The origin: the robots' objectives are all >= 0 for a robot worth counting."""
        return (0.0,) * len(self.objectives)

    def fingerprint(self) -> dict:
        return {"genome": self.genome.fingerprint(), **self.robot.fingerprint(),
                "sim": self.sim.fingerprint(), **self.controller_fingerprint()}

    def controller_fingerprint(self) -> dict:
        """Settings of the controller beyond the genome that a checkpoint must share."""
        return {}

    def program_settings(self) -> dict:
        """What shapes the traced generation step beyond the fingerprint (`program_cache`)."""
        return {"sim": dataclasses.asdict(self.sim)}

    @functools.cached_property
    def episode(self) -> rollout.Episode:
        """The static description of this problem's episodes (`rollout.Episode`)."""
        return rollout.Episode(self.layout, self.sim, self.controller, **self.pd_gains)


def _episodes_per_genome(conditions) -> int:
    """K of conditions (P, K) drawn for K episodes a genome; 1 for conditions (P,) or None."""
    if conditions is None:
        return 1
    time_s = (conditions.push if isinstance(conditions, Perturbation) else conditions).time_s
    return time_s.shape[1] if time_s.ndim == 2 else 1
