"""Simulation throughput: MJX on the current JAX device against native MuJoCo on all CPU cores.

For each population size P the benchmark measures

- **MJX**: `rollout.simulate_population` over P genomes, each with its own random morphology
  (thigh and shank uniform in [0.06, 0.2] m, the upper body from `biped10.lengths_from_leg`),
  random but plausible CPG-walker parameters and a random initial posture and velocity. Falls
  and stalls are switched off (`fall_clearance_m=-1e9`, `stall_time_s=1e9`) so that every
  robot runs the whole episode and the batched while loop never ends early: the number measured
  is raw step throughput of the production rollout (controller, PD law and metrics included).
  float32 (the JAX default; the benchmark never switches x64 on). Compile time (lower +
  compile) is reported apart from run time; the run time is the best of `--repeats`
  evaluations, each ended by `block_until_ready`. That run time is also the "generation time":
  wall seconds to evaluate the whole population for one full episode.
- **native**: the C engine through `mujoco.rollout.Rollout` with one thread per CPU core, on
  models compiled from the MJCF of the population's first (up to 64) morphologies with the same
  timestep, integrator and solver settings, from the same initial states, for the same number of
  physics steps and robots, float64. It runs open loop (no controller): by default a fixed
  sequence of random torques, uniform within the torque limit and redrawn every physics step
  (`--native-controls zero` for zero torque).

`--population FILE` replaces the random genomes with evolved ones: the co-evolution genomes of a
population.json (a run folder's, or one written by `coevolve`), repeated in order up to each
size. With the production simulation's falls and stalls on (`--episode-s 5 --fall-clearance-m
0.001 --stall-time-s 0.5`), the batch then lives what an evolved generation lives, and
`lived_steps_per_s` and `--compaction` say what such a generation costs.

Steps per second are robot-steps: physics steps x robots / wall seconds. A size that does not
fit in memory is reported as OOM and the benchmark goes on with the next one.

    python experiments/perf/benchmark.py --sizes 8,100 --episode-s 1.0 --json bench.json
"""

import dataclasses
import functools
import gc
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Annotated, Literal, Optional

import jax
import jax.numpy as jnp
import mujoco
import mujoco.rollout
import numpy as np
import tyro
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from pinojax import cli
from pinojax.engine import morphology, rollout
from pinojax.engine._mjx import mjx
from pinojax.control import cpg_walker
from pinojax.io.results import read_population, versions
from pinojax.problems import coevolution
from pinojax.engine.replay import initial_state_native
from pinojax.robots import BIPED10, Layout, biped10
from pinojax.engine.sim_config import SimConfig

GPU_SIZES = "8,100,1000,4096,16384"
CPU_SIZES = "8,100"
LEG_RANGE_M = (0.06, 0.2)
#: Distinct compiled morphologies the native engine cycles through (compiling one takes ~2 ms).
NATIVE_MORPHOLOGIES = 64
#: Largest state buffer one native call writes; the episode is cut into chunks of steps to fit.
NATIVE_BUFFER_BYTES = 256 * 2**20


# ----------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------

#: The benchmark's simulation: 1 s episodes in which nobody falls or stalls, so every robot
#: runs the whole episode.
BENCHMARK_SIM = SimConfig(episode_s=1.0, stall_time_s=1e9, fall_clearance_m=-1e9)


@dataclasses.dataclass(frozen=True)
class Benchmark:
    """Robot-steps per second of MJX on the JAX device and of native MuJoCo on all CPU cores,
    for several population sizes. Every simulation setting is a flag."""

    sizes: Optional[str] = None
    """Comma-separated population sizes (default 8,100,1000,4096,16384 on a GPU, 8,100
    otherwise)."""
    sim: Annotated[SimConfig, tyro.conf.arg(name="")] = BENCHMARK_SIM
    repeats: int = 3
    """Timed runs per size and engine; the best counts."""
    seed: int = 0
    """Seed of the random population."""
    devices: Optional[int] = None
    """Shard the population over the first N JAX devices (1-D mesh 'pop')."""
    no_native: bool = False
    """Skip native MuJoCo."""
    native_threads: int = os.cpu_count() or 1
    """Threads of native MuJoCo (default: os.cpu_count())."""
    native_controls: Literal["random", "zero"] = "random"
    """Open-loop torques of native MuJoCo: uniform random within the torque limit, redrawn
    every step, or zero."""
    sensor_stage: bool = False
    """Also run MuJoCo's sensor stage in every MJX step (the rollout skips it and computes the
    soles' touch forces from the contact forces): what skipping it saves."""
    json: Optional[str] = None
    """Write every number, the device, versions and config to this path."""
    population: Optional[str] = None
    """Evolved genomes instead of random ones: a co-evolution population.json (or a run folder
    holding one), repeated in order up to each size."""


@dataclasses.dataclass(frozen=True)
class BenchmarkConfig:
    """Everything one benchmark run needs, validated."""

    sizes: tuple[int, ...]
    sim: SimConfig
    repeats: int
    seed: int
    devices: int | None
    native: bool
    native_threads: int
    native_controls: str
    json_path: str | None
    sensor_stage: bool = False
    population_path: str | None = None
    population: np.ndarray | None = dataclasses.field(default=None, repr=False)
    """Genomes (N, G) read from `population_path`, or None for random ones."""

    @property
    def physics_steps(self) -> int:
        """Physics steps per robot and episode (the episode is rounded up to whole chunks)."""
        return self.sim.control_steps * self.sim.control_every


def _fail(message: str):
    cli.fail("benchmark.py", message)


def parse_args(argv=None) -> BenchmarkConfig:
    """Parse and validate the command line; bad values exit with a one-line error."""
    args = cli.parse_or_exit(Benchmark, argv, prog="benchmark.py")

    sizes_text = args.sizes if args.sizes is not None else (
        GPU_SIZES if jax.default_backend() == "gpu" else CPU_SIZES)
    try:
        sizes = tuple(int(s) for s in sizes_text.split(",") if s.strip())
    except ValueError:
        _fail(f"--sizes must be comma-separated integers, got {sizes_text!r}")
    if not sizes or any(s < 1 for s in sizes):
        _fail(f"--sizes must be positive integers, got {sizes_text!r}")
    sim = args.sim
    if sim.timestep_s > sim.episode_s:
        _fail(f"--timestep-s ({sim.timestep_s}) is longer than --episode-s ({sim.episode_s})")
    for name in ("repeats", "native_threads"):
        if getattr(args, name) < 1:
            _fail(f"--{name.replace('_', '-')} must be at least 1, "
                         f"got {getattr(args, name)}")
    if args.devices is not None:
        available = len(jax.devices())
        if args.devices < 1:
            _fail(f"--devices must be at least 1, got {args.devices}")
        if args.devices > available:
            _fail(f"--devices {args.devices} asked for, but only {available} "
                         f"{jax.default_backend()} device(s) are available")
        uneven = [s for s in sizes if s % args.devices]
        if uneven:
            _fail(f"sizes {uneven} are not divisible by --devices {args.devices}")
    if args.json is not None:
        folder = os.path.dirname(os.path.abspath(args.json))
        if not os.path.isdir(folder):
            _fail(f"--json: folder {folder} does not exist")
    population = None
    if args.population is not None:
        path = Path(args.population)
        if path.is_dir():
            path = path / "population.json"
        try:
            population = read_population(path, coevolution.LAYOUT)
            population = population.reshape(-1, population.shape[-1])  # seeds' rows in turn
        except ValueError as error:
            _fail(f"--population: {error}")
    sim = dataclasses.replace(sim, chunk_s=min(sim.chunk_s, sim.episode_s))
    return BenchmarkConfig(
        sizes=sizes, sim=sim, repeats=args.repeats, seed=args.seed, devices=args.devices,
        native=not args.no_native, native_threads=args.native_threads,
        native_controls=args.native_controls, json_path=args.json,
        sensor_stage=args.sensor_stage,
        population_path=None if population is None else str(path), population=population)


# ----------------------------------------------------------------------------------------------
# The random population
# ----------------------------------------------------------------------------------------------

def random_lengths(key: jax.Array, population_size: int,
                   spec: biped10.Biped10Spec = biped10.DEFAULT_SPEC) -> jax.Array:
    """Lengths (P, 3) [m]: thigh and shank uniform in LEG_RANGE_M, the upper body the rest."""
    leg = jax.random.uniform(key, (population_size, 2), minval=LEG_RANGE_M[0],
                             maxval=LEG_RANGE_M[1])
    upper = spec.total_length_m - 2 * (leg[:, 0] + leg[:, 1])
    return jnp.concatenate([upper[:, None], leg], axis=1)


def random_params(key: jax.Array, population_size: int) -> cpg_walker.CPGWalkerParams:
    """Random but plausible walking-controller parameters, each with a leading (P,) axis."""
    ranges = {  # field: (shape per genome, low, high)
        "intra_leg_weights": ((4, 4), 0.0, 3.0),
        "inter_leg_weights": ((4,), 0.0, 2.0),
        "time_constant_s": ((), 0.05, 0.3),
        "adaptation_time_constant_s": ((), 0.1, 0.6),
        "beta": ((), 1.0, 4.0),
        "tonic_input": ((), 0.5, 2.0),
        "slope": ((), 2.0, 10.0),
        "hip_gain_rad": ((), 0.0, 0.8),
        "knee_gain_rad": ((), 0.0, 0.8),
        "angle_feedback": ((4,), -0.5, 0.5),
        "force_feedback": ((4,), -0.5, 0.5),
        "roll_amplitude_rad": ((), 0.0, 0.1),
        "roll_frequency_hz": ((), 0.5, 2.0),
        "roll_phase_rad": ((), 0.0, 2 * math.pi),
        "neutral_hip_pitch_rad": ((), -0.1, 0.1),
        "neutral_knee_rad": ((), 0.0, 0.3),
        "ramp_s": ((), 0.3, 2.0),
        "sway_drive": ((), 0.0, 3.0),
    }
    keys = jax.random.split(key, len(ranges))
    return cpg_walker.CPGWalkerParams(**{
        name: jax.random.uniform(k, (population_size, *shape), minval=low, maxval=high)
        for k, (name, (shape, low, high)) in zip(keys, ranges.items())})


def random_initial(key: jax.Array, population_size: int, layout: Layout) -> rollout.InitialState:
    """Initial postures within 0.2 rad of straight (knees bent 0..0.3 rad) and a forward push."""
    key_angles, key_knees, key_velocity = jax.random.split(key, 3)
    num_joints = len(layout.joint_qpos)
    angles = jax.random.uniform(key_angles, (population_size, num_joints), minval=-0.2,
                                maxval=0.2)
    knees = jax.random.uniform(key_knees, (population_size, 2), minval=0.0, maxval=0.3)
    angles = angles.at[:, [2, 7]].set(knees)
    angles = jnp.clip(angles, layout.joint_low, layout.joint_high)
    velocity = jax.random.uniform(key_velocity, (population_size, 2),
                                  minval=jnp.array([0.0, -0.1]), maxval=jnp.array([0.4, 0.1]))
    return rollout.InitialState(joint_angles_rad=angles, root_velocity_m_s=velocity)


def evolved_population(genes: np.ndarray, population_size: int, spec: biped10.Biped10Spec):
    """(lengths (P, 3) [m], controller params, initial states) of `population_size` robots:
    the co-evolution genomes `genes` (N, G) decoded, repeated in order (row i is genes[i % N])."""
    rows = jnp.asarray(genes[np.arange(population_size) % len(genes)])
    phenotype = jax.jit(jax.vmap(lambda g: coevolution.decode(g, spec)))(rows)
    return phenotype.lengths_m, phenotype.controller, phenotype.initial


# ----------------------------------------------------------------------------------------------
# MJX
# ----------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Setup:
    """The co-evolution task under the benchmark's setting (its robot, layout, morphology
    index, controller and `rollout.Episode`), and the nominal MJX model the population's
    bodies are edits of: the task's own, or one with MuJoCo's sensor stage on."""

    problem: coevolution.CoevolutionProblem
    model: mjx.Model

    @property
    def layout(self) -> Layout:
        return self.problem.layout

    @property
    def spec(self) -> biped10.Biped10Spec:
        return self.problem.robot.spec


def make_setup(sim: SimConfig, sensor_stage: bool = False) -> Setup:
    problem = coevolution.problem_for(sim)
    model = (rollout.configure(problem.mj_model, sim, sensor_stage=True) if sensor_stage
             else problem.model)
    return Setup(problem=problem, model=model)


def build_models(setup: Setup, lengths: jax.Array):
    """`morphology.build_models` under jit: (batched models, in_axes) for lengths (P, 3).

    The in_axes tree (None / 0 per field) is static: it is taken from the trace rather than
    returned through jit, which would turn its zeros into arrays.
    """
    static = {}
    problem = setup.problem

    def build(lengths):
        edit = functools.partial(problem.robot.edit_fields, setup.model, problem.index)
        models, static["in_axes"] = morphology.build_models(setup.model, edit, lengths)
        return models

    models = jax.block_until_ready(jax.jit(build)(lengths))
    return models, static["in_axes"]


def make_evaluate(setup: Setup, in_axes):
    """`(models, params, initial) -> EpisodeMetrics (P,)`: the task's batched rollout."""
    def evaluate(models, params, initial):
        return rollout.simulate_population(setup.problem.episode, models, in_axes, params,
                                           initial)

    return evaluate


def _shard(models, in_axes, params, initial, mesh: Mesh | None):
    """Place the population axis of every input on the mesh axis 'pop' (others replicated)."""
    if mesh is None:
        return models, params, initial
    split = NamedSharding(mesh, PartitionSpec("pop"))
    replicated = NamedSharding(mesh, PartitionSpec())
    model_shardings = jax.tree_util.tree_map(
        lambda axis, _: split if axis == 0 else replicated, in_axes, models,
        is_leaf=lambda x: x is None)
    return (jax.device_put(models, model_shardings), jax.device_put(params, split),
            jax.device_put(initial, split))


def _is_oom(error: BaseException) -> bool:
    text = str(error)
    return (isinstance(error, MemoryError) or "RESOURCE_EXHAUSTED" in text
            or "out of memory" in text.lower())


def benchmark_mjx(setup: Setup, config: BenchmarkConfig, population_size: int, lengths,
                  params, initial, mesh: Mesh | None) -> dict:
    """Compile and time one population evaluation; returns a dict of numbers."""
    sim = config.sim
    # Build models (not part of the timed evaluation).
    start = time.perf_counter()
    models, in_axes = build_models(setup, lengths)
    build_s = time.perf_counter() - start
    models, params, initial = _shard(models, in_axes, params, initial, mesh)

    # Compile.
    evaluate = jax.jit(make_evaluate(setup, in_axes))
    start = time.perf_counter()
    compiled = evaluate.lower(models, params, initial).compile()
    compile_s = time.perf_counter() - start

    # Roll out.
    times = []
    for _ in range(config.repeats):
        start = time.perf_counter()
        metrics = jax.block_until_ready(compiled(models, params, initial))
        times.append(time.perf_counter() - start)
    best = min(times)
    alive_s = np.asarray(metrics.time_alive_s)
    diverged = int(np.sum(np.asarray(metrics.diverged)))
    steps = population_size * config.physics_steps
    return {
        "status": "ok", "build_s": build_s, "compile_s": compile_s, "run_s": times,
        "generation_s": best, "steps_per_s": steps / best, "diverged": diverged,
        # If every robot diverged the loop stopped early and steps_per_s is overstated.
        "simulated_s_max": float(alive_s.max()),
        # With falls on (--fall-clearance-m 0.001): the steps the robots lived, per second of
        # the evaluation (what --compaction speeds up).
        "lived_s_mean": float(alive_s.mean()),
        "lived_steps_per_s": float(alive_s.sum() / sim.timestep_s / best),
        "compaction": sim.compaction_sizes(population_size),
        "output_sharding": str(metrics.time_alive_s.sharding),
        "dtype": str(models.qpos0.dtype),
    }


# ----------------------------------------------------------------------------------------------
# Native MuJoCo
# ----------------------------------------------------------------------------------------------

def benchmark_native(setup: Setup, config: BenchmarkConfig, population_size: int, lengths,
                     initial, key: jax.Array) -> dict:
    """Time `mujoco.rollout` over the population with open-loop controls."""
    sim = config.sim
    lengths = np.asarray(lengths, dtype=np.float64)
    angles = np.asarray(initial.joint_angles_rad, dtype=np.float64)
    velocity = np.asarray(initial.root_velocity_m_s, dtype=np.float64)

    # Models: the first few morphologies, compiled from MJCF, cycled over the population.
    distinct = min(population_size, NATIVE_MORPHOLOGIES)
    compiled = [rollout.with_options(setup.problem.robot.compile(lengths[k]), sim)
                for k in range(distinct)]
    models = [compiled[i % distinct] for i in range(population_size)]

    # Initial states: each robot's posture on its model, lowered onto the floor.
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(compiled[0], full)
    state0 = np.empty((population_size, nstate))
    for i, model in enumerate(models):
        data = initial_state_native(model, setup.layout, angles[i], velocity[i],
                                    sim.initial_penetration_m)
        mujoco.mj_getState(model, data, state0[i], full)

    # Controls and output buffers per call: the episode is cut into calls of `chunk` steps
    # (and one shorter remainder); the random controls of a call repeat in every call.
    total = config.physics_steps
    chunk = int(max(1, min(total, NATIVE_BUFFER_BYTES // (population_size * nstate * 8))))
    nu, nsensor = compiled[0].nu, compiled[0].nsensordata
    limit = setup.spec.torque_limit_nm
    if config.native_controls == "random":
        rng = np.random.default_rng(np.asarray(jax.random.key_data(key)).ravel())
        control = rng.uniform(-limit, limit, (population_size, chunk, nu))
    else:
        control = np.zeros((population_size, chunk, nu))
    calls = [chunk] * (total // chunk) + ([total % chunk] if total % chunk else [])
    buffers = {steps: (np.ascontiguousarray(control[:, :steps]),
                       np.empty((population_size, steps, nstate)),
                       np.empty((population_size, steps, nsensor))) for steps in set(calls)}

    # Roll out. MuJoCo's rollout stops a robot at its first warning (and keeps its last state),
    # so count the steps each robot really advanced, from the time in its state.
    threads = config.native_threads
    datas = [mujoco.MjData(compiled[0]) for _ in range(threads)]
    dt = sim.timestep_s
    times, simulated = [], None
    with mujoco.rollout.Rollout(nthread=threads) as runner:
        for _ in range(config.repeats):
            current, advanced = state0, 0
            start = time.perf_counter()
            for steps in calls:
                call_control, call_state, call_sensor = buffers[steps]
                out, _ = runner.rollout(models, datas, current, call_control, nstep=steps,
                                        state=call_state, sensordata=call_sensor)
                previous, current = current, np.ascontiguousarray(out[:, -1])
                if simulated is None:  # first repeat only; every repeat is identical
                    advanced += np.clip(np.rint((current[:, 0] - previous[:, 0]) / dt), 0,
                                        steps).sum()
            times.append(time.perf_counter() - start)
            simulated = int(advanced) if simulated is None else simulated
    best = min(times)
    finite = np.isfinite(current).all(axis=1)
    return {
        "status": "ok", "run_s": times, "generation_s": best,
        "steps_per_s": simulated / best, "steps_simulated": simulated,
        "steps_requested": population_size * total, "threads": threads,
        "distinct_morphologies": distinct, "steps_per_call": chunk,
        "non_finite": int(np.sum(~finite)),
    }


# ----------------------------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------------------------

def describe_device() -> dict:
    """The JAX devices and the host, in words."""
    devices = jax.devices()
    cpu_model = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu_model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "backend": jax.default_backend(), "device_kind": devices[0].device_kind,
        "device_count": len(devices), "devices": [str(d) for d in devices],
        "host_cpu": cpu_model, "host_cpu_count": os.cpu_count(),
        "platform": platform.platform(), "python": sys.version.split()[0],
        "jax_float": str(jnp.zeros(()).dtype),  # float32 unless x64 was switched on
        "xla_flags": os.environ.get("XLA_FLAGS", ""),  # compiler levers under measurement
    }


_COLUMNS = ("robots", "MJX compile s", "MJX gen s", "MJX steps/s", "native gen s",
            "native steps/s", "MJX/native")


def _si(value: float) -> str:
    for scale, suffix in ((1e9, " G"), (1e6, " M"), (1e3, " K")):
        if value >= scale:
            return f"{value / scale:.3g}{suffix}"
    return f"{value:.3g}"


def table_row(size: int, mjx_result: dict | None, native_result: dict | None) -> tuple:
    def cells(result, keys):
        if result is None:
            return ["-"] * len(keys)
        if result["status"] != "ok":
            return [result["status"]] * len(keys)
        return [fmt(result[k]) for k, fmt in keys]

    seconds = lambda v: f"{v:.2f}"  # noqa: E731
    mjx_cells = cells(mjx_result, (("compile_s", seconds), ("generation_s", seconds),
                                   ("steps_per_s", _si)))
    native_cells = cells(native_result, (("generation_s", seconds), ("steps_per_s", _si)))
    ok = (mjx_result is not None and native_result is not None
          and mjx_result["status"] == native_result["status"] == "ok")
    ratio = f"{mjx_result['steps_per_s'] / native_result['steps_per_s']:.3g}" if ok else "-"
    return (str(size), *mjx_cells, *native_cells, ratio)


def format_row(row, widths) -> str:
    return "  ".join(cell.rjust(width) for cell, width in zip(row, widths))


_WIDTHS = (7, 13, 9, 11, 12, 14, 10)


def footnote(config: BenchmarkConfig, device: dict) -> str:
    sim = config.sim
    lines = [
        f"steps/s = physics steps x robots / best wall seconds of {config.repeats}; "
        f"gen s = that best time (one population, full episode of "
        f"{config.physics_steps} steps = {config.physics_steps * sim.timestep_s:g} s).",
        f"MJX: {device['device_kind']} x{config.devices or 1}, {device['jax_float']}, "
        f"rollout.simulate_population "
        f"(CPG controller, PD, metrics), "
        f"{'falls/stalls disabled' if sim.fall_clearance_m < 0 else 'falls and stalls on'}, "
        f"compaction {sim.compaction or 'off'}, MuJoCo's sensor stage "
        f"{'on' if config.sensor_stage else 'off'}; compile = lower+compile.",
        ("genomes: random (morphology, CPG parameters, initial posture)"
         if config.population is None else
         f"genomes: the {len(config.population)} of {config.population_path}, repeated in "
         f"order, unpushed"),
        f"physics: {sim.integrator}, dt {sim.timestep_s:g} s, solver {sim.solver_iterations} "
        f"iterations / {sim.line_search_iterations} line search.",
        f"XLA_FLAGS: {device['xla_flags'] or '(none)'}.",
    ]
    if config.native:
        controls = (f"a fixed sequence of uniform random torques within "
                    f"+-{BIPED10.spec.torque_limit_nm} N*m, a new draw every step"
                    if config.native_controls == "random" else "zero torque")
        lines.append(f"native: mujoco.rollout, {config.native_threads} threads on "
                     f"{device['host_cpu_count']} cores, float64, open loop ({controls}), "
                     f"up to {NATIVE_MORPHOLOGIES} distinct compiled morphologies.")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Main
# ----------------------------------------------------------------------------------------------

def run(config: BenchmarkConfig, print_fn=print) -> dict:
    """Benchmark every size; prints the table row by row and returns all numbers."""
    device = describe_device()
    setup = make_setup(config.sim, config.sensor_stage)
    mesh = None
    if config.devices is not None:
        mesh = Mesh(np.array(jax.devices()[:config.devices]), ("pop",))

    print_fn(f"JAX {jax.__version__} on {device['backend']} ({device['device_kind']} "
             f"x{config.devices or 1}), MuJoCo {mujoco.__version__}, "
             f"host {device['host_cpu']} ({device['host_cpu_count']} cores)")
    print_fn(format_row(_COLUMNS, _WIDTHS))
    print_fn(format_row(["-" * w for w in _WIDTHS], _WIDTHS))

    run_key = jax.random.key(config.seed)
    results = []
    for size in config.sizes:
        key = jax.random.fold_in(run_key, size)
        key_lengths, key_params, key_initial, key_native = jax.random.split(key, 4)
        if config.population is None:
            lengths = random_lengths(key_lengths, size, setup.spec)
            params = random_params(key_params, size)
            initial = random_initial(key_initial, size, setup.layout)
        else:
            lengths, params, initial = evolved_population(config.population, size, setup.spec)

        # MJX.
        try:
            mjx_result = benchmark_mjx(setup, config, size, lengths, params, initial, mesh)
        except Exception as error:  # only running out of memory is survivable
            if not _is_oom(error):
                raise
            mjx_result = {"status": "OOM", "error": str(error).splitlines()[0][:300]}
        gc.collect()

        # Native.
        native_result = None
        if config.native:
            try:
                native_result = benchmark_native(setup, config, size, lengths, initial,
                                                 key_native)
            except MemoryError as error:
                native_result = {"status": "OOM", "error": str(error)[:300]}
            gc.collect()

        results.append({"robots": size, "mjx": mjx_result, "native": native_result})
        print_fn(format_row(table_row(size, mjx_result, native_result), _WIDTHS))
        episode_s = config.physics_steps * config.sim.timestep_s
        if mjx_result["status"] == "ok" and mjx_result["diverged"]:
            print_fn(f"  note: {mjx_result['diverged']} of {size} MJX robots diverged")
            if mjx_result["simulated_s_max"] < 0.99 * episode_s:
                print_fn(f"  note: every MJX robot diverged by "
                         f"{mjx_result['simulated_s_max']:.3f} s, so the episode ended early "
                         f"and MJX steps/s is overstated")
        if mjx_result["status"] == "ok" and mjx_result["lived_s_mean"] < episode_s - 1e-6:
            print_fn(f"  lived: mean {mjx_result['lived_s_mean']:.2f} s, longest "
                     f"{mjx_result['simulated_s_max']:.2f} s of {episode_s:g} s; "
                     f"{_si(mjx_result['lived_steps_per_s'])} lived robot-steps/s")
        if native_result and native_result["status"] == "ok" and (
                native_result["steps_simulated"] < native_result["steps_requested"]):
            print_fn(f"  note: native stopped early on MuJoCo warnings: "
                     f"{native_result['steps_simulated']} of "
                     f"{native_result['steps_requested']} steps simulated (steps/s counts "
                     f"the simulated ones)")

    print_fn("")
    print_fn(footnote(config, device))
    report = {
        "device": device, "versions": versions(),
        "config": {**{k: v for k, v in dataclasses.asdict(config).items()
                      if k not in ("sim", "population")},
                   "population_genomes": (None if config.population is None
                                          else len(config.population)),
                   "sim": dataclasses.asdict(config.sim),
                   "physics_steps": config.physics_steps,
                   "native_distinct_morphologies_max": NATIVE_MORPHOLOGIES},
        "results": results,
    }
    if config.json_path is not None:
        with open(config.json_path, "w") as f:
            json.dump(report, f, indent=2)
        print_fn(f"wrote {config.json_path}")
    return report


def main(argv=None) -> dict:
    return run(parse_args(argv))


if __name__ == "__main__":
    main()
