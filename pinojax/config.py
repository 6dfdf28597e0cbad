"""Every setting of a run, declared once: frozen dataclasses with units and help in docstrings.

`GAConfig` (the genetic algorithm) and `RunConfig` (a whole run: problem, objectives, seeds,
checkpoints, and the task's own settings) are what config.json holds and what the command lines
are generated from (`pinojax.cli`, by tyro, which reads the field docstrings). A task's own
settings are its own dataclass, registered with its presets beside its factory
(`pinojax.problems.register`) and held in `RunConfig.sim`; a task that simulates nothing has
none, and its command line no flags of them. A new setting is one field here or there.

`GAConfig` is also the GA's parameter object: it is a pytree whose rates are traced data (so a
batch of configs vmaps as a sweep) and whose sizes and scheme names are static.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Any

import jax
import tyro

from pinojax._fields import aliases, check_ranges

#: The evolution algorithms (`pinojax.ga.algorithms`): the GA and the multi-objective schemes,
#: then the evolution strategies (`pinojax.ga.strategies`; `es` is OpenAI-ES), then MAP-Elites.
ALGORITHMS = ("ga", "vega", "nsga2", "es", "openai_es", "pgpe", "snes", "cma_es", "map_elites")
#: The evolution strategies among them, and those that draw antithetic pairs (even P).
STRATEGIES = ALGORITHMS[3:8]
ANTITHETIC_STRATEGIES = ("es", "openai_es", "pgpe")
VEGA_MATINGS = ("shuffled", "blocks")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GAConfig:
    """The genetic algorithm (table 2 of the paper unless noted), and its parameter object.

    The rates are traced data; the sizes and the selection scheme are static (changing them
    recompiles the generation step).
    """

    population_size: Annotated[int, aliases("--pop")] = dataclasses.field(
        default=100, metadata=dict(static=True))
    """Genomes per generation P."""
    num_elites: Annotated[int, aliases("--elites")] = dataclasses.field(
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
    snes or cma_es; map_elites (MAP-Elites over two descriptors the problem gives,
    `pinojax.ga.map_elites`); or one of your own (`pinojax.ga.algorithms.register`)."""
    archive_size: int = dataclasses.field(default=0, metadata=dict(static=True))
    """vega: most non-dominated genomes kept and copied into the next population, the ones of
    largest crowding distance when the front is larger; 0: three quarters of the population."""
    vega_mating: str = dataclasses.field(default="shuffled", metadata=dict(static=True))
    """vega: how the mating pool (one share per objective, each drawn by roulette on its own
    objective) is paired. shuffled: the shares are shuffled together before pairing (Schaffer
    1985), so every child's parents come from any share in proportion; blocks: each share is
    paired within itself, in order (the reading before this setting existed: with the archive
    in the first rows of the next population, every child that is kept comes from the last
    objective's share)."""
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
    map_shape: tuple[int, int] = dataclasses.field(default=(10, 10), metadata=dict(static=True))
    """map_elites: cells of the grid along the problem's first and second descriptor."""
    crossover_rate: float = 0.8
    """Probability that a child is a BLX-alpha cross of two parents (else a parent's copy)."""
    mutation_rate: float = 0.05
    """Per-gene probability of a Gaussian mutation."""
    mutation_scale: float = 0.1
    """Standard deviation of a mutation, in gene units (eq. 9: N(0,1)/10)."""
    blx_alpha: float = 0.05
    """BLX-alpha extension of the parents' interval beyond each parent (eq. 7-8)."""

    def __post_init__(self):
        shape = tuple(self.map_shape) if isinstance(self.map_shape, (tuple, list)) else ()
        if len(shape) != 2 or not all(isinstance(n, int) and 1 <= n <= 10**4 for n in shape):
            raise ValueError(f"map_shape must be two whole numbers of cells in [1, 10000], got "
                             f"{self.map_shape!r}")
        object.__setattr__(self, "map_shape", shape)  # (config.json holds a list)
        check_ranges(self, {
            "population_size": (2, 10**8), "num_elites": (0, self.population_size - 1),
            "tournament_size": (1, 10**6), "crossover_rate": (0.0, 1.0),
            "mutation_rate": (0.0, 1.0), "mutation_scale": (0.0, 10.0), "blx_alpha": (0.0, 10.0),
            "archive_size": (0, self.population_size - 1), "migrate_every": (0, 10**9),
            "es_sigma": (1e-6, 10.0), "es_learning_rate": (0.0, 10.0),
        })
        if not (isinstance(self.algorithm, str) and self.algorithm.isidentifier()):
            raise ValueError(f"unknown algorithm {self.algorithm!r}; choose one of "
                             f"{', '.join(ALGORITHMS)}")  # (others: pinojax.ga.algorithms)
        if self.vega_mating not in VEGA_MATINGS:
            raise ValueError(f"unknown vega mating {self.vega_mating!r}; choose one of "
                             f"{', '.join(VEGA_MATINGS)}")
        if self.migrate_every and self.algorithm != "ga":
            raise ValueError(f"islands (--migrate-every) need --algorithm ga, not "
                             f"{self.algorithm}: a migrant is the best genome by one objective")
        if self.algorithm in ANTITHETIC_STRATEGIES and self.population_size % 2:
            raise ValueError(f"--algorithm {self.algorithm} draws antithetic pairs: the "
                             f"population must be even, got {self.population_size}")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run; saved as config.json in the run folder."""

    problem: str
    """What is evolved (`pinojax.problems`): a registered task, or module:function of a
    problem factory of your own."""
    objectives: Annotated[tuple[str, ...], aliases("--objective")]
    """Fitness, one or more of the problem's objectives, the first one ranks the best genome
    (the task's presets name its default). Several: "a,b" or "a b" (for --algorithm vega or
    nsga2)."""
    generations: int = 300
    """Generations to run (with --resume: the total to reach)."""
    ga: GAConfig = GAConfig()
    sim: tyro.conf.Suppress[Any] = None
    """The task's own settings (a robot task's: how it simulates its episodes), an instance of
    the dataclass the task registers (`pinojax.problems.config_type`); None for a task that
    has none. The command line makes its flags from the task's dataclass."""
    seed: int = 0
    """Random seed of the run (of its first seed, with --seeds)."""
    seeds: int = 1
    """Independent evolutions run together (vmapped), seeds seed .. seed+seeds-1."""
    checkpoint_every: int = 10
    """Generations between checkpoints (one is also written at the end and on Ctrl-C)."""
    devices: int = 1
    """Shard the population over this many JAX devices (the results do not depend on it)."""
    preset: tyro.conf.Suppress[str] = "default"
    """The named config this one started from (the task's presets); set by --preset."""
    initial_population: str | None = None
    """A population.json (as runs write it) whose genomes form the first generation, repeated
    or cut to the population size; None: uniformly random genomes. Genes of shape
    (seeds, N, G) give each seed its own first generation."""
    best_candidates: int = 8
    """Genomes replayed at the end of a run to choose best/: the evolution's best and the next
    best of each seed's best and of the final populations (scored in one more batched
    evaluation). Each is replayed as best/ records it (the task's replays, `replays`);
    best/ is the one whose worse replay scores highest. In float32 a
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
    def from_dict(d: dict, task_config: type | None = None) -> "RunConfig":
        """The RunConfig of a config.json's `config`; its `sim` an instance of `task_config`
        (the task's settings dataclass, its fields of later versions defaulted), or None."""
        d = dict(d)
        ga, sim = dict(d.pop("ga")), d.pop("sim", None)
        # Folders written before the settings were regrouped: one objective, generations in ga
        if "objective" in d:
            d["objectives"] = (d.pop("objective"),)
        if "generations" in ga:
            d.setdefault("generations", ga.pop("generations"))
        d.pop("robot", None)  # named by folders of the first version: the problem's robot
        if sim is not None and task_config is not None:
            known = {f.name for f in dataclasses.fields(task_config)}
            sim = task_config(**{k: v for k, v in sim.items() if k in known})
        else:
            sim = None
        if ga.get("algorithm") == "vega":  # (folders saved before the choice paired blocks)
            ga.setdefault("vega_mating", "blocks")
        return RunConfig(ga=GAConfig(**ga), sim=sim, **d)

    @staticmethod
    def read(run_dir) -> dict:
        """The `config` dict of a run folder's config.json; ConfigError (one line) if none."""
        path = Path(run_dir) / "config.json"
        if not path.is_file():
            raise ConfigError(f"{run_dir} is not a pinojax run folder (no config.json)")
        try:
            saved = json.loads(path.read_text())["config"]
            if not isinstance(saved, dict) or not isinstance(saved.get("problem"), str):
                raise TypeError("no problem named")
        except (ValueError, KeyError, TypeError) as error:
            raise ConfigError(f"{path} is not a readable pinojax config ({error})") from None
        return saved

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
        if self.ga.algorithm == "vega" and self.ga.vega_mating != "blocks":
            out["vega_mating"] = self.ga.vega_mating  # (absent: folders that predate it)
        if self.ga.migrate_every:
            out["migrate_every"] = self.ga.migrate_every
        if self.ga.algorithm == "map_elites":
            out["map_shape"] = list(self.ga.map_shape)
        if self.ga.algorithm in STRATEGIES:
            out["es_sigma"] = self.ga.es_sigma
            out["es_learning_rate"] = self.ga.es_learning_rate
        return out


class ConfigError(ValueError):
    """A run folder's config.json is missing or unreadable."""
