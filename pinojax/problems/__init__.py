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
from typing import Callable, NamedTuple

from pinojax.problems.base import Problem


class Command(NamedTuple):
    """A command of `python -m pinojax` that a task brings: `main(argv) -> exit status` (or
    its "module:function", imported only when the command runs) and its one-line help."""

    main: str | Callable
    help: str


_REGISTRY: dict[str, str | Callable] = {
    "coevolution": "pinojax.problems.coevolution:make",
    "coevolution_paper_body": "pinojax.problems.coevolution:make_paper_body",
    "pino_controller": "pinojax.problems.pino_controller:make",
    "pino_controller_paper": "pinojax.problems.pino_controller:make_paper",
    "pino_controller_slow": "pinojax.problems.pino_controller:make_slow",
    "sphere": "pinojax.problems.functions:sphere",
    "rastrigin": "pinojax.problems.functions:rastrigin",
}
#: The problem a command line evolves unless --problem names another.
DEFAULT = "coevolution"
#: Each registered problem's run configs (`--preset`): "module:function" of
#: `presets(problem name) -> {preset name: RunConfig}`. The "default" one is the problem's
#: default config, and the type of its `sim` the dataclass of the task's own settings.
_PRESETS: dict[str, str | Callable] = {
    "coevolution": "pinojax.problems.coevolution.presets:presets",
    "coevolution_paper_body": "pinojax.problems.coevolution.presets:presets",
    "pino_controller": "pinojax.problems.pino_controller:presets",
    "pino_controller_paper": "pinojax.problems.pino_controller:presets",
    "pino_controller_slow": "pinojax.problems.pino_controller:presets",
    "sphere": "pinojax.problems.functions:presets",
    "rastrigin": "pinojax.problems.functions:presets",
}
_REFINE = Command("pinojax.problems.coevolution.commands:refine_main",
                  "refine an evolved robot of the co-evolution by gradient ascent through the "
                  "MJX episode, checked by C-engine replays (flags: pinojax refine --help)")
_ROBUSTNESS = Command("pinojax.problems.push_report:main",
                      "the graded push test of runs or sets of exported robots in the C engine: "
                      "survival by push size (flags: pinojax robustness --help)")
#: The commands of `python -m pinojax` that tasks bring: {task: {command name: Command}}.
_COMMANDS: dict[str, dict[str, Command]] = {
    "coevolution": {"refine": _REFINE, "robustness": _ROBUSTNESS},
    "coevolution_paper_body": {"refine": _REFINE, "robustness": _ROBUSTNESS},
    **{name: {"robustness": _ROBUSTNESS} for name in (
        "pino_controller", "pino_controller_paper", "pino_controller_slow")},
}


def register(name: str, factory: str | Callable,
             presets: str | Callable | None = None,
             commands: dict[str, Command] | None = None) -> None:
    """Register `factory(config: RunConfig) -> Problem` under `name` (or "module:function",
    imported when the problem is first made), its run configs: `presets(name) -> {preset
    name: RunConfig}` (or "module:function"), which `--preset` picks from; its "default" is
    the problem's default config, whose `sim` is an instance of the task's settings dataclass
    (or None). Without presets the problem runs with `plain_presets`. `commands` are the
    commands of `python -m pinojax` it brings ({command name: `Command`})."""
    _REGISTRY[name] = factory
    if presets is not None:
        _PRESETS[name] = presets
    if commands:
        known = {c: command for named in _COMMANDS.values() for c, command in named.items()}
        clash = [c for c, command in commands.items() if known.get(c, command) != command]
        if clash:
            raise ValueError(f"another task registers a different command {clash[0]!r}")
        _COMMANDS[name] = dict(commands)


def commands() -> dict[str, Command]:
    """Every registered task's commands, by name (tasks that share a command, as the two
    co-evolution tasks share `refine`, register the same one)."""
    return {name: command for named in _COMMANDS.values() for name, command in named.items()}


def run_command(name: str, argv: list[str]) -> int:
    """Run the task command `name` (one of `commands()`) on the flags `argv`."""
    main = commands()[name].main
    return (_load(main) if isinstance(main, str) else main)(argv)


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


def presets(name: str) -> dict:
    """The named run configs (`--preset`) of the problem `name`: its own where it declares
    them (experiment A's 10-s episodes and table 1, say), else `plain_presets(name)`."""
    if name in _PRESETS:
        declared = _PRESETS[name]
        return (_load(declared) if isinstance(declared, str) else declared)(name)
    return plain_presets(name)


def plain_presets(name: str) -> dict:
    """The run configs of a problem that declares none (a plug-in): the GA's defaults, one
    objective named "fitness" unless --objectives names others, and no settings of its own."""
    from pinojax.config import RunConfig

    return {"default": RunConfig(problem=name, objectives=("fitness",))}


def config_type(name: str) -> type | None:
    """The dataclass of the problem's own settings (`RunConfig.sim`), from its default config;
    None for a problem that has none."""
    sim = presets(name)["default"].sim
    return None if sim is None else type(sim)


def load_config(run_dir, *, problem: str | None = None):
    """The RunConfig saved in a run folder's config.json, its `sim` the named problem's
    settings dataclass; ValueError (one line) if there is none.

    A run folder is data: a config.json naming a problem that is not registered (a
    "module:function" plug-in, which making the problem would import and call) is refused
    unless the caller names the same plug-in as `problem` (the command line's `--problem`).
    """
    from pinojax.config import ConfigError, RunConfig

    saved = RunConfig.read(run_dir)
    path = f"{run_dir}/config.json"
    name = saved["problem"]
    if name not in _REGISTRY and name != problem:
        raise ConfigError(f"{path} names the plug-in problem {name!r}, code from "
                          "outside pinojax, and a run folder never loads code by itself: "
                          f"give --problem {name} to load it")
    try:
        return RunConfig.from_dict(saved, config_type(name))
    except (ValueError, KeyError, TypeError) as error:
        raise ConfigError(f"{path} is not a readable pinojax config ({error})") from None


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
    if not isinstance(problem, Problem):
        raise ValueError(f"{config.problem!r} made a {type(problem).__name__}, not a problem "
                         "(a subclass of pinojax.problems.Problem)")
    return problem


__all__ = ["DEFAULT", "Command", "Problem", "commands", "config_type", "load_config", "make",
           "names", "presets", "register", "run_command"]
