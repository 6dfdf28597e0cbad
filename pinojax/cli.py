"""Command-line entry points: parse, call one library function, print.

    python experiments/coevolve.py --preset quick
    python experiments/coevolve.py --pop 100 --generations 300 --out runs/paper
    python experiments/coevolve.py --resume runs/paper --generations 400
    python -m pinojax show runs/paper
"""

import argparse
import contextlib
import csv
import dataclasses
import io
import os
import sys
from datetime import datetime
from pathlib import Path
from typing import Annotated, Literal, NoReturn, Optional

import tyro

from pinojax._tyro import one_line
from pinojax.jax_setup import enable_compile_cache, init_distributed
from pinojax.config import RunConfig

#: How every command line here is generated from the config dataclasses: nested fields keep
#: their own names (--timestep-s, not --sim.timestep-s), a bool default False is one flag.
TYRO_CONFIG = (tyro.conf.OmitArgPrefixes, tyro.conf.FlagCreatePairsOff)


def _fields_of_run(config: RunConfig) -> dict:
    """The run's settings as {dotted field: value}, e.g. {"ga.population_size": 100}."""
    flat = {}
    for name, value in dataclasses.asdict(config).items():
        if isinstance(value, dict):
            flat.update({f"{name}.{k}": v for k, v in value.items()})
        else:
            flat[name] = value
    return flat


@dataclasses.dataclass(frozen=True)
class Coevolve:
    """Evolve a problem's genomes (by default the paper's co-evolution of a body and its
    controller, experiment B). Every field of the run's configuration, and of the problem's
    own settings, is a flag; --preset picks the config they change."""

    config: Annotated[RunConfig, tyro.conf.arg(name="")]
    preset: str = "default"
    """Named config of the problem to start from (its presets; the co-evolution's: paper,
    table 2 with RK4 at 0.2 ms; default, table 2's GA with Euler at 1 ms; quick, a few minutes
    on a laptop CPU)."""
    islands: Optional[int] = None
    """K islands of --pop genomes in one program: the same as --seeds K with a migration every
    --migrate-every generations (10 unless given; see there)."""
    out: Optional[Path] = None
    """Run folder (default: runs/<timestamp>)."""
    resume: Optional[Path] = None
    """Continue the run in this folder up to --generations (other settings are the run's)."""
    describe_genome: bool = False
    """Print the problem's genome layout and exit."""
    no_progress: bool = False
    """No progress bar."""
    no_render: bool = False
    """Skip what the problem shows at the end (a robot task's video and figures)."""
    no_compile_cache: bool = False
    """Do not keep compiled programs in ~/.cache/pinojax/xla (or $JAX_COMPILATION_CACHE_DIR)."""
    distributed: bool = False
    """Join a multi-process run (jax.distributed); without the three flags below, JAX reads
    them from SLURM or Open MPI. Start one process per host (or GPU), all with the same flags
    and an --out on a shared filesystem; --devices then counts the devices of all processes."""
    coordinator: Optional[str] = None
    """Address HOST:PORT of process 0 (implies --distributed)."""
    num_processes: Optional[int] = None
    """Processes in the run (implies --distributed)."""
    process_id: Optional[int] = None
    """This process's index, 0 .. N-1 (implies --distributed)."""


class UsageError(Exception):
    """A command line that cannot be parsed; the message is one line."""


def parse(cls, argv, *, default=None, prog: str):
    """`argv` parsed by tyro into `cls` (a dataclass of settings). --help prints the help and
    exits 0; a bad command line raises UsageError with tyro's message on one line."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            return tyro.cli(cls, args=argv, default=default, prog=prog, config=TYRO_CONFIG)
    except SystemExit as exit_:
        if exit_.code in (0, None):
            raise
        raise UsageError(one_line(captured.getvalue())) from None
    except ValueError as error:  # a dataclass's own check that tyro passes on
        raise UsageError(str(error)) from None


def fail(prog: str, message: str) -> NoReturn:
    """Print `prog: error: message` (one line) to stderr and exit with status 2."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def exit_process(status) -> NoReturn:
    """End a command-line program with `status` (an int, None for 0, or a message for 1, as
    `sys.exit` takes): at once (os._exit, stdout and stderr flushed) while a run's warm-up
    thread is still compiling (`pinojax.runner.warm_up`), so that the interpreter neither waits
    for it nor exits under it; else as `sys.exit` does."""
    import threading

    if isinstance(status, str):
        print(status, file=sys.stderr)
        status = 1
    status = 0 if status is None else int(status)
    if any(t.name == "pinojax-warm-up" and t.is_alive() for t in threading.enumerate()):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


def run_program(main, prog: str | None = None) -> NoReturn:
    """`main()` of a command-line program, then `exit_process` with its status. SIGINT and
    SIGTERM outside a run end it at once with one line naming `prog` (by default coevolve for
    `coevolve_main`, else the script's name) and 128 + the signal's number
    (`pinojax._stops`)."""
    from pinojax import _stops

    if prog is None:
        coevolve = main is coevolve_main or sys.argv[1:2] == ["coevolve"]
        prog = "coevolve" if coevolve else Path(sys.argv[0]).stem.replace("__main__",
                                                                          "pinojax")
    _stops.catch(prog)
    try:
        status = main()
    except SystemExit as exit_:
        status = exit_.code
    _stops.saying(" as it ended")
    exit_process(status)


def parse_or_exit(cls, argv=None, *, prog: str, default=None):
    """`parse` of `argv` (default: sys.argv[1:]), exiting with status 2 and one line if bad."""
    try:
        return parse(cls, sys.argv[1:] if argv is None else list(argv), default=default,
                     prog=prog)
    except UsageError as error:
        fail(prog, str(error))


def command_type(presets: dict):
    """`Coevolve` for a problem of these `presets`: its config's `sim` field typed as the
    problem's settings dataclass (flags of its fields) or, for a problem without one, hidden;
    --preset one of the preset names."""
    task = presets["default"].sim
    if task is None:
        sim = tyro.conf.Suppress[Optional[object]]
    else:
        sim = Annotated[Optional[type(task)], tyro.conf.AvoidSubcommands,
                        tyro.conf.arg(help=f"The problem's settings ({type(task).__name__}).")]
    run = dataclasses.make_dataclass("RunConfig", [("sim", sim, dataclasses.field(default=None))],
                                     bases=(RunConfig,), frozen=True)
    run.__doc__ = RunConfig.__doc__
    return dataclasses.make_dataclass(
        "Coevolve", [("config", Annotated[run, tyro.conf.arg(name="")]),
                     ("preset", Literal[tuple(presets)], dataclasses.field(default="default"))],
        bases=(Coevolve,), frozen=True)


def _as(cls, config):
    """`config` (a RunConfig or one of `command_type`'s) as an instance of `cls`."""
    return cls(**{f.name: getattr(config, f.name) for f in dataclasses.fields(RunConfig)})


def parse_coevolve(argv) -> Coevolve:
    """The coevolve command line: --preset NAME picks the config (of the problem --problem
    names, `pinojax.problems.presets`), the other flags change it."""
    from pinojax import problems

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--preset", default="default")
    pre.add_argument("--problem", default=problems.DEFAULT)
    known, _ = pre.parse_known_args(argv)
    try:
        named = problems.presets(known.problem)
    except (ImportError, AttributeError) as error:
        raise UsageError(f"cannot load the problem {known.problem!r}: {error}") from None
    cls = command_type(named)
    run = dataclasses.fields(cls)[0].type.__origin__  # the config's class, from Annotated
    preset = known.preset if known.preset in named else "default"
    default = cls(config=_as(run, named[preset]), preset=preset)
    args = parse(cls, argv, default=default, prog="coevolve")
    fields = {f.name: getattr(args, f.name) for f in dataclasses.fields(Coevolve)}
    return Coevolve(**{**fields, "config": _as(RunConfig, args.config)})


#: What --resume lets a command line change: how far the run goes and where it runs.
RESUMABLE = ("generations", "devices", "sim.compaction")


def _flag(field: str) -> str:
    """The command-line flag of a dotted config field: "sim.compaction" -> "--compaction"."""
    return "--" + field.split(".")[-1].replace("_", "-")


def _flags_given(argv) -> set[str]:
    """The flags on a command line, without their values ("--generations=3" -> "--generations")."""
    return {arg.split("=")[0] for arg in argv if arg.startswith("--")}


def _resumed_config(args: Coevolve, argv=()) -> RunConfig:
    """The config saved in the folder to resume, with the flags that may change applied.

    A flag is given when its value differs from the default or, for `RESUMABLE` ones, when it
    is on the command line `argv` (so `--generations 300` continues a run of 100 to the default
    300); given settings other than `RESUMABLE` must equal the run's own."""
    from pinojax import problems

    saved = problems.load_config(args.resume, problem=args.config.problem)
    flags = _flags_given(argv)
    # The defaults of the problem on the command line (its presets)
    default = _fields_of_run(problems.presets(args.config.problem)["default"])
    given = {name: value for name, value in _fields_of_run(args.config).items()
             if value != default[name] or (name in RESUMABLE and _flag(name) in flags)}
    own = _fields_of_run(saved)
    refused = [name for name, value in given.items()
               if name not in RESUMABLE and value != own[name]]
    refused = [_flag(n) for n in refused]
    refused += ["--out"] * (args.out is not None) + ["--preset"] * (args.preset != "default")
    if refused:
        raise UsageError(f"{', '.join(refused)} cannot be changed when resuming (only "
                         f"{', '.join(map(_flag, RESUMABLE))})")
    config = saved
    for name, value in given.items():
        if name not in RESUMABLE:
            continue
        group, _, field = name.rpartition(".")
        if group:  # a field of ga or sim
            value = dataclasses.replace(getattr(config, group), **{field: value})
        config = dataclasses.replace(config, **{group or field: value})
    return config


#: Generations between migrations of `--islands` when --migrate-every is not given.
ISLAND_MIGRATE_EVERY = 10


def with_islands(config: RunConfig, islands: int | None, *,
                 migrate_every_given: bool = False) -> RunConfig:
    """`config` as K = `islands` islands: K seeds with migration every
    `GAConfig.migrate_every` generations if given (0 included: then it is --seeds K), else
    `ISLAND_MIGRATE_EVERY`; unchanged for None."""
    if islands is None:
        return config
    if config.seeds != 1:
        raise UsageError("give --islands K or --seeds K, not both")
    if islands < 2:
        raise UsageError(f"--islands must be at least 2, got {islands}")
    every = config.ga.migrate_every if migrate_every_given else ISLAND_MIGRATE_EVERY
    return dataclasses.replace(config, seeds=islands,
                               ga=dataclasses.replace(config.ga, migrate_every=every))


def coevolve_main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    from pinojax import _stops

    prog = "coevolve"
    _stops.saying(" before the run began: nothing was written")
    try:
        args = parse_coevolve(argv)
        if args.describe_genome:
            from pinojax import problems
            print(problems.make(args.config).genome.describe())
            return 0
        cluster = (args.coordinator, args.num_processes, args.process_id)
        if args.distributed or any(value is not None for value in cluster):
            init_distributed(*cluster)
        if not args.no_compile_cache:
            enable_compile_cache()  # before anything is compiled
        from pinojax import problems, runner

        if args.resume is not None:
            if args.islands is not None:
                raise UsageError("--islands is a setting of a new run; --resume continues "
                                 "the run's own")
            config, out = _resumed_config(args, argv), args.resume
        else:
            given = "--migrate-every" in _flags_given(argv)
            config = with_islands(args.config, args.islands, migrate_every_given=given)
            if config.ga.migrate_every and config.seeds < 2:
                raise UsageError("islands (--migrate-every) need two or more populations: "
                                 "give --islands K or --seeds K")
            out = args.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
        folder = runner.run(config, out, problem=problems.make(config),
                            resume=args.resume is not None,
                            progress=not args.no_progress, render=not args.no_render,
                            prog=prog)
    except (UsageError, ValueError, OSError) as error:
        fail(prog, str(error))
    except KeyboardInterrupt:  # a Ctrl-C before the run handles signals (in a notebook)
        print(f"{prog}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
    except Exception as error:
        from pinojax.runner import RunStopped

        if not isinstance(error, RunStopped):
            raise
        # A scheduler tells a stopped run from a finished one by the status: 128 + signal
        print(f"{prog}: {error}", file=sys.stderr)
        raise SystemExit(error.exit_status) from None
    import jax

    if jax.process_index() == 0:
        _print_summary(folder, config)
    return 0


def _print_summary(folder: Path, config: RunConfig) -> None:
    from pinojax import problems
    from pinojax.io import results

    best = results.load_best(folder)
    problem = problems.make(config)
    front = folder / results.PARETO
    if front.is_file():  # a multi-objective run
        with front.open(newline="") as f:
            rows = list(csv.DictReader(f))
        print(f"final front: {len(rows)} distinct non-dominated designs"
              f"{problem.front_summary(rows)} ({front})")
    print("\n".join(problem.summary_lines(best)))
    selection = folder / "best" / "selection.csv"
    if selection.is_file():
        with selection.open(newline="") as f:
            rows = list(csv.DictReader(f))
        chosen = next((row for row in rows if row["chosen"] == "1"), None)
        if chosen is not None:
            origin = ("the evolution's best" if chosen["source"] == "best"
                      else f"row {chosen['row']} of the final population")
            print(f"best/ is {origin} of seed {chosen['seed']}, chosen among {len(rows)} "
                  f"candidates by their replays ({selection})")
    print(f"results in {folder}")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv=None) -> int:
    """`python -m pinojax show RUN_DIR`, `python -m pinojax coevolve ...` and the commands the
    tasks bring (`pinojax.problems.commands`: `python -m pinojax refine PATH`)."""
    argv = sys.argv[1:] if argv is None else argv
    parser = _Parser(prog="pinojax", description="pinojax tools")
    sub = parser.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="what the run's problem shows of it (a robot task: its "
                          "video, figures and C-engine replay)")
    show.add_argument("run_dir", type=Path)
    show.add_argument("--no-video", action="store_true")
    show.add_argument("--problem", default=None, help="the plug-in problem (module:function) "
                      "the run names, to let show load it: a run folder never loads code itself")
    sub.add_parser("coevolve", help="run an evolution (same flags as experiments/coevolve.py)",
                   add_help=False)
    from pinojax import problems

    tasks = {name: command for name, command in problems.commands().items()
             if name not in sub.choices}  # the commands the tasks bring (their own flags)
    for name, command in tasks.items():
        sub.add_parser(name, help=command.help, add_help=False)
    if argv[:1] == ["coevolve"]:
        return coevolve_main(argv[1:])
    if argv[:1] and argv[0] in tasks:
        return problems.run_command(argv[0], argv[1:])
    args = parser.parse_args(argv)
    from pinojax.io import results
    from pinojax.io.lock import RunFolderLock

    try:
        if not args.run_dir.is_dir():
            raise ValueError(f"{args.run_dir} is not a pinojax run folder (no such folder)")
        config = problems.load_config(args.run_dir, problem=args.problem)
        with RunFolderLock(args.run_dir):  # show writes videos and replays beside best/
            results.check_results(args.run_dir)
            problems.make(config).show(args.run_dir, video=not args.no_video, log=print)
    except (ValueError, OSError) as error:
        parser.exit(2, f"pinojax: error: {error}\n")
    except KeyboardInterrupt:
        parser.exit(130, "pinojax: interrupted\n")
    return 0
