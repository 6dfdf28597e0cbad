"""A whole run as a user starts it: the problem of a config, the loop, checkpoints, resume.

The loop is thin and knows no task: one jitted generation step (`pinojax.evolve`) per call,
then progress, a history row, and every few generations an orbax checkpoint. Ctrl-C or SIGTERM
saves a checkpoint of the last finished generation and stops; `--resume` continues exactly from
it. What is evolved and how it is bred are objects: the problem (the caller's, e.g.
`pinojax.problems.make(config)`) and the algorithm (`pinojax.ga.algorithms.get(
config.ga.algorithm)` unless one is given).

    loop           `run`: open the folder, compile, the generations, the results phase
    signals        how SIGINT and SIGTERM stop a run (`RunStopped`)
    devices        shardings over devices and processes, and the memory check
    compile        the compiled generation step (`compiled_step`) and its `CompileTime`
    initial        the first state (`initial_state`)
    warm_up        the problem's warm-up thread
    results_phase  the final screening (`final_screen`) and the results
    progress       tqdm's bar or `ProgressLines`
"""

from pinojax.config import GAConfig, RunConfig  # noqa: F401 (the runner's vocabulary)
from pinojax.runner.compile import _COMPILED, CompileTime, compiled_step  # noqa: F401
from pinojax.runner.devices import (available_memory_bytes, check_memory, place,  # noqa: F401
                                    state_sharding)
from pinojax.runner.initial import _initial_states, initial_state  # noqa: F401
from pinojax.runner.loop import run  # noqa: F401
from pinojax.runner.progress import ProgressLines  # noqa: F401
from pinojax.runner.results_phase import final_screen  # noqa: F401
from pinojax.runner.signals import RunStopped  # noqa: F401
from pinojax.runner.warm_up import warming_up  # noqa: F401

