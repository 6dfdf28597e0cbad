"""A whole co-evolution run as a user starts it: config, presets, the loop, resume.

The loop is thin: one jitted generation step (`pinojax.evolve`) per call, then progress, a
history row, and every few generations an orbax checkpoint. Ctrl-C or SIGTERM saves a checkpoint
of the last finished generation and stops; `--resume` continues exactly from it.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import signal
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from pinojax import evolve, objectives
from pinojax.coevolution import CoevolutionProblem
from pinojax.config import SIM_PRESETS, SimConfig
from pinojax.ga import GAParams
from pinojax.io import results
from pinojax.io.checkpoint import Checkpointer, CheckpointError


@dataclasses.dataclass(frozen=True)
class GAConfig:
    """The genetic algorithm (table 2 of the paper unless noted)."""

    population_size: int = 100
    """Genomes per generation P."""
    generations: int = 300
    """Generations to run (with --resume: the total to reach)."""
    crossover_rate: float = 0.8
    """Probability that a child is a BLX-alpha cross of two parents (else a parent's copy)."""
    mutation_rate: float = 0.05
    """Per-gene probability of a Gaussian mutation."""
    mutation_scale: float = 0.1
    """Standard deviation of a mutation, in gene units (eq. 9: N(0,1)/10)."""
    blx_alpha: float = 0.05
    """BLX-alpha extension of the parents' interval (eq. 7-8)."""
    num_elites: int = 2
    """Best genomes copied unchanged into the next generation (the paper's elitism)."""

    def __post_init__(self):
        if self.population_size < 2:
            raise ValueError(f"population size must be at least 2, got {self.population_size}")
        if self.generations < 1:
            raise ValueError(f"generations must be at least 1, got {self.generations}")
        for name in ("crossover_rate", "mutation_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name.replace('_', ' ')} must be in [0, 1], got {value}")
        if self.mutation_scale < 0 or self.blx_alpha < 0:
            raise ValueError("mutation scale and BLX alpha must be non-negative")
        if not 0 <= self.num_elites < self.population_size:
            raise ValueError(f"elites must be in [0, population size), got {self.num_elites}")

    def params(self) -> GAParams:
        return GAParams(crossover_rate=self.crossover_rate, mutation_rate=self.mutation_rate,
                        mutation_scale=self.mutation_scale, blx_alpha=self.blx_alpha)


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Everything that defines a run; saved as config.json in the run folder."""

    ga: GAConfig = GAConfig()
    sim: SimConfig = SimConfig()
    robot: str = "biped10"
    objective: str = "walk"
    """Fitness: walk (eq. 10 while upright, the default), distance (eq. 10), forward,
    efficiency, stability or pino."""
    seed: int = 0
    seeds: int = 1
    """Independent evolutions run together (vmapped), seeds seed .. seed+seeds-1."""
    checkpoint_every: int = 10
    """Generations between checkpoints (one is also written at the end and on Ctrl-C)."""
    devices: int = 1
    """Shard the population over this many JAX devices (the results do not depend on it)."""
    preset: str = "default"
    initial_population: str | None = None
    """A population.json (as runs write it) whose genomes form the first generation, repeated
    or cut to the population size; None: uniformly random genomes."""

    def __post_init__(self):
        objectives.check_names(self.objective)
        if self.seeds < 1:
            raise ValueError(f"seeds must be at least 1, got {self.seeds}")
        if self.devices < 1:
            raise ValueError(f"devices must be at least 1, got {self.devices}")
        if self.devices > 1 and self.ga.population_size % self.devices:
            raise ValueError(f"population size {self.ga.population_size} is not divisible by "
                             f"{self.devices} devices")
        if self.checkpoint_every < 1:
            raise ValueError(f"checkpoint interval must be at least 1, got {self.checkpoint_every}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "RunConfig":
        d = dict(d)
        ga = GAConfig(**d.pop("ga"))
        sim = SimConfig(**d.pop("sim"))
        return RunConfig(ga=ga, sim=sim, **d)

    def fingerprint(self, genome_fingerprint) -> dict:
        """What a checkpoint must share with this config to be resumed by it."""
        return {"robot": self.robot, "objective": self.objective,
                "population_size": self.ga.population_size, "num_elites": self.ga.num_elites,
                "seed": self.seed, "seeds": self.seeds, "genome": genome_fingerprint,
                "sim": dataclasses.asdict(self.sim)}


PRESETS = {
    # Table 2 of the paper and its simulation setting (RK4, 0.2 ms, 5 s).
    "paper": RunConfig(sim=SIM_PRESETS["paper"], preset="paper"),
    # Paper GA with the default simulation (Euler, 1 ms, 5 s).
    "default": RunConfig(preset="default"),
    # A few minutes on a 2-core laptop: a small population, the default simulation (a walk
    # needs the whole 5 s episode).
    "quick": RunConfig(ga=GAConfig(population_size=32, generations=15),
                       checkpoint_every=5, preset="quick"),
}


def _initial_states(seed: int, seeds: int, population_size: int,
                    genome_size: int) -> evolve.EvolutionState:
    keys = jax.vmap(jax.random.key)(jnp.arange(seed, seed + seeds))
    return jax.vmap(lambda k: evolve.init_state(k, population_size, genome_size))(keys)


def initial_state(config: RunConfig, problem) -> evolve.EvolutionState:
    """The (seeds,)-batched state of a new run."""
    states = _initial_states(config.seed, config.seeds, config.ga.population_size,
                             problem.genome.size)
    if config.initial_population is None:
        return states
    genes = results.read_population(config.initial_population, problem.genome)
    rows = np.resize(genes, (config.ga.population_size, genes.shape[1]))  # repeats rows
    population = jnp.broadcast_to(jnp.asarray(rows, states.population.dtype),
                                  states.population.shape)
    return dataclasses.replace(states, population=population, best_genome=population[:, 0])


class _StopRequest:
    """Turns SIGINT/SIGTERM into a flag the loop checks between generations."""

    def __init__(self):
        self.requested = False
        self._previous = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread (e.g. some notebook kernels)
                pass
        return self

    def _handle(self, signum, frame):
        if self.requested:  # a second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


@functools.lru_cache(maxsize=8)
def problem_for(sim: SimConfig, robot: str = "biped10") -> CoevolutionProblem:
    """The co-evolution problem of a simulation setting (shared, so compiles are shared)."""
    if robot != "biped10":
        raise ValueError(f"co-evolution is defined for the biped10 robot, not {robot!r}")
    return CoevolutionProblem(sim)


def place(state, sharding):
    """`state` laid out as `sharding` says (a tree of shardings, or None to leave it), also when
    the devices belong to several processes (every process passes the same values)."""
    if sharding is None:
        return state

    def put(x, s):
        if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key):  # typed keys: put their data
            return jax.random.wrap_key_data(jax.device_put(jax.random.key_data(x), s),
                                            impl=jax.random.key_impl(x))
        return jax.device_put(x, s)

    return jax.tree_util.tree_map(put, state, sharding)


def _check_processes(devices: int) -> None:
    """A run of several processes must shard over the devices of all of them."""
    if jax.process_count() > 1 and devices != jax.device_count():
        raise ValueError(f"a run of {jax.process_count()} processes shards the population over "
                         f"all their {jax.device_count()} devices: pass --devices "
                         f"{jax.device_count()}")


def _any_process(flag: bool) -> bool:
    """True on every process if `flag` is true on any (a stop request reaches them all)."""
    if jax.process_count() == 1:
        return flag
    return bool(np.any(multihost_utils.process_allgather(np.array(flag))))


def state_sharding(devices: int):
    """Shardings of the (seeds,)-batched EvolutionState: population axis over `devices`.

    The population axis is the only one split (a 1-D mesh named 'population'); XLA inserts the
    gathers that selection needs. None for a single device.
    """
    if devices == 1:
        return None
    available = jax.devices()
    if devices > len(available):
        raise ValueError(f"{devices} devices asked for, but only {len(available)} "
                         f"{available[0].platform} device(s) are visible")
    mesh = Mesh(np.array(available[:devices]), ("population",))
    split = NamedSharding(mesh, PartitionSpec(None, "population"))
    whole = NamedSharding(mesh, PartitionSpec())
    return evolve.EvolutionState(population=split, best_genome=whole, best_fitness=whole,
                                 generation=whole, key=whole)


class CompileTime(NamedTuple):
    """Wall seconds spent making the generation step runnable."""

    trace_s: float
    """Tracing the Python functions and lowering them to StableHLO."""
    xla_s: float
    """XLA compiling the lowered program (or loading it from the persistent cache)."""

    @property
    def total_s(self) -> float:
        return self.trace_s + self.xla_s


@functools.lru_cache(maxsize=8)
def compiled_step(sim: SimConfig, robot: str, objective: str, population_size: int,
                  seeds: int, num_elites: int, genome_size: int, devices: int = 1):
    """The compiled generation step of `seeds` runs (`evolve.seeds_generation_step`, optionally
    sharded over `devices`) and its CompileTime."""
    problem = problem_for(sim, robot)
    sharding = state_sharding(devices)
    # Metrics come back replicated, so that every process can read them.
    step = jax.jit(functools.partial(evolve.seeds_generation_step, problem=problem,
                                     objective=objective, num_elites=num_elites),
                   out_shardings=None if sharding is None else (sharding, sharding.generation))
    state = jax.eval_shape(lambda: _initial_states(0, seeds, population_size, genome_size))
    if sharding is not None:
        state = jax.tree_util.tree_map(
            lambda x, s: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=s), state, sharding)
    t0 = time.perf_counter()
    lowered = step.lower(state, GAConfig().params())
    t1 = time.perf_counter()
    compiled = lowered.compile()
    return compiled, CompileTime(trace_s=t1 - t0, xla_s=time.perf_counter() - t1)


def run(config: RunConfig, out_dir, *, resume: bool = False, progress: bool = True,
        render: bool = False, log=print) -> Path:
    """Run (or resume) the co-evolution described by `config` in `out_dir`; returns the folder."""
    out_dir = Path(out_dir)
    _check_processes(config.devices)
    primary = jax.process_index() == 0  # the process that writes files other than checkpoints
    if not primary:
        def log(*args, **kwargs):
            pass
    problem = problem_for(config.sim, config.robot)
    metadata = config.fingerprint(problem.genome.fingerprint())
    # A resumed run's state comes from its checkpoint: the template only gives the shapes.
    template = (_initial_states(config.seed, config.seeds, config.ga.population_size,
                                problem.genome.size) if resume
                else initial_state(config, problem))

    if resume:
        checkpointer = Checkpointer(out_dir, metadata)
        start, state = checkpointer.restore(template)
        history = results.read_history(out_dir, before_generation=start) if primary else []
        log(f"resuming {out_dir} at generation {start} of {config.ga.generations}")
    else:
        error = None
        if primary:
            try:
                results.create_run_folder(out_dir, config.to_dict())
            except (FileExistsError, PermissionError) as caught:
                error = caught
        if _any_process(error is not None):  # also waits for the folder
            raise error or FileExistsError(f"process 0 could not create the run folder "
                                           f"{out_dir}; see its message")
        checkpointer = Checkpointer(out_dir, metadata)
        start, state, history = 0, template, []

    ga_params = config.ga.params()
    compiled, compile_time = compiled_step(config.sim, config.robot, config.objective,
                                           config.ga.population_size, config.seeds,
                                           config.ga.num_elites, problem.genome.size,
                                           config.devices)
    state = place(state, state_sharding(config.devices))
    log(f"compiled the generation step in {compile_time.total_s:.1f} s "
        f"(tracing {compile_time.trace_s:.1f} s, XLA {compile_time.xla_s:.1f} s; "
        f"{config.seeds} x {config.ga.population_size} robots on {config.devices} "
        f"{jax.devices()[0].platform} device(s))")

    bar = _progress_bar(progress and primary, start, config.ga.generations)
    generation = start
    with _StopRequest() as stop:
        while generation < config.ga.generations and not _any_process(stop.requested):
            t0 = time.perf_counter()
            state, metrics = compiled(state, ga_params)
            metrics = jax.device_get(metrics)
            wall = time.perf_counter() - t0
            rows = results.history_rows(generation, metrics, wall)
            if primary:
                results.append_history(out_dir, rows)
            history.extend(rows)
            generation += 1
            if generation % config.checkpoint_every == 0 or generation == config.ga.generations:
                checkpointer.save(generation, state)
            _update_bar(bar, rows, wall)
        if generation < config.ga.generations:  # stopped by a request
            checkpointer.save(generation, state)
            log(f"\nstopped at generation {generation}; continue with --resume {out_dir}")
    if bar is not None:
        bar.close()
    checkpointer.close()
    if jax.process_count() > 1:  # process 0 writes the results: every process sends its shards
        state = dataclasses.replace(
            state, population=multihost_utils.process_allgather(state.population, tiled=True))
    if not primary:
        return out_dir

    results.write_results(out_dir, problem, state, history, config)
    if render:
        from pinojax import show
        show.show(out_dir, log=log)  # skips the video (one logged line) where OpenGL is missing
    return out_dir


def _progress_bar(enabled, start, total):
    if not enabled:
        return None
    from tqdm.auto import tqdm
    return tqdm(total=total, initial=start, unit="gen", dynamic_ncols=True)


def _update_bar(bar, rows, wall):
    if bar is None:
        return
    best = max(r["fitness/best"] for r in rows)
    mean = np.mean([r["fitness/mean"] for r in rows])
    bar.set_postfix_str(f"best {best:.3f} mean {mean:.3f} ({wall:.1f} s/gen)")
    bar.update(1)


def load_config(run_dir) -> RunConfig:
    """The RunConfig saved in a run folder; CheckpointError if it is not a run."""
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise CheckpointError(f"{run_dir} is not a pinojax run folder (no config.json)")
    try:
        saved = json.loads(path.read_text())
        return RunConfig.from_dict(saved["config"])
    except (ValueError, KeyError, TypeError) as error:
        raise CheckpointError(f"{path} is not a readable pinojax config ({error})") from None
