"""A whole run as a user starts it: the problem of a config, the loop, checkpoints, resume.

The loop is thin and knows no task: one jitted generation step (`pinojax.evolve`) per call,
then progress, a history row, and every few generations an orbax checkpoint. Ctrl-C or SIGTERM
saves a checkpoint of the last finished generation and stops; `--resume` continues exactly from
it. What is evolved and how it is bred are objects: the problem (the caller's, e.g.
`pinojax.problems.make(config)`) and the algorithm (`pinojax.ga.algorithms.get(
config.ga.algorithm)` unless one is given).
"""

from __future__ import annotations

import dataclasses
import functools
import signal
import sys
import threading
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from pinojax import _faults, evolve, program_cache
from pinojax.ga import algorithms, selection
from pinojax.config import GAConfig, RunConfig  # noqa: F401 (the runner's vocabulary)
from pinojax.io import results
from pinojax.io.checkpoint import Checkpointer, CheckpointError
from pinojax.io.lock import RunFolderBusy, RunFolderLock


def _initial_states(seed: int, seeds: int, ga: GAConfig, genome_size: int,
                    num_objectives: int, algorithm=None) -> evolve.EvolutionState:
    keys = jax.vmap(jax.random.key)(jnp.arange(seed, seed + seeds))
    return jax.vmap(lambda k: evolve.init_state(k, ga.population_size, genome_size,
                                                num_objectives, ga, algorithm))(keys)


def initial_state(config: RunConfig, problem, algorithm=None) -> evolve.EvolutionState:
    """The (seeds,)-batched state of a new run (the archive `algorithm`'s, default the one
    `config.ga.algorithm` names). An initial population (N, G) starts every seed; one of
    (seeds, N, G) starts each seed from its own."""
    states = _initial_states(config.seed, config.seeds, config.ga,
                             problem.genome.size, len(problem.objectives), algorithm)
    if config.initial_population is None:
        return states
    genes = results.read_population(config.initial_population, problem.genome)
    if genes.ndim == 3 and genes.shape[0] != config.seeds:
        raise ValueError(f"{config.initial_population} holds the populations of "
                         f"{genes.shape[0]} seeds; the run has {config.seeds} (--seeds)")
    shape = (config.ga.population_size, genes.shape[-1])
    rows = (np.stack([np.resize(seed, shape) for seed in genes]) if genes.ndim == 3
            else np.resize(genes, shape))  # repeats rows
    population = jnp.broadcast_to(jnp.asarray(rows, states.population.dtype),
                                  states.population.shape)
    return dataclasses.replace(states, population=population, best_genome=population[:, 0])


class RunStopped(Exception):
    """A run stopped by SIGINT or SIGTERM: before its last generation, after saving a checkpoint
    of the last finished one (and its results so far), or while writing its results; `--resume`
    continues it exactly (and finishes the results)."""

    def __init__(self, folder: Path, generation: int, signal_number: int, *,
                 phase: str = "generations"):
        self.folder, self.generation, self.signal_number = folder, generation, signal_number
        self.phase = phase
        name = signal.Signals(signal_number).name
        if phase == "results":
            text = (f"stopped by {name} while writing the results of generation {generation}; "
                    f"finish them with --resume {folder}")
        elif phase == "show":
            text = (f"stopped by {name} while drawing the best robot; the results are written: "
                    f"draw it with python -m pinojax show {folder}")
        else:
            text = f"stopped by {name} at generation {generation}; continue with --resume {folder}"
        super().__init__(text)

    @property
    def exit_status(self) -> int:
        """The shell's convention for a process ended by a signal: 128 + its number (130 for
        SIGINT, 143 for SIGTERM)."""
        return 128 + self.signal_number


class _StopNow(BaseException):
    """Raised by the signal handler in the results phase (a BaseException, like
    KeyboardInterrupt, so that no `except Exception` on the way swallows it)."""

    def __init__(self, signal_number: int):
        super().__init__(signal_number)
        self.signal_number = signal_number


class _StopRequest:
    """Turns SIGINT/SIGTERM into a flag the loop checks between generations, or, once
    `immediate` is set (the results phase), into `_StopNow` at once. A second signal while a
    stop is pending stops at once too."""

    def __init__(self):
        self.requested = False
        self.immediate = False
        self.signal_number = None
        self._previous = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread (e.g. some notebook kernels)
                pass
        return self

    def _handle(self, signum, frame):
        if self.requested and signum == signal.SIGINT and not self.immediate:
            raise KeyboardInterrupt  # a second Ctrl-C: stop now
        if self.immediate:
            raise _StopNow(self.signal_number or signum)
        self.requested, self.signal_number = True, signum

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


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


def state_sharding(devices: int, ga: GAConfig):
    """Shardings of the (seeds,)-batched EvolutionState: population axis over `devices`.

    The population axis is the only one split (a 1-D mesh named 'population'); XLA inserts the
    gathers that selection needs; an algorithm's archive is replicated. None for one device.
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
    archive = jax.eval_shape(lambda: evolve.init_state(jax.random.key(0), ga.population_size, 1,
                                                       1, ga).archive)
    return evolve.EvolutionState(population=split, fitness=split, best_genome=whole,
                                 best_fitness=whole, generation=whole, key=whole,
                                 archive=jax.tree_util.tree_map(lambda _: whole, archive))


def available_memory_bytes(device) -> int | None:
    """Memory [bytes] one device can give a program: an accelerator's allocator limit, or on
    the CPU the least of the free memory, the cgroup limit and the address-space limit."""
    stats = device.memory_stats() if device.platform != "cpu" else None
    if stats and stats.get("bytes_limit"):
        return int(stats["bytes_limit"])
    limits = []
    try:
        with open("/proc/meminfo") as f:
            info = dict(line.split(":", 1) for line in f)
        limits.append(int(info["MemAvailable"].split()[0]) * 1024)
    except (OSError, KeyError, ValueError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limits.append(int(f.read()))
    except (OSError, ValueError):  # no cgroup v2 limit ("max")
        pass
    try:
        import resource
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            limits.append(soft)
    except (ImportError, ValueError, OSError):
        pass
    return min(limits) if limits else None


def check_memory(config: RunConfig, problem) -> None:
    """Refuse (one-line ValueError) a run whose generation would not fit in memory, before
    anything is written or compiled: the problem's estimate (`Problem.memory_bytes`) of
    evaluating the seeds x population genomes, split over the devices, against what one
    device has (`available_memory_bytes`)."""
    genomes = config.seeds * config.ga.population_size
    needed = problem.memory_bytes(genomes) / config.devices
    device = jax.devices()[0]
    available = available_memory_bytes(device)
    if available is None or needed <= available:
        return
    fits = max(1, int(config.ga.population_size * available / needed))
    raise ValueError(f"a generation of {genomes:,} genomes needs about {needed / 2**30:,.1f} GiB "
                     f"per {device.platform} device, {available / 2**30:,.1f} GiB are available: "
                     f"use --pop {fits:,} or less, fewer --seeds, or more --devices")


class CompileTime(NamedTuple):
    """Wall seconds spent making the generation step runnable."""

    trace_s: float
    """Tracing the Python functions and lowering them to StableHLO."""
    xla_s: float
    """XLA compiling the lowered program (or loading it from the persistent cache)."""
    reused: bool = False
    """The program was compiled earlier in this process (the times are that compile's)."""

    @property
    def total_s(self) -> float:
        return self.trace_s + self.xla_s


def compiled_step(problem, ga: GAConfig, seeds: int, devices: int = 1, algorithm=None):
    """The compiled generation step of `seeds` runs of `problem` bred by `algorithm` (default:
    the one `ga.algorithm` names) (`evolve.seeds_generation_step`, optionally sharded over
    `devices`) and its CompileTime; cached per (problem, algorithm, GA sizes)."""
    algorithm = algorithms.get(ga.algorithm, algorithm)
    key = (problem, algorithm, jax.tree_util.tree_structure(ga), seeds, devices)
    if key in _COMPILED:
        compiled, seconds = _COMPILED[key]
        return compiled, seconds._replace(reused=True)
    _COMPILED[key] = _compile_step(problem, ga, seeds, devices, algorithm)
    return _COMPILED[key]


_COMPILED: dict = {}


def _compile_step(problem, ga: GAConfig, seeds: int, devices: int, algorithm):
    sharding = state_sharding(devices, ga)
    state = jax.eval_shape(lambda: _initial_states(0, seeds, ga, problem.genome.size,
                                                   len(problem.objectives), algorithm))
    generation_step = functools.partial(evolve.seeds_generation_step, problem=problem,
                                        algorithm=algorithm)
    # A stored trace, if the problem allows it (pinojax.program_cache); it is keyed by the
    # algorithm's name, so only the algorithm registered under that name may reuse one.
    if sharding is None and algorithm is algorithms.ALGORITHMS_BY_NAME.get(ga.algorithm):
        stored = program_cache.compile_stored(generation_step, problem, state, ga)
        if stored is not None:
            compiled, trace_s, xla_s = stored
            return compiled, CompileTime(trace_s=trace_s, xla_s=xla_s)
    # Metrics come back replicated, so that every process can read them.
    step = jax.jit(generation_step,
                   out_shardings=None if sharding is None else (sharding, sharding.generation))
    if sharding is not None:
        state = jax.tree_util.tree_map(
            lambda x, s: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=s), state, sharding)
    t0 = time.perf_counter()
    lowered = step.lower(state, ga)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    return compiled, CompileTime(trace_s=t1 - t0, xla_s=time.perf_counter() - t1)


def run(config: RunConfig, out_dir, *, problem, algorithm=None, resume: bool = False,
        progress: bool = True, render: bool = False, log=print, progress_fn=None) -> Path:
    """Run (or resume) the evolution described by `config` in `out_dir`; returns the folder.

    `problem` (a `pinojax.problems.Problem`) and `algorithm` (a
    `pinojax.ga.algorithms.Algorithm`) are what is evolved and how it is bred; the algorithm
    by default the one `config.ga.algorithm` names. An algorithm given must bear the
    config's name (config.json records it); a resume of the run is given the same objects.

    `log` takes the run's lines; `progress_fn(generation, rows)`, if given, is called after
    each generation with the number of generations done and that generation's history rows
    (one dict a seed, the columns of history.csv), e.g. to plot a run as it goes.

    Every setting is checked before anything is written, and the folder is locked
    (`pinojax.io.lock`) before the first write: a second process writing it is refused. A new
    run saves a checkpoint of generation 0 before compiling, so it can be resumed from the
    moment it exists; one that fails before that removes what it wrote. A run stopped by
    SIGINT or SIGTERM saves a checkpoint and its results, then raises RunStopped; a stop while
    the results are written raises RunStopped too, and `--resume` writes them again.
    """
    out_dir = Path(out_dir)
    _check_processes(config.devices)
    primary = jax.process_index() == 0  # the process that writes files other than checkpoints
    if not primary:
        def log(*args, **kwargs):
            pass
    if algorithm is None:
        algorithm = algorithms.get(config.ga.algorithm)
    elif algorithm.name != config.ga.algorithm:  # config.json records the name
        raise ValueError(f"the algorithm given is {algorithm.name!r}, the config names "
                         f"{config.ga.algorithm!r}")
    selection.get(config.ga.selection)
    check_memory(config, problem)
    lock = RunFolderLock(out_dir)
    try:
        opened = _open(config, problem, algorithm, out_dir, resume, lock if primary else None,
                       log)
        if opened is None:
            return out_dir
        checkpointer, start, state, history = opened
        return _evolve(config, problem, algorithm, out_dir, checkpointer, start, state, history,
                       progress=progress and primary, render=render and primary,
                       primary=primary, log=log, progress_fn=progress_fn)
    finally:
        lock.release()


def _open(config, problem, algorithm, out_dir: Path, resume: bool, lock, log):
    """The checkpointer, first generation, state and history of the run: a new one (its folder
    created and its generation 0 saved) or the one `out_dir` holds. None when a resume has
    nothing to do."""
    primary = lock is not None
    sharding = state_sharding(config.devices, config.ga)
    metadata = config.fingerprint(problem.fingerprint())
    if resume:
        if not (out_dir / "config.json").is_file():
            raise CheckpointError(f"{out_dir} is not a pinojax run folder (no config.json)")
        if primary:
            lock.acquire()
        checkpointer = Checkpointer(out_dir, metadata)
        if not checkpointer.generations():
            log(f"warning: {out_dir} has no checkpoint yet (stopped before its first one): "
                "starting it over from generation 0")
            if primary:
                results.clear_history(out_dir)
            state = place(initial_state(config, problem, algorithm), sharding)
            checkpointer.save(0, state)
            return checkpointer, 0, state, []
        # The state comes from the checkpoint: the template only gives the shapes.
        template = _initial_states(config.seed, config.seeds, config.ga,
                                   problem.genome.size, len(problem.objectives), algorithm)
        start, state = checkpointer.restore(template)
        history = results.read_history(out_dir, before_generation=start) if primary else []
        if start >= config.generations:
            if not primary or results.results_whole(out_dir, start):
                log(f"warning: {out_dir} is at generation {start} already, not before "
                    f"--generations {config.generations}: nothing to do")
                checkpointer.close()
                return None
            log(f"{out_dir} is at generation {start}: writing its results, which are "
                "missing, incomplete or older than its last checkpoint")
        else:
            if primary and start > 0 and not history:
                log(f"warning: {out_dir / results.HISTORY} is missing or empty: the history "
                    f"of generations 0-{start - 1} is lost, it restarts at generation {start}")
            log(f"resuming {out_dir} at generation {start} of {config.generations}")
            if primary:
                results.write_config(out_dir, config.to_dict())
        return checkpointer, start, place(state, sharding), history

    fresh = initial_state(config, problem, algorithm)  # reads --initial-population
    error, created = None, False
    if primary:
        try:
            created = results.create_run_folder(out_dir, config.to_dict(), lock)
        except (FileExistsError, PermissionError, RunFolderBusy) as caught:
            error = caught
    if _any_process(error is not None):  # also waits for the folder
        raise error or FileExistsError(f"process 0 could not create the run folder "
                                       f"{out_dir}; see its message")
    try:
        checkpointer = Checkpointer(out_dir, metadata)
        state = place(fresh, sharding)
        checkpointer.save(0, state)  # resumable from the start, even if compiling fails
    except BaseException:
        if primary:
            results.remove_new_run(out_dir, created, lock)
        raise
    return checkpointer, 0, state, []


def _evolve(config, problem, algorithm, out_dir: Path, checkpointer, start: int, state,
            history, *, progress: bool, render: bool, primary: bool, log,
            progress_fn=None) -> Path:
    """The generations from `start` to `config.generations`, then the results phase."""
    warm_up = _warm_up(problem, state) if jax.process_count() == 1 else None
    compiled, compile_time = compiled_step(problem, config.ga, config.seeds, config.devices,
                                           algorithm)
    log(f"{'reused' if compile_time.reused else 'compiled'} the generation step "
        f"{'compiled earlier in this process ' if compile_time.reused else ''}in "
        f"{compile_time.total_s:.1f} s (tracing {compile_time.trace_s:.1f} s, XLA "
        f"{compile_time.xla_s:.1f} s; "
        f"{config.seeds} x {config.ga.population_size} genomes on {config.devices} "
        f"{jax.devices()[0].platform} device(s))")

    bar = _progress_bar(progress, start, config.generations, log)
    generation = start
    with _StopRequest() as stop:
        while generation < config.generations and not _any_process(stop.requested):
            t0 = time.perf_counter()
            state, metrics = compiled(state, config.ga)
            metrics = jax.device_get(metrics)
            wall = time.perf_counter() - t0
            rows = results.history_rows(generation, metrics, wall)
            if primary:
                results.append_history(out_dir, rows)
            history.extend(rows)
            generation += 1
            if generation % config.checkpoint_every == 0 or generation == config.generations:
                checkpointer.save(generation, state)
            _update_bar(bar, rows, wall)
            if progress_fn is not None and primary:
                progress_fn(generation, rows)
        stopped = (RunStopped(out_dir, generation, stop.signal_number)
                   if generation < config.generations else None)
        if stopped is not None:
            checkpointer.save(generation, state)
        if bar is not None:
            bar.close()
        checkpointer.close()
        stop.immediate = True  # from here a signal stops at once; --resume redoes the results
        try:
            if warm_up is not None:
                warm_up.join()
            _results_phase(compiled, state, generation, config, problem, algorithm, out_dir,
                           history, render=render and stopped is None, primary=primary,
                           log=log)
        except _StopNow as now:
            written = results.results_generation(out_dir) == generation
            raise RunStopped(out_dir, generation, now.signal_number,
                             phase="show" if written else "results") from None
    if stopped is not None:
        raise stopped
    return out_dir


def _warm_up(problem, state) -> threading.Thread | None:
    """Start the problem's `warm_up` (if it has one) on a genome of `state` in a daemon thread;
    its errors are dropped (the results phase meets them again, where they are reported)."""
    if not hasattr(problem, "warm_up"):
        return None
    genes = np.asarray(state.population)[0, 0]

    def work():
        try:
            problem.warm_up(genes)
        except Exception:  # only a head start: the results phase compiles it again if needed
            pass

    thread = threading.Thread(target=work, name="pinojax-warm-up", daemon=True)
    thread.start()
    return thread


def _results_phase(compiled, state, generation: int, config, problem, algorithm,
                   out_dir: Path, history, *, render: bool, primary: bool, log) -> None:
    """best/, population.json, figures (`results.write_results`) and, with `render`, what the
    problem shows (the biped's video); every process takes part in the final screening."""
    _faults.point("results:start")
    screen = final_screen(compiled, state, generation, config, problem)
    if jax.process_count() > 1:  # process 0 writes the results: every process sends its shards
        state = dataclasses.replace(
            state, population=multihost_utils.process_allgather(state.population, tiled=True))
        if screen is not None:
            screen = multihost_utils.process_allgather(screen, tiled=True)
    if primary:
        results.write_results(out_dir, problem, state, history, config, screen=screen,
                              generation=generation, algorithm=algorithm)
        _faults.point("results:written")
        if render:  # the biped skips its video where OpenGL is missing
            problem.show(out_dir, video=True, log=log)


def final_screen(compiled, state, generation: int, config: RunConfig, problem):
    """Fitness (S, P, K) of the final populations `state.population` (about to be generation
    `generation`), evaluated together as that generation would be: one more call of the
    compiled step, whose bred state is dropped. It ranks the candidates for best/
    (`results.best_candidates`). None when best/ is not chosen by replays, or when that
    generation would migrate (its fitness rows then belong partly to the migrants)."""
    if config.best_candidates < 2 or not hasattr(problem, "replay_fitness"):
        return None
    migrate = config.ga.migrate_every
    if migrate and (generation + 1) % migrate == 0:
        return None
    screened, _ = compiled(state, config.ga)
    return screened.fitness


def _progress_bar(enabled, start, total, log=print):
    """tqdm's bar on a terminal; where stderr is not one (a log file, a batch job), progress
    lines (`ProgressLines`) instead of the bar's frames; None when not `enabled`."""
    if not enabled:
        return None
    if not sys.stderr.isatty():
        return ProgressLines(start, total, log)
    from tqdm.auto import tqdm
    return tqdm(total=total, initial=start, unit="gen", dynamic_ncols=True)


class ProgressLines:
    """Progress as lines for a log: one every `every` generations (about ten a run) and at the
    last, "generation 5/15: best ... mean ... (2.1 s/gen)"."""

    def __init__(self, start: int, total: int, log=print, every: int | None = None):
        self.n, self.total, self.log = start, total, log
        self.every = every or max(1, total // 10)
        self.text = ""

    def set_postfix_str(self, text: str) -> None:
        self.text = text

    def update(self, count: int = 1) -> None:
        self.n += count
        if self.n % self.every == 0 or self.n == self.total:
            self.log(f"generation {self.n}/{self.total}: {self.text}")

    def close(self) -> None:
        pass


def _update_bar(bar, rows, wall):
    if bar is None:
        return
    best = max(r["fitness/best"] for r in rows)
    mean = np.mean([r["fitness/mean"] for r in rows])
    bar.set_postfix_str(f"best {best:.3f} mean {mean:.3f} ({wall:.1f} s/gen)")
    bar.update(1)
