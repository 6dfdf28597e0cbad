"""Every setting of a run, declared once: frozen dataclasses with units and help in docstrings.

`SimConfig` (how an episode is simulated), `GAConfig` (the genetic algorithm) and `RunConfig`
(a whole run: problem, objectives, seeds, checkpoints) are what config.json holds, what the
command lines are generated from (`pinojax.cli`, by tyro, which reads the field docstrings) and,
for `SimConfig`, what an exported robot.xml records. A new setting is one field here.

`GAConfig` is also the GA's parameter object: it is a pytree whose rates are traced data (so a
batch of configs vmaps as a sweep) and whose sizes and scheme names are static.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Annotated

import jax
import tyro

def check_ranges(config, ranges: dict) -> None:
    """Raise a one-line ValueError unless every field named in `ranges` {name: (low, high)} is
    a finite number within its closed range. Traced values (a vmapped sweep) are skipped."""
    for name, (low, high) in ranges.items():
        value = getattr(config, name)
        if isinstance(value, (str, bool)) or value is None:
            raise ValueError(f"{name} must be a number in [{low}, {high}], got {value!r}")
        if not isinstance(value, (int, float)):
            continue
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f"{name} must be a number in [{low}, {high}], got {value}")


#: Longest episode, in control steps, that the int32 step counters can count.
MAX_CONTROL_STEPS = 2**31 - 1


def _aliases(*names):
    """A field's extra command-line spellings, besides the one generated from its name."""
    return tyro.conf.arg(aliases=names)

#: Integrator names here -> their spelling in MJCF (`<option integrator=...>`).
MJCF_INTEGRATORS = {"euler": "Euler", "rk4": "RK4", "implicitfast": "implicitfast"}
INTEGRATORS = tuple(MJCF_INTEGRATORS)
#: The evolution algorithms (`pinojax.ga.algorithms`): the GA and the multi-objective schemes,
#: then the evolution strategies (`pinojax.ga.strategies`; `es` is OpenAI-ES).
ALGORITHMS = ("ga", "vega", "nsga2", "es", "openai_es", "pgpe", "snes", "cma_es")
#: The evolution strategies among them, and those that draw antithetic pairs (even P).
STRATEGIES = ALGORITHMS[3:]
ANTITHETIC_STRATEGIES = ("es", "openai_es", "pgpe")


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """How one episode is simulated."""

    timestep_s: float = 0.001
    """Physics timestep [s]."""
    integrator: str = "euler"
    """MuJoCo integrator: euler, rk4 or implicitfast (MJX has no 'implicit')."""
    episode_s: float = 5.0
    """Longest episode [s]; a robot that falls or stalls stops earlier."""
    control_every: int = 1
    """Physics steps per controller update (1: control at the physics rate)."""
    chunk_s: float = 0.05
    """Simulated time between checks whether every robot of the batch has stopped [s]."""
    solver_iterations: int = 1
    """Constraint-solver (Newton) iterations per step. One is the measured choice: evolved
    robots walk as far (within 5%, median) as in a converged reference, at a third of the cost
    of four (experiments/PERF.md)."""
    line_search_iterations: Annotated[int, _aliases("--ls-iterations")] = 4
    """Line-search iterations per solver iteration."""
    stall_time_s: float = 0.5
    """A robot whose centre of mass stays within `stall_distance_m` this long has stalled."""
    stall_distance_m: float = 0.01
    """... the stall clock restarts whenever the centre of mass has moved this far [m]."""
    fall_clearance_m: float = 0.001
    """A part other than the feet closer than this to the floor counts as touching it."""
    initial_penetration_m: float = 0.0003
    """The lowest foot sphere starts this far into the floor: about the resting penetration of
    the standing robot, so it neither drops nor jolts, and no contact starts at distance 0,
    where round-off would decide whether it is active."""
    max_speed: float = 1000.0
    """Any joint or root velocity above this (rad/s or m/s), or a NaN, marks a diverged robot."""
    upright_tilt_deg: float = 30.0
    """The robot is upright while its upper body is within this angle of vertical [deg] (and
    its centre of mass high enough, below); the `walk` objective stops counting after that."""
    upright_height_fraction: float = 0.75
    """... and while its centre of mass is at least this fraction of its starting height."""
    step_clearance_m: float = 0.005
    """A foot must rise this far off the floor between two touchdowns for a step to count [m]."""
    touchdown_height_m: float = 0.001
    """A foot whose lowest point is this close to the floor has touched down [m]."""
    walk_min_steps: int = 4
    """Alternating steps an episode needs to count as a walk (with the other conditions of
    `pinojax.gait`)."""
    walk_min_speed_m_s: float = 0.02
    """Mean forward speed of the centre of mass an episode needs to count as a walk [m/s]."""
    push_max_m_s: float = 0.04
    """During evolution every robot is pushed once per episode: its root's horizontal velocity
    changes by up to this much [m/s], in a random direction (uniform over the disc), at a
    random time between the two fractions of the episode below. 0: no pushes. Recorded and
    replayed episodes are not pushed."""
    push_earliest_fraction: float = 0.3
    """Earliest time of the push, as a fraction of the episode."""
    push_latest_fraction: float = 0.8
    """Latest time of the push, as a fraction of the episode."""
    friction_scale_min: float = 1.0
    """During evolution every robot's floor friction is scaled by a uniform random factor
    between this and `friction_scale_max` (1, 1: the robot's own friction). Experiment A
    varies it; the co-evolution problem does not (it refuses another range)."""
    friction_scale_max: float = 1.0
    """The largest factor on the floor friction during evolution (see friction_scale_min)."""
    slope_max_deg: float = 0.0
    """During evolution every episode is on a floor that descends along +x (the walking
    direction) by a uniform random angle between -this and this [deg] (negative: uphill),
    simulated as gravity tilted by that angle about the lateral axis, which on a rigid plane
    is the same physics (distances are then measured along the floor). 0: flat."""
    conditions_seed: int = -1
    """>= 0: every generation is evaluated under one fixed set of conditions (the pushes,
    frictions and slopes above, `episodes_per_genome` of them), drawn from this seed: the same
    for every genome, every generation and after a resume (a robustness set). -1: a new draw
    of the conditions each generation."""
    episodes_per_genome: int = 1
    """During evolution each genome is simulated this many times a generation, under as many
    draws of the conditions above (a push, a floor friction), the same draws for every genome
    of the generation (common random numbers), and scored by its mean fitness over them.
    1: one episode, under a draw of its own. The history's episode columns describe the first
    episode of the set."""
    walk_pace_m_s: float = 0.1
    """The walk objective credits forward distance up to this mean speed over the episode
    [m/s]: a faster gait scores no more, so lasting the episode is what pays. pino_walk
    credits a second of walking for each pace x 1 s walked forward while upright."""
    walk_step_credit_s: float = 1.0
    """pino_walk: each alternating step credits at most this much time walked [s] (a robot
    that moves forward without lifting its feet is not walking)."""
    compaction: int = 0
    """Stages of batch compaction in a population's rollout: once at most a quarter of the
    batch is still running, those robots go on alone in a batch of a quarter the size (then a
    sixteenth, ...; this many stages), so a generation costs about what its robots live rather
    than the longest life times the population. 0: the whole batch runs to the end. Each
    stage is one more rollout in the compiled program. How a run computes, not what: a
    resumed run may change it (float32 results move as in any other batch)."""

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; choose one of "
                             f"{', '.join(INTEGRATORS)}")
        check_ranges(self, SIM_RANGES)
        if self.friction_scale_min > self.friction_scale_max:
            raise ValueError(f"friction_scale_min ({self.friction_scale_min}) is above "
                             f"friction_scale_max ({self.friction_scale_max})")
        if self.push_earliest_fraction > self.push_latest_fraction:
            raise ValueError(f"push_earliest_fraction ({self.push_earliest_fraction}) is after "
                             f"push_latest_fraction ({self.push_latest_fraction})")
        if self.control_steps > MAX_CONTROL_STEPS:
            raise ValueError(f"an episode of {self.episode_s} s at {self.control_dt_s} s per "
                             f"control step has {self.control_steps} steps, more than "
                             f"{MAX_CONTROL_STEPS}")

    def fingerprint(self) -> dict:
        """The settings a checkpoint must share to be resumed: all but `compaction`, which
        changes how the rollout is batched, not the episode, and those of `ADDED_LATER` at
        their default (so folders saved before they existed still resume)."""
        out = dataclasses.asdict(self)
        del out["compaction"]
        for name in ADDED_LATER:
            if out[name] == _SIM_DEFAULTS[name]:
                del out[name]
        return out

    def compaction_sizes(self, population_size: int) -> tuple[int, ...]:
        """The batch sizes of the compaction stages after the first (the full batch):
        P/4, P/16, ... rounded up, `compaction` of them, distinct and smaller than P."""
        sizes = []
        for stage in range(1, self.compaction + 1):
            size = -(-population_size // 4**stage)
            if size < (sizes[-1] if sizes else population_size):
                sizes.append(size)
        return tuple(sizes)

    @property
    def control_dt_s(self) -> float:
        return self.timestep_s * self.control_every

    @property
    def control_steps_per_chunk(self) -> int:
        return max(1, round(self.chunk_s / self.control_dt_s))

    @property
    def num_chunks(self) -> int:
        """Chunks per episode (the episode is rounded up to whole chunks)."""
        steps = max(1, round(self.episode_s / self.control_dt_s))
        return -(-steps // self.control_steps_per_chunk)

    @property
    def control_steps(self) -> int:
        return self.num_chunks * self.control_steps_per_chunk


#: SimConfig fields added after run folders had been saved without them.
ADDED_LATER = ("walk_step_credit_s", "friction_scale_min", "friction_scale_max",
                "episodes_per_genome", "slope_max_deg", "conditions_seed")
_SIM_DEFAULTS = {f.name: f.default for f in dataclasses.fields(SimConfig)}

SIM_RANGES = {
    "timestep_s": (1e-6, 0.1), "episode_s": (1e-3, 3600.0), "control_every": (1, 1000),
    "chunk_s": (1e-6, 3600.0), "solver_iterations": (1, 1000), "compaction": (0, 8),
    "line_search_iterations": (1, 1000), "stall_time_s": (1e-3, 1e12),
    "stall_distance_m": (0.0, 100.0), "fall_clearance_m": (-1e12, 1.0),
    "initial_penetration_m": (-0.1, 0.1), "max_speed": (1e-3, 1e12),
    "upright_tilt_deg": (0.0, 180.0), "upright_height_fraction": (0.0, 1.0),
    "step_clearance_m": (0.0, 1.0), "touchdown_height_m": (0.0, 1.0),
    "walk_min_steps": (0, 10**6), "walk_min_speed_m_s": (-10.0, 10.0),
    "push_max_m_s": (0.0, 10.0), "push_earliest_fraction": (0.0, 1.0),
    "push_latest_fraction": (0.0, 1.0), "walk_pace_m_s": (1e-6, 100.0),
    "walk_step_credit_s": (0.0, 3600.0), "friction_scale_min": (0.01, 100.0),
    "friction_scale_max": (0.01, 100.0), "episodes_per_genome": (1, 10**4),
    "slope_max_deg": (0.0, 45.0), "conditions_seed": (-1, 2**31 - 1),
}
"""The closed range every numeric SimConfig field must lie in (finite, physically sane, and
countable by the rollout's int32 counters)."""

SIM_PRESETS = {
    # The paper's setting: RK4 at 0.2 ms for 5 s.
    "paper": SimConfig(timestep_s=0.0002, integrator="rk4", episode_s=5.0, control_every=5),
    "default": SimConfig(),
    # Short episodes at a coarse step, for tests and looks (too short for walking to count).
    "short": SimConfig(timestep_s=0.002, episode_s=2.0),
}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GAConfig:
    """The genetic algorithm (table 2 of the paper unless noted), and its parameter object.

    The rates are traced data; the sizes and the selection scheme are static (changing them
    recompiles the generation step).
    """

    population_size: Annotated[int, _aliases("--pop")] = dataclasses.field(
        default=100, metadata=dict(static=True))
    """Genomes per generation P."""
    num_elites: Annotated[int, _aliases("--elites")] = dataclasses.field(
        default=2, metadata=dict(static=True))
    """Best genomes copied unchanged into the next generation (the paper's elitism)."""
    selection: str = dataclasses.field(default="roulette", metadata=dict(static=True))
    """How parents are drawn (`pinojax.ga.selection`): roulette (fitness-proportional, the
    paper's) or tournament."""
    tournament_size: int = dataclasses.field(default=2, metadata=dict(static=True))
    """Genomes per tournament (tournament selection only)."""
    algorithm: str = dataclasses.field(default="ga", metadata=dict(static=True))
    """How a scored generation becomes the next (`pinojax.ga.algorithms`): ga (the paper's
    single-objective GA, section 4.2), vega (VEGA with Pareto preservation, the paper's
    multi-objective method, section 6), nsga2 (NSGA-II), or an evolution strategy on the first
    objective (`pinojax.ga.strategies`, needs evosax): es or openai_es (OpenAI-ES), pgpe,
    snes or cma_es."""
    archive_size: int = dataclasses.field(default=0, metadata=dict(static=True))
    """vega: most non-dominated genomes kept and copied into the next population, the ones of
    largest crowding distance when the front is larger; 0: three quarters of the population."""
    reevaluate_elites: bool = dataclasses.field(default=False, metadata=dict(static=True))
    """Score elites (and archive members) anew each generation instead of keeping the fitness
    they were chosen with (in float32 it moves with the batch, and with the pushes)."""
    migrate_every: int = dataclasses.field(default=0, metadata=dict(static=True))
    """Islands (with --seeds K >= 2, the ga algorithm): after every this many generations the
    best genome of each seed's population, with its fitness, replaces the worst newborn (a row
    past the elites) of the next seed's, before breeding (seed i to i + 1, the last to the
    first; the command line refuses it for one population, its own neighbour). 0: the seeds
    evolve independently."""
    es_sigma: float = dataclasses.field(default=0.1, metadata=dict(static=True))
    """Evolution strategies: the standard deviation of the samples around the mean, in gene
    units (genes span [0, 1]); fixed for OpenAI-ES, the initial one for the others."""
    es_learning_rate: float = dataclasses.field(default=0.02, metadata=dict(static=True))
    """OpenAI-ES and PGPE: the learning rate of the Adam optimizer (optax) that moves the mean,
    in gene units per generation (SNES and CMA-ES use their methods' own rates)."""
    crossover_rate: float = 0.8
    """Probability that a child is a BLX-alpha cross of two parents (else a parent's copy)."""
    mutation_rate: float = 0.05
    """Per-gene probability of a Gaussian mutation."""
    mutation_scale: float = 0.1
    """Standard deviation of a mutation, in gene units (eq. 9: N(0,1)/10)."""
    blx_alpha: float = 0.05
    """BLX-alpha extension of the parents' interval beyond each parent (eq. 7-8)."""

    def __post_init__(self):
        check_ranges(self, {
            "population_size": (2, 10**8), "num_elites": (0, self.population_size - 1),
            "tournament_size": (1, 10**6), "crossover_rate": (0.0, 1.0),
            "mutation_rate": (0.0, 1.0), "mutation_scale": (0.0, 10.0), "blx_alpha": (0.0, 10.0),
            "archive_size": (0, self.population_size - 1), "migrate_every": (0, 10**9),
            "es_sigma": (1e-6, 10.0), "es_learning_rate": (0.0, 10.0),
        })
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {self.algorithm!r}; choose one of "
                             f"{', '.join(ALGORITHMS)}")
        if self.migrate_every and self.algorithm != "ga":
            raise ValueError(f"islands (--migrate-every) need --algorithm ga, not "
                             f"{self.algorithm}: a migrant is the best genome by one objective")
        if self.algorithm in ANTITHETIC_STRATEGIES and self.population_size % 2:
            raise ValueError(f"--algorithm {self.algorithm} draws antithetic pairs: the "
                             f"population must be even, got {self.population_size}")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run; saved as config.json in the run folder."""

    problem: str = "coevolution"
    """What is evolved (`pinojax.problems`): coevolution (the paper's biped, body and
    controller together), or module:function of a problem factory of your own."""
    objectives: Annotated[tuple[str, ...], _aliases("--objective")] = ("walk",)
    """Fitness, one or more of the problem's objectives, the first one ranks the best genome.
    Co-evolution: walk (eq. 10 while upright, the default), distance or movability (eq. 10/11),
    forward, efficiency (eq. 12), stability (eq. 13) or pino (eq. 2). Several: "a,b" or
    "a b" (for --algorithm vega or nsga2)."""
    generations: int = 300
    """Generations to run (with --resume: the total to reach)."""
    ga: GAConfig = GAConfig()
    sim: SimConfig = SimConfig()
    seed: int = 0
    """Random seed of the run (of its first seed, with --seeds)."""
    seeds: int = 1
    """Independent evolutions run together (vmapped), seeds seed .. seed+seeds-1."""
    checkpoint_every: int = 10
    """Generations between checkpoints (one is also written at the end and on Ctrl-C)."""
    devices: int = 1
    """Shard the population over this many JAX devices (the results do not depend on it)."""
    preset: tyro.conf.Suppress[str] = "default"
    """The named config this one started from (`PRESETS`); set by --preset."""
    initial_population: str | None = None
    """A population.json (as runs write it) whose genomes form the first generation, repeated
    or cut to the population size; None: uniformly random genomes."""
    best_candidates: int = 8
    """Genomes replayed at the end of a run to choose best/: the evolution's best and the next
    best of each seed's best and of the final populations (scored in one more batched
    evaluation). Each is simulated unpushed as best/ records it (alone in MJX) and, for the
    biped, in the C engine; best/ is the one whose worse replay scores highest. In float32 a
    genome's score moves with its batch, so the evolution's best may not walk alone.
    1: best/ is the evolution's best."""

    def __post_init__(self):
        names = (self.objectives,) if isinstance(self.objectives, str) else self.objectives
        # "a,b" and "a b" both name two objectives
        names = tuple(n.strip() for name in names for n in str(name).split(",") if n.strip())
        object.__setattr__(self, "objectives", names)
        if not self.objectives:
            raise ValueError("give at least one objective")
        check_ranges(self, {
            "generations": (1, 10**9), "seeds": (1, 10**5), "checkpoint_every": (1, 10**9),
            "devices": (1, 10**5), "seed": (0, 2**31 - 1 - self.seeds),
            "best_candidates": (1, 10**4),
        })
        if self.devices > 1 and self.ga.population_size % self.devices:
            raise ValueError(f"population size {self.ga.population_size} is not divisible by "
                             f"{self.devices} devices")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "RunConfig":
        d = dict(d)
        ga, sim = dict(d.pop("ga")), d.pop("sim")
        # Folders written before the settings were regrouped: one objective, generations in ga
        if "objective" in d:
            d["objectives"] = (d.pop("objective"),)
        if "generations" in ga:
            d.setdefault("generations", ga.pop("generations"))
        d.pop("robot", None)  # named by folders of the first version: the problem's robot
        known = {f.name for f in dataclasses.fields(SimConfig)}
        sim = SimConfig(**{k: v for k, v in sim.items() if k in known})
        return RunConfig(ga=GAConfig(**ga), sim=sim, **d)

    @staticmethod
    def load(run_dir, *, problem: str | None = None) -> "RunConfig":
        """The RunConfig saved in a run folder's config.json; ValueError (one line) if none.

        A run folder is data: a config.json naming a problem that is not registered (a
        "module:function" plug-in, which making the problem would import and call) is refused
        unless the caller names the same plug-in as `problem` (the command line's `--problem`).
        """
        from pinojax import problems

        path = Path(run_dir) / "config.json"
        if not path.is_file():
            raise ConfigError(f"{run_dir} is not a pinojax run folder (no config.json)")
        try:
            config = RunConfig.from_dict(json.loads(path.read_text())["config"])
        except (ValueError, KeyError, TypeError) as error:
            raise ConfigError(f"{path} is not a readable pinojax config ({error})") from None
        if config.problem not in problems.names() and config.problem != problem:
            raise ConfigError(f"{path} names the plug-in problem {config.problem!r}, code from "
                              "outside pinojax, and a run folder never loads code by itself: "
                              f"give --problem {config.problem} to load it")
        return config

    def fingerprint(self, problem_fingerprint) -> dict:
        """What a checkpoint must share with this config to be resumed by it; the problem's
        own settings (its genome layout, the simulation) come in `problem_fingerprint`."""
        out = {"problem": self.problem, "objectives": list(self.objectives),
                "population_size": self.ga.population_size, "num_elites": self.ga.num_elites,
                "selection": self.ga.selection, "seed": self.seed, "seeds": self.seeds,
                "problem_settings": problem_fingerprint}
        if self.ga.algorithm != "ga":  # (folders of the GA alone predate the choice)
            out["algorithm"] = self.ga.algorithm
            out["archive_size"] = self.ga.archive_size
        if self.ga.migrate_every:
            out["migrate_every"] = self.ga.migrate_every
        if self.ga.algorithm in STRATEGIES:
            out["es_sigma"] = self.ga.es_sigma
            out["es_learning_rate"] = self.ga.es_learning_rate
        return out


class ConfigError(ValueError):
    """A run folder's config.json is missing or unreadable."""


PRESETS = {
    # Table 2 of the paper and its simulation setting (RK4, 0.2 ms, 5 s).
    "paper": RunConfig(sim=SIM_PRESETS["paper"], preset="paper"),
    # Paper GA with the default simulation (Euler, 1 ms, 5 s).
    "default": RunConfig(preset="default"),
    # A few minutes on a 2-core laptop: a small population, the default simulation (a walk
    # needs the whole 5 s episode).
    "quick": RunConfig(ga=GAConfig(population_size=32), generations=15, checkpoint_every=5,
                       preset="quick"),
}
"""Named configs: `--preset NAME` starts from one, flags then change single fields."""
