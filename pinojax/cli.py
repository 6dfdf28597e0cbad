"""Command-line entry points: parse, call one library function, print.

    python experiments/coevolve.py --preset quick
    python experiments/coevolve.py --pop 100 --generations 300 --out runs/paper
    python experiments/coevolve.py --resume runs/paper --generations 400
    python -m pinojax show runs/paper
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from datetime import datetime
from pathlib import Path

from pinojax.config import INTEGRATORS

# flag -> (section, field, type, help)
_RUN_FLAGS = {
    "--pop": ("ga", "population_size", int, "genomes per generation (>= 2)"),
    "--generations": ("ga", "generations", int, "generations to run; with --resume, the total"),
    "--crossover-rate": ("ga", "crossover_rate", float, "probability of BLX-alpha crossover, [0, 1]"),
    "--mutation-rate": ("ga", "mutation_rate", float, "per-gene mutation probability, [0, 1]"),
    "--mutation-scale": ("ga", "mutation_scale", float, "std of a mutation in gene units (paper: 0.1)"),
    "--blx-alpha": ("ga", "blx_alpha", float, "BLX-alpha interval extension (paper: 0.05)"),
    "--elites": ("ga", "num_elites", int, "genomes copied unchanged to the next generation"),
    "--timestep-s": ("sim", "timestep_s", float, "physics timestep [s]"),
    "--integrator": ("sim", "integrator", str, f"one of {', '.join(INTEGRATORS)}"),
    "--episode-s": ("sim", "episode_s", float, "episode length [s]"),
    "--control-every": ("sim", "control_every", int, "physics steps per controller update"),
    "--solver-iterations": ("sim", "solver_iterations", int, "constraint solver iterations"),
    "--ls-iterations": ("sim", "line_search_iterations", int, "solver line-search iterations"),
    "--objective": (None, "objective", str, "walk (default: eq. 10 while upright), distance (eq. 10), forward, efficiency, stability, pino"),
    "--seed": (None, "seed", int, "random seed of the run"),
    "--seeds": (None, "seeds", int, "independent evolutions run together (seed, seed+1, ...)"),
    "--checkpoint-every": (None, "checkpoint_every", int, "generations between checkpoints"),
    "--devices": (None, "devices", int, "shard the population over this many JAX devices"),
    "--initial-population": (None, "initial_population", str,
                             "start from the genomes of this population.json (e.g. "
                             "experiments/results/walkers/population.json) instead of random ones"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def coevolve_parser() -> argparse.ArgumentParser:
    from pinojax.runner import PRESETS

    parser = _Parser(prog="coevolve", description="Co-evolve the morphology and the "
                     "neural-oscillator controller of the paper's biped (experiment B).")
    parser.add_argument("--preset", choices=sorted(PRESETS), default="default",
                        help="paper: table 2 and RK4 at 0.2 ms; default: table 2 GA with Euler at "
                        "1 ms; quick: a few minutes on a laptop CPU (default: %(default)s)")
    for flag, (_, _, kind, help_text) in _RUN_FLAGS.items():
        parser.add_argument(flag, type=kind, default=None, help=help_text)
    parser.add_argument("--out", type=Path, default=None,
                        help="run folder (default: runs/<timestamp>)")
    parser.add_argument("--resume", type=Path, default=None, metavar="DIR",
                        help="continue the run in DIR up to --generations")
    parser.add_argument("--describe-genome", action="store_true",
                        help="print the genome layout and exit")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-render", action="store_true",
                        help="skip the video, filmstrip and joint plot at the end")
    cluster = parser.add_argument_group(
        "several processes (jax.distributed; see the README)",
        "Start one process per host (or per GPU), all with the same flags and a --out on a "
        "shared filesystem; --devices then counts the devices of all processes.")
    cluster.add_argument("--distributed", action="store_true",
                         help="join a multi-process run; without the three flags below, JAX "
                              "reads them from SLURM or Open MPI")
    cluster.add_argument("--coordinator", default=None, metavar="HOST:PORT",
                         help="address of process 0 (implies --distributed)")
    cluster.add_argument("--num-processes", type=int, default=None,
                         help="processes in the run (implies --distributed)")
    cluster.add_argument("--process-id", type=int, default=None,
                         help="this process's index, 0 .. N-1 (implies --distributed)")
    parser.add_argument("--no-compile-cache", action="store_true",
                        help=f"do not keep compiled programs in {DEFAULT_COMPILE_CACHE} (or "
                             "$JAX_COMPILATION_CACHE_DIR) for the next run")
    return parser


#: Where compiled XLA programs are kept between runs, unless $JAX_COMPILATION_CACHE_DIR says.
DEFAULT_COMPILE_CACHE = Path("~/.cache/pinojax/xla")


def enable_compile_cache(folder: str | None = None) -> None:
    """Turn on JAX's persistent compilation cache, so that a resume or another run of the same
    setting loads the compiled generation step from disk instead of compiling it again.

    The cache lives in `folder`, else $JAX_COMPILATION_CACHE_DIR, else DEFAULT_COMPILE_CACHE.
    """
    import jax

    folder = folder or os.environ.get("JAX_COMPILATION_CACHE_DIR") or str(
        DEFAULT_COMPILE_CACHE.expanduser())
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


def init_distributed(coordinator: str | None = None, num_processes: int | None = None,
                     process_id: int | None = None) -> None:
    """Join a multi-process JAX run (`jax.distributed.initialize`); call before any JAX work.

    Arguments left None are detected from the cluster environment (SLURM, Open MPI). On CPU the
    processes exchange data through gloo.
    """
    import jax

    if num_processes is not None and num_processes < 1:
        raise ValueError(f"--num-processes must be at least 1, got {num_processes}")
    if process_id is not None and num_processes is not None and not 0 <= process_id < num_processes:
        raise ValueError(f"--process-id must be in [0, {num_processes}), got {process_id}")
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    try:
        jax.distributed.initialize(coordinator, num_processes, process_id)
    except (RuntimeError, ValueError) as error:
        message = " ".join(str(error).split())
        raise ValueError(f"cannot join the multi-process run: {message[:300]}") from None


def _config_from_args(args):
    from pinojax.runner import PRESETS

    config = PRESETS[args.preset]
    sections = {"ga": {}, "sim": {}, None: {}}
    for flag, (section, field, _, _) in _RUN_FLAGS.items():
        value = getattr(args, flag[2:].replace("-", "_"))
        if value is not None:
            sections[section][field] = value
    return dataclasses.replace(
        config, ga=dataclasses.replace(config.ga, **sections["ga"]),
        sim=dataclasses.replace(config.sim, **sections["sim"]), **sections[None])


def coevolve_main(argv=None) -> int:
    parser = coevolve_parser()
    args = parser.parse_args(argv)
    try:
        if args.describe_genome:
            from pinojax.coevolution import LAYOUT
            print(LAYOUT.describe())
            return 0
        cluster = (args.coordinator, args.num_processes, args.process_id)
        if args.distributed or any(value is not None for value in cluster):
            init_distributed(*cluster)
        if not args.no_compile_cache:
            enable_compile_cache()  # before anything is compiled
        from pinojax import runner

        if args.resume is not None:
            given = [f for f in _RUN_FLAGS if f not in ("--generations", "--devices")
                     and getattr(args, f[2:].replace("-", "_")) is not None]
            if given or args.out is not None:
                parser.error(f"{', '.join(given + (['--out'] if args.out else []))} cannot be "
                             "changed when resuming (only --generations)")
            config = runner.load_config(args.resume)
            if args.generations is not None:
                config = dataclasses.replace(
                    config, ga=dataclasses.replace(config.ga, generations=args.generations))
            if args.devices is not None:
                config = dataclasses.replace(config, devices=args.devices)
            out = args.resume
        else:
            config = _config_from_args(args)
            out = args.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
        folder = runner.run(config, out, resume=args.resume is not None,
                            progress=not args.no_progress, render=not args.no_render)
    except (ValueError, FileExistsError, PermissionError, OSError) as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    except KeyboardInterrupt:
        parser.exit(130, "interrupted\n")
    import jax

    if jax.process_index() == 0:
        _print_summary(folder)
    return 0


def _print_summary(folder: Path) -> None:
    from pinojax.io import results

    best = results.load_best(folder)
    lengths = ", ".join(f"{k} {v:.4f} m" for k, v in best["lengths_m"].items())
    ep = best["episode"]
    print(f"best {best['objective']} {best['fitness']:.3f} (seed {best['seed']}); {lengths}; "
          f"walked {ep['distance_m']:.3f} m in {ep['time_alive_s']:.2f} s"
          f"{' then fell' if ep['fell'] else ''}")
    if "walks" in ep:
        print(f"the best robot {'walks' if ep['walks'] else 'does not walk'}: {ep['steps']} "
              f"alternating steps, mean forward speed {ep['speed_m_s']:.3f} m/s, upper body "
              f"tilted {ep['tilt_max_deg']:.1f} deg at most")
    print(f"results in {folder}")


def main(argv=None) -> int:
    """`python -m pinojax show RUN_DIR` and friends."""
    argv = sys.argv[1:] if argv is None else argv
    parser = _Parser(prog="pinojax", description="pinojax tools")
    sub = parser.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="video, filmstrip, joint plot and native replay of a run")
    show.add_argument("run_dir", type=Path)
    show.add_argument("--no-video", action="store_true")
    sub.add_parser("coevolve", help="run the co-evolution (same flags as experiments/coevolve.py)",
                   add_help=False)
    if argv[:1] == ["coevolve"]:
        return coevolve_main(argv[1:])
    args = parser.parse_args(argv)
    from pinojax import show as show_module
    try:
        show_module.show(args.run_dir, video=not args.no_video)
    except (ValueError, OSError) as error:
        parser.exit(2, f"pinojax: error: {error}\n")
    return 0
