"""Problems: what is evolved, behind one interface (`Problem`), registered by name.

The evolution loop, the runner, the run folder, `show` and the command line use only the
interface, so a new experiment is a new package (or module) and one `register` line: the
biped's co-evolution (`coevolution/`), PINO's controller (`pino_controller/`) and the test
functions (`functions`); the two robot problems share `robot.RobotProblem`. Registered problems
are imported when first made, so a run of one problem never imports another's code (a
benchmark function does not import MuJoCo).
"""

from __future__ import annotations

import importlib
from typing import Callable

from pinojax.problems.base import Problem

_REGISTRY: dict[str, str | Callable] = {
    "coevolution": "pinojax.problems.coevolution:make",
    "coevolution_paper_body": "pinojax.problems.coevolution:make_paper_body",
    "pino_controller": "pinojax.problems.pino_controller:make",
    "pino_controller_paper": "pinojax.problems.pino_controller:make_paper",
    "pino_controller_slow": "pinojax.problems.pino_controller:make_slow",
    "sphere": "pinojax.problems.functions:sphere",
    "rastrigin": "pinojax.problems.functions:rastrigin",
}
#: Problems with run configs of their own (`--preset`): "module:function" of
#: `presets(problem name) -> {preset name: RunConfig}`.
_PRESETS: dict[str, str | Callable] = {
    "pino_controller": "pinojax.problems.pino_controller:presets",
    "pino_controller_paper": "pinojax.problems.pino_controller:presets",
    "pino_controller_slow": "pinojax.problems.pino_controller:presets",
    "sphere": "pinojax.problems.functions:presets",
    "rastrigin": "pinojax.problems.functions:presets",
}


def register(name: str, factory: str | Callable,
             presets: str | Callable | None = None) -> None:
    """Register `factory(config: RunConfig) -> Problem` under `name` (or "module:function",
    imported when the problem is first made) and, if given, its run configs:
    `presets(name) -> {preset name: RunConfig}` (or "module:function"), which `--preset`
    then picks from instead of `pinojax.config.PRESETS`."""
    _REGISTRY[name] = factory
    if presets is not None:
        _PRESETS[name] = presets


def names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def _factory(name: str) -> Callable:
    factory = _REGISTRY.get(name, name if ":" in name else None)
    if factory is None:
        raise ValueError(f"unknown problem {name!r}; choose one of {', '.join(_REGISTRY)} (or "
                         "give module:function of a problem factory)")
    if isinstance(factory, str):
        try:
            factory = _load(factory)
        except (ImportError, AttributeError, TypeError, ValueError) as error:
            # TypeError, ValueError: a relative or empty module name ("..x:make", ":make")
            raise ValueError(f"cannot load the problem {name!r}: {error}") from None
    return factory


def _load(reference: str) -> Callable:
    module, _, function = reference.partition(":")
    return getattr(importlib.import_module(module), function)


def presets(name: str) -> dict | None:
    """The named run configs (`--preset`) of the problem `name` where it declares its own
    (experiment A's 10-s episodes and table 1, say), else None: the problem runs with
    `pinojax.config.PRESETS`."""
    if name in _PRESETS:
        declared = _PRESETS[name]
        return (_load(declared) if isinstance(declared, str) else declared)(name)
    return None


def make(config) -> Problem:
    """The problem a `RunConfig` describes (its `problem`, objectives and settings); a one-line
    ValueError for an unknown problem or objective. `config.problem` is a registered name or
    the "module:function" of a factory (a plug-in problem outside this package)."""
    factory = _factory(config.problem)
    if not callable(factory):
        raise ValueError(f"{config.problem!r} is not a problem factory (a function of a "
                         "RunConfig)")
    try:
        problem = factory(config)
    except TypeError as error:
        raise ValueError(f"{config.problem!r} is not a problem factory (a function of a "
                         f"RunConfig): {error}") from None
    if not all(hasattr(problem, name) for name in ("genome", "objectives", "evaluate")):
        raise ValueError(f"{config.problem!r} made a {type(problem).__name__}, not a problem "
                         "(one with a genome, objectives and evaluate)")
    return problem


__all__ = ["Problem", "make", "names", "presets", "register"]
