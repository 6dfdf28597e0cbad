"""What every problem that evolves an MJX robot shares: the episode, its scores, the run folder.

A robot problem decodes a genome into what one episode needs (a model, the controller's
parameters, the starting state), and `RobotProblem` does the rest once: the batched MJX rollout
of a population under its random conditions, the fitness, the recorded episode of one genome
and its replay in the C engine, best/'s files, and the lines the command line prints. A
subclass is a frozen dataclass with `sim`, `objectives` and `robot` fields that calls
`_build_robot()` in `__post_init__` and gives:

    controller                 the `pinojax.control` controller (built in `__post_init__`)
    pd_gains                   dict(kp=..., kd=..., torque_limit=...) of the servos
    population_inputs(population) -> (models, in_axes, params, initial)   before the floor
    genome_inputs(genes) -> (model, params, initial)          one genome, unpushed
    episode_record(metrics, fitness) -> dict   genome.json's `episode` ((K,) its fitness)
    solution_fields(genes) -> dict     what else genome.json says of the genome
    solution_xml(genes) -> str         robot.xml, carrying the run's simulation settings
    native_episode(genes, *, mj_model, until_stopped, ...)  the C engine's episode
    summary, describe, figures, show    (see `pinojax.problems.base.Problem`)
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax.engine import floor, rollout
from pinojax.engine.conditions import Perturbation, randomize
from pinojax.problems import objectives
from pinojax.problems.base import remembers_recent
from pinojax.robots import Layout, Robot
from pinojax.engine.sim_config import SimConfig


#: What a robot's `show` draws of best/ (videos, filmstrips, the joint plot, the C-engine
#: replay), relative to the run folder. Written again, best/ may hold another genome, so the
#: results phase removes these (`RobotProblem.shown`, until `show` draws them again): a folder
#: never shows a robot that best/ does not hold.
VIDEO, GIF = "videos/best.mp4", "videos/best.gif"
FILMSTRIP, KNEE_FILMSTRIP = "figures/filmstrip.png", "figures/knee_filmstrip.png"
STRIDE_FILMSTRIP = "figures/stride.png"
JOINTS = "figures/joints.png"
REPLAY = "replay.json"
TRAJECTORY_ARRAYS = ("time_s", "qpos", "alive")
"""What a robot's trajectory.npz holds at least (`pinojax.io.results.load_trajectory`)."""
"""The C-engine replay's report, beside the genome it replays (best/ or front/knee/)."""
#: A multi-objective run's front members written as best/ is (`pinojax.io.front`): the knee
#: point, the walker of the highest first objective, and the member of the lowest (the trivial
#: end), each with the filmstrip `show` draws of it.
FRONT_ENDS = {"front/knee": KNEE_FILMSTRIP,
              "front/walking_end": "figures/walking_end_filmstrip.png",
              "front/trivial_end": "figures/trivial_end_filmstrip.png"}
SHOWN = (VIDEO, GIF, FILMSTRIP, STRIDE_FILMSTRIP, *FRONT_ENDS.values(), JOINTS,
         f"best/{REPLAY}")


class RobotProblem:
    """The members of `pinojax.problems.base.Problem` that every MJX robot problem shares."""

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
                     model=rollout.configure(mj_model, self.sim))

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

    # -- one genome: its recorded episode and its replays ----------------------------------------

    @functools.cached_property
    def jit_evaluate(self):
        """`evaluate` jitted once per problem (one compile per batch size)."""
        return jax.jit(self.evaluate)

    @functools.cached_property
    def jit_trajectory(self):
        """`trajectory` jitted once per problem (full episode), recent calls remembered."""
        return remembers_recent(jax.jit(self.trajectory))

    def warm_up(self, genes) -> None:
        """Compile the recorded episode (`jit_trajectory`) by simulating `genes` (G,) once."""
        jax.block_until_ready(self.jit_trajectory.__wrapped__(jnp.asarray(genes)))

    def trajectory(self, genes: jax.Array, steps: int | None = None):
        """Recorded episode of one genome (G,), unpushed: (record dict of (T, ...), metrics)."""
        model, params, initial = self.genome_inputs(genes.astype(self.dtype))
        return rollout.trajectory(self.episode, model, params, initial, steps=steps)

    @property
    def replays(self) -> tuple[str, ...]:
        """The replays best/ is chosen by (`replay_fitness`): "alone", the MJX episode that
        best/ records, and "native", the C engine's replay of best/robot.xml that `show` runs,
        when the first objective is one the C engine's metrics can score."""
        return (("alone", "native") if self.objectives[0] in self.native_objectives
                else ("alone",))

    def native_model(self, genes) -> mujoco.MjModel:
        """The C engine's model of one genome (G,): its robot.xml, compiled."""
        return mujoco.MjModel.from_xml_string(self.solution_xml(genes))

    def replay_fitness(self, genes, name: str = "alone") -> np.ndarray:
        """Fitness (K,) of one genome (G,) replayed unpushed: "alone", the MJX episode that
        `write_solution` records; "native", the C engine's episode (float64) of the robot.xml
        it writes, ended when the robot stops, NaN for objectives it cannot score."""
        if name == "alone":
            _, metrics = self.jit_trajectory(jnp.asarray(genes))
            return np.asarray(objectives.evaluate(self.objectives, metrics, self.sim), float)
        if name != "native":
            raise ValueError(f"unknown replay {name!r}; choose from alone, native")
        _, tally = self.native_episode(genes, mj_model=self.native_model(genes),
                                       until_stopped=True)
        with jax.enable_x64(True):  # score the float64 episode in float64
            values = objectives.evaluate(self.objectives, tally.metrics, self.sim)
        scored = [n in self.native_objectives for n in self.objectives]
        return np.where(scored, np.asarray(values, float), np.nan)

    # -- the run folder --------------------------------------------------------------------------

    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """genome.json, robot.xml and trajectory.npz of one genome in `folder`.

        genome.json's `fitness` and `objectives` are the scores of the episode recorded in
        trajectory.npz (unpushed), the one `show` replays; `evolution_fitness` is `fitness`
        (K,) as given: the score in the evaluation that made the genome the best (under that
        generation's conditions, and rounded in its batch); `episode` is `episode_record`'s.
        """
        genes = np.asarray(genes)
        record, metrics = self.jit_trajectory(jnp.asarray(genes))
        record = {k: np.asarray(v) for k, v in record.items()}
        episode_fitness = np.asarray(objectives.evaluate(self.objectives, metrics, self.sim))
        episode = self.episode_record(metrics, episode_fitness)
        best = {
            "fitness": float(episode_fitness[0]),
            "objective": self.objectives[0],
            "objectives": dict(zip(self.objectives, episode_fitness.tolist())),
            "evolution_fitness": dict(zip(self.objectives,
                                          np.asarray(fitness, float).tolist())),
            "seed": seed,
            "genes": genes.tolist(),
            "decoded": self.genome.to_dict(genes),
            **self.solution_fields(genes),
            "episode": episode,
        }
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        (folder / "robot.xml").write_text(self.solution_xml(genes))
        np.savez_compressed(folder / "trajectory.npz", **record)
        return best

    def front_summary(self, rows: list[dict]) -> str:
        """What the command line and the front's figure add to their line on a multi-objective
        run's final front (pareto.csv's `rows`, as read or as written): how many walk."""
        if not rows or "walks" not in rows[0]:
            return ""
        return f", {sum(str(row['walks']) == 'True' for row in rows)} of them walk"

    front_kept = "walks"
    """pareto.csv's boolean column whose members `write_front` also writes to front/."""
    front_kept_end = "walking_end"
    """The folder in front/ where `write_front` writes the first member kept (of the highest
    first objective)."""
    front_label = "gait"
    """pareto.csv's column that labels the points of the front's figure."""


def _episodes_per_genome(conditions) -> int:
    """K of conditions (P, K) drawn for K episodes a genome; 1 for conditions (P,) or None."""
    if conditions is None:
        return 1
    time_s = (conditions.push if isinstance(conditions, Perturbation) else conditions).time_s
    return time_s.shape[1] if time_s.ndim == 2 else 1
