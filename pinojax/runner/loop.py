"""The loop of a run: open its folder, compile, the generations, checkpoints, the results."""

from __future__ import annotations

import time
from pathlib import Path

import jax
import numpy as np

from pinojax.config import RunConfig
from pinojax.ga import algorithms, selection
from pinojax.io import results
from pinojax.io.checkpoint import Checkpointer, CheckpointError
from pinojax.io.lock import RunFolderBusy, RunFolderLock
from pinojax.runner.compile import compiled_step
from pinojax.runner.devices import _any_process, _check_processes, check_memory, place
from pinojax.runner.devices import state_sharding
from pinojax.runner.initial import _initial_states, initial_state
from pinojax.runner.progress import _progress_bar, _update_bar
from pinojax.runner.results_phase import _results_phase
from pinojax.runner.signals import RunStopped, _StopNow, _StopRequest
from pinojax.runner.warm_up import start_warm_up


def run(config: RunConfig, out_dir, *, problem, algorithm=None, resume: bool = False,
        progress: bool = True, render: bool = False, log=print, progress_fn=None,
        prog: str = "pinojax") -> Path:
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
    SIGINT or SIGTERM (from the moment the folder is opened) saves a checkpoint and its
    results, then raises RunStopped; a stop while the results are written raises RunStopped
    too, and `--resume` writes them again. A second signal ends the process at once, with one
    line that starts with `prog` (`pinojax.runner.signals`).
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
    algorithms.bound(algorithm, problem, None)  # one that cannot work on this problem says so
    selection.get(config.ga.selection)
    check_memory(config, problem)
    lock = RunFolderLock(out_dir)
    try:
        with _StopRequest(out_dir, prog) as stop:
            opened = _open(config, problem, algorithm, out_dir, resume,
                           lock if primary else None, log)
            if opened is None:
                return out_dir
            checkpointer, start, state, history = opened
            return _evolve(config, problem, algorithm, out_dir, checkpointer, start, state,
                           history, stop, progress=progress and primary,
                           render=render and primary, primary=primary, log=log,
                           progress_fn=progress_fn)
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
            fresh = initial_state(config, problem, algorithm)  # may fail: history stays
            if primary:
                results.clear_history(out_dir)
            state = place(fresh, sharding)
            checkpointer.save(0, state)
            return checkpointer, 0, state, []
        # The state comes from the checkpoint: the template only gives the shapes.
        template = _initial_states(config.seed, config.seeds, config.ga,
                                   problem.genome.size, len(problem.objectives), algorithm)
        start, state = checkpointer.restore(template)
        found = np.unique(np.asarray(state.generation))
        if found.tolist() != [start]:  # a checkpoint folder renamed, say
            raise CheckpointError(f"{checkpointer.directory / str(start)} holds the state of "
                                  f"generation {', '.join(map(str, found))}, not {start}: it "
                                  "is not the checkpoint the run wrote")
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
    except BaseException as error:
        if primary:
            results.remove_new_run(out_dir, created, lock)
            if hasattr(error, "without_report"):  # orbax.log went with the run's files
                raise CheckpointError(error.without_report) from None
        raise
    return checkpointer, 0, state, []


def _evolve(config, problem, algorithm, out_dir: Path, checkpointer, start: int, state,
            history, stop, *, progress: bool, render: bool, primary: bool, log,
            progress_fn=None) -> Path:
    """The generations from `start` to `config.generations`, then the results phase; `stop`
    is the run's `_StopRequest` (a stop asked for while the folder opened or the step
    compiled ends the run before its first generation)."""
    # (a run stopped before it began compiles what the results need in the results phase)
    warm_up = (start_warm_up(problem, state)
               if jax.process_count() == 1 and not stop.requested else None)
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
    if stopped is not None and generation > start:  # start has its checkpoint
        checkpointer.save(generation, state)
    if bar is not None:
        bar.close()
    checkpointer.close()
    stop.generation = generation
    stop.immediate = True  # from here a signal stops at once; --resume redoes the results
    try:
        if warm_up is not None:
            warm_up.join()
        _results_phase(compiled, state, generation, config, problem, algorithm, out_dir,
                       history, render=render and not stop.requested, primary=primary,
                       log=log)
    except _StopNow as now:
        written = results.results_generation(out_dir) == generation
        raise RunStopped(out_dir, generation, now.signal_number,
                         phase="show" if written else "results") from None
    if stopped is None and stop.requested:  # its _StopNow came where Python ignored it
        stopped = RunStopped(out_dir, generation, stop.signal_number, phase="ended")
    if stopped is not None:
        raise stopped
    return out_dir

