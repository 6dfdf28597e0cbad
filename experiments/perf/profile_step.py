"""Where a physics step's time goes: kernels per step and their time by stage, from a trace.

It builds the benchmark's population (`experiments/perf/benchmark.py`: random morphologies and
controllers, falls and stalls off, so every robot runs the whole episode), compiles the
production rollout, runs it once to warm up and once under `jax.profiler.trace`, and reads the
trace back with `jax.profiler.ProfileData`. Every XLA kernel in the trace (a GPU kernel, or a
CPU thunk) is matched to its HLO instruction in the compiled program, and the instruction's
`op_name` (the JAX name stack) says which stage it belongs to: MJX's own named scopes
(`fwd_position`, `solve`, `euler`, ...; the profile wraps a few more, such as `collision` and
`crb`, in scopes of their own) and the rollout's (`push`, `controller`, `pd`, `metrics`).

Printed and written to `--json`:

- kernels per physics step (all robots of the population are one batch: one kernel serves
  them all) and kernel time per step [us], by stage, counting the kernels inside the loop over
  control steps (those outside it, the episode's start and the loop over chunks, are reported
  apart);
- the wall time of a physics step of the whole population [us], from the untraced run;
- copies and memsets between host and device, per step.

    python experiments/perf/profile_step.py --pop 100 --episode-s 0.2 --json profile.json

On a GPU a kernel's time is its execution on the device; kernels of one step run one after the
other, so when the sum of kernel time is well below the wall time of a step, the step is bound
by launch latency and the host, not by arithmetic.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import functools
import glob
import gzip
import importlib
import json
import os
import re
import shutil
import sys
import tempfile
import time

import jax

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchmark  # noqa: E402  (the benchmark's population and rollout)

from pinojax.io.results import versions  # noqa: E402

#: MJX functions the profile wraps in a named scope of their own (MJX scopes only a few, such
#: as `fwd_position` and `solve`), so that their kernels can be told apart.
LABELLED = {
    "smooth": ("kinematics", "com_pos", "crb", "factor_m", "solve_m", "transmission",
               "com_vel", "rne"),
    "passive": ("passive",),
    "collision_driver": ("collision",),
    "constraint": ("make_constraint",),
}
#: Stages of a physics step, in the order they are looked for in an instruction's name stack
#: (the first that appears names the stage: `factor_m` inside `euler` is the integrator's).
MJX_STAGES = (
    ("solver", ("/solve/",)),
    ("collision", ("/collision/",)),
    ("constraint rows", ("/make_constraint/",)),
    ("integrator", ("/euler/",)),
    ("kinematics", ("/kinematics/", "/com_pos/")),
    ("mass matrix", ("/crb/", "/factor_m/")),
    ("actuation", ("/transmission/", "/fwd_actuation/")),
    ("velocity terms", ("/fwd_velocity/",)),
    ("smooth acceleration", ("/fwd_acceleration/",)),
)
ROLLOUT_STAGES = (("controller", "/controller/"), ("PD law", "/pd/"),
                  ("metrics", "/metrics/"), ("push", "/push/"))
PLUMBING = "step loop plumbing"
UNATTRIBUTED = "unattributed"
#: Kernels outside the loop over control steps: the episode's start (its `mjx.forward`) and the
#: loop over chunks. They run once per episode or per chunk, not per physics step.
OUTSIDE = "outside the step loop"
_DEFINITION = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=")
_OP_NAME = re.compile(r'op_name="([^"]*)"')
_OPERAND = re.compile(r"%([\w.\-]+)")


@contextlib.contextmanager
def labelled_mjx_stages():
    """While open, the MJX functions in `LABELLED` run in named scopes of their own (metadata
    only: the computation is unchanged). Trace inside it; on exit MJX is as it was."""
    saved = []
    for module_name, functions in LABELLED.items():
        module = importlib.import_module(f"mujoco.mjx._src.{module_name}")
        for name in functions:
            function = getattr(module, name)
            saved.append((module, name, function))
            setattr(module, name, _scoped(name, function))
    try:
        yield
    finally:
        for module, name, function in reversed(saved):
            setattr(module, name, function)


def _scoped(name, function):
    @functools.wraps(function)
    def scoped(*args, **kwargs):
        with jax.named_scope(name):
            return function(*args, **kwargs)

    return scoped


def stage_of(op_name: str) -> str:
    """The stage an HLO instruction belongs to, from its JAX name stack."""
    op_name = op_name + "/"
    if "/step/" in op_name:
        for stage, keys in MJX_STAGES:
            if any(key in op_name for key in keys):
                return stage
        return "other MJX step"
    for stage, key in ROLLOUT_STAGES:
        if key in op_name:
            return stage
    # The control steps are a loop in the loop over chunks.
    return PLUMBING if op_name.count("while/body") >= 2 else OUTSIDE


def instruction_names(hlo_text: str) -> dict[str, str]:
    """{instruction name: op_name} for the instructions of optimized HLO text.

    An instruction that XLA created without a name stack (a copy, or a dot it split off) takes
    the op_name of its first operand that has one, looked up to a few operands deep. Names are
    stored as written and with '.' and '-' replaced by '_', the form GPU kernel names take."""
    op_names, operands = {}, {}
    for line in hlo_text.splitlines():
        match = _DEFINITION.match(line)
        if not match:
            continue
        name = match.group(1)
        rest = line[match.end():]
        meta = _OP_NAME.search(rest)
        if meta:
            op_names[name] = meta.group(1)
        call = rest.split("),", 1)[0]  # the operand list, before the attributes
        operands[name] = _OPERAND.findall(call)

    def resolve(name, depth=0):
        if name in op_names or depth > 4:
            return op_names.get(name)
        for operand in operands.get(name, ()):
            found = resolve(operand, depth + 1)
            if found:
                return found
        return None

    names = {}
    for name in operands:
        op_name = resolve(name)
        if op_name is not None:
            names[name] = op_name
            names[re.sub(r"[.\-]", "_", name)] = op_name
    return names


def _stats(event) -> dict:
    try:
        return dict(event.stats)
    except Exception:  # noqa: BLE001  (a stat the bindings cannot convert)
        return {}


def kernel_events(profile, module_prefix: str) -> tuple[list, dict]:
    """(kernels, planes): [(hlo_op or kernel name, duration_ns)] of the compiled program's
    kernels, and {plane: {line: event count}} as a summary of what the trace holds.

    On a GPU the kernels are the events of the device planes (`/device:GPU:N`) whose line is a
    stream; on the CPU they are the thunk events that name an HLO op of the program."""
    kernels, planes = [], {}
    gpu = any(plane.name.startswith("/device:GPU") for plane in profile.planes)
    for plane in profile.planes:
        lines = planes.setdefault(plane.name, {})
        for line in plane.lines:
            events = list(line.events)
            lines[line.name] = len(events)
            on_device = plane.name.startswith("/device:GPU") and "stream" in line.name.lower()
            if gpu and not on_device:
                continue
            for event in events:
                stats = _stats(event)
                module = str(stats.get("hlo_module", ""))
                if not gpu and not module.startswith(module_prefix):
                    continue
                name = str(stats.get("hlo_op") or event.name)
                kernels.append((name, float(event.duration_ns)))
    return kernels, planes


def is_transfer(name: str) -> bool:
    lowered = name.lower()
    return "memcpy" in lowered or "memset" in lowered


def summarize(kernels, names: dict[str, str], steps: int) -> dict:
    """Kernels and kernel time per physics step, by stage."""
    count, time_ns = collections.Counter(), collections.Counter()
    outside, outside_ns = 0, 0.0
    transfers, transfer_ns, unmatched = 0, 0.0, collections.Counter()
    for name, duration_ns in kernels:
        if is_transfer(name):
            transfers += 1
            transfer_ns += duration_ns
            continue
        op_name = names.get(name) or names.get(re.sub(r"[.\-]", "_", name))
        if op_name is None:  # e.g. a cuBLAS kernel: its own name, not the instruction's
            unmatched[name] += 1
            stage = UNATTRIBUTED
        else:
            stage = stage_of(op_name)
        if stage == OUTSIDE:
            outside += 1
            outside_ns += duration_ns
            continue
        count[stage] += 1
        time_ns[stage] += duration_ns
    total_ns = sum(time_ns.values())
    stages = {
        stage: {"kernels_per_step": count[stage] / steps,
                "kernel_us_per_step": time_ns[stage] / steps / 1e3,
                "share_of_kernel_time": time_ns[stage] / total_ns if total_ns else 0.0}
        for stage in sorted(count, key=lambda s: -time_ns[s])}
    return {
        "kernels_per_step": sum(count.values()) / steps,
        "kernel_us_per_step": total_ns / steps / 1e3,
        "kernels_outside_step_loop": outside,
        "kernel_us_outside_step_loop": outside_ns / 1e3,
        "transfers_per_step": transfers / steps,
        "transfer_us_per_step": transfer_ns / steps / 1e3,
        "stages": stages,
        "unmatched_kernels": dict(unmatched.most_common(20)),
    }


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(prog="profile_step.py", description=__doc__.splitlines()[0])
    parser.add_argument("--pop", type=int, default=100, help="population size (default 100)")
    parser.add_argument("--episode-s", type=float, default=0.2,
                        help="simulated seconds per robot, all robots the whole time "
                             "(default 0.2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random population")
    parser.add_argument("--json", default=None, help="write the result to this JSON file")
    parser.add_argument("--trace-dir", default=None,
                        help="keep the trace here (gzipped .xplane.pb), for TensorBoard or xprof")
    args = parser.parse_args(argv)
    if args.pop < 1:
        parser.error(f"--pop must be at least 1, got {args.pop}")
    if args.episode_s <= 0:
        parser.error(f"--episode-s must be positive, got {args.episode_s}")

    sim = dataclasses.replace(benchmark.BENCHMARK_SIM, episode_s=args.episode_s,
                              chunk_s=min(benchmark.BENCHMARK_SIM.chunk_s, args.episode_s))
    setup = benchmark.make_setup(sim)
    key = jax.random.key(args.seed)
    key_lengths, key_params, key_initial = jax.random.split(key, 3)
    lengths = benchmark.random_lengths(key_lengths, args.pop)
    params = benchmark.random_params(key_params, args.pop)
    initial = benchmark.random_initial(key_initial, args.pop, setup.layout)
    models, in_axes = benchmark.build_models(setup, lengths)

    evaluate = jax.jit(benchmark.make_evaluate(setup, in_axes))
    start = time.perf_counter()
    with labelled_mjx_stages():
        compiled = evaluate.lower(models, params, initial).compile()
    compile_s = time.perf_counter() - start
    names = instruction_names(compiled.as_text())
    steps = sim.control_steps * sim.control_every

    walls = []
    for _ in range(3):
        start = time.perf_counter()
        jax.block_until_ready(compiled(models, params, initial))
        walls.append(time.perf_counter() - start)
    wall_s = min(walls)

    trace_dir = tempfile.mkdtemp(prefix="pinojax_profile_")
    with jax.profiler.trace(trace_dir):
        jax.block_until_ready(compiled(models, params, initial))
    paths = glob.glob(os.path.join(trace_dir, "**", "*.xplane.pb"), recursive=True)
    if not paths:
        sys.exit("profile_step.py: error: the profiler wrote no trace")
    profile = jax.profiler.ProfileData.from_file(paths[0])
    kernels, planes = kernel_events(profile, module_prefix="jit_evaluate")
    summary = summarize(kernels, names, steps)
    if args.trace_dir:
        os.makedirs(args.trace_dir, exist_ok=True)
        with open(paths[0], "rb") as src, gzip.open(
                os.path.join(args.trace_dir, "trace.xplane.pb.gz"), "wb") as dst:
            shutil.copyfileobj(src, dst)
    shutil.rmtree(trace_dir, ignore_errors=True)

    device = benchmark.describe_device()
    result = {
        "population": args.pop, "physics_steps": steps, "episode_s": args.episode_s,
        "compile_s": compile_s, "wall_s": wall_s,
        "wall_us_per_step": wall_s / steps * 1e6,
        "robot_steps_per_s": args.pop * steps / wall_s,
        **summary, "trace_planes": planes, "device": device, "versions": versions(),
    }
    print(f"{device['device_kind']} | population {args.pop} | {steps} physics steps | "
          f"compile {compile_s:.1f} s")
    print(f"wall time of a physics step of the population: {result['wall_us_per_step']:.1f} us "
          f"({result['robot_steps_per_s'] / 1e3:.0f} K robot-steps/s)")
    print(f"kernels per physics step: {summary['kernels_per_step']:.1f}, kernel time "
          f"{summary['kernel_us_per_step']:.1f} us; host/device transfers "
          f"{summary['transfers_per_step']:.2f} ({summary['transfer_us_per_step']:.1f} us)")
    print(f"outside the step loop (episode start, chunk loop): {summary['kernels_outside_step_loop']}"
          f" kernels, {summary['kernel_us_outside_step_loop']:.0f} us in all")
    print(f"{'stage':28s} {'kernels/step':>12s} {'us/step':>9s} {'share':>6s}")
    for stage, row in summary["stages"].items():
        print(f"{stage:28s} {row['kernels_per_step']:12.1f} {row['kernel_us_per_step']:9.1f} "
              f"{100 * row['share_of_kernel_time']:5.1f}%")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2, default=str)
    return result


if __name__ == "__main__":
    # The profile maps kernels to the name stacks of the program it compiles: a program loaded
    # from the persistent cache would carry the names of whoever compiled it (the cache key
    # ignores names), so it compiles afresh.
    jax.config.update("jax_enable_compilation_cache", False)
    main()
