"""The compiled generation step of a run: a stored trace where the problem allows one, else
traced and compiled here (loaded from the persistent cache when XLA has it), once a process."""

from __future__ import annotations

import functools
import time
from typing import NamedTuple

import jax

from pinojax import evolve, program_cache
from pinojax.config import GAConfig
from pinojax.ga import algorithms
from pinojax.runner.devices import state_sharding
from pinojax.runner.initial import _initial_states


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

