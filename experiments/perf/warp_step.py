"""MJX's two implementations and the C engine on the same physics steps of the biped.

For each population size P, every engine steps P copies of the nominal biped (the default
simulation setting: Euler 1 ms, 1 solver iteration, 4 line-search iterations) from the same
random initial postures (each joint within 0.1 rad of straight) under the same constant random
torques (each within 30 % of the torque limit), for `--steps` physics steps:

- **jax**: `jax.vmap(mjx.step)` in a `lax.scan`, MJX's JAX implementation (what the rollout
  runs), float32;
- **warp**: the same program on `mjx.put_model(..., impl="warp")` data, MuJoCo Warp's kernels
  behind an FFI call, float32 (needs the warp-lang package; skipped with a note when absent);
- **native**: the C engine through `mujoco.rollout` with one thread per CPU core, float64.

Compile time is reported apart; a run's time is the best of `--repeats`. Robot-steps per second
are physics steps x robots / wall seconds. The episode is not the rollout's (no controller, no
metrics, no per-genome morphology): this isolates the physics step.

Fidelity: for the first up to 64 robots, the largest joint-angle difference from the C engine
after `--fidelity-steps` steps, per robot, summarised by the median and the largest.

    python experiments/perf/warp_step.py --sizes 100,16384 --steps 1000 --json warp_step.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax
import jax.numpy as jnp
import mujoco
import mujoco.rollout
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchmark  # noqa: E402  (describe_device)

from pinojax.engine import rollout  # noqa: E402
from pinojax.engine._mjx import mjx  # noqa: E402
from pinojax.io.results import versions  # noqa: E402
from pinojax.robots import BIPED10  # noqa: E402
from pinojax.engine.sim_config import SimConfig  # noqa: E402

FIDELITY_ROBOTS = 64


def warp_available() -> str | None:
    """None if MJX's Warp implementation can run, else why not."""
    try:
        import warp  # noqa: F401
        import mujoco.mjx.warp as mjx_warp
    except ImportError as error:
        return f"warp-lang is not installed ({error})"
    if not getattr(mjx_warp, "WARP_INSTALLED", False):
        return "mujoco.mjx.warp reports WARP_INSTALLED = False"
    return None


def initial_states(mj_model: mujoco.MjModel, population: int, seed: int):
    """(qpos (P, nq), ctrl (P, nu)) float64: joints within 0.1 rad of qpos0, torques within
    30 % of each actuator's control range."""
    rng = np.random.default_rng(seed)
    qpos = np.tile(mj_model.qpos0, (population, 1))
    qpos[:, 7:] += rng.uniform(-0.1, 0.1, (population, mj_model.nq - 7))
    low, high = mj_model.actuator_ctrlrange.T
    ctrl = 0.3 * rng.uniform(low, high, (population, mj_model.nu))
    return qpos, ctrl


def mjx_program(mj_model: mujoco.MjModel, impl: str, population: int, steps: int):
    """(model, make_data, run): `run(model, data)` is `steps` vmapped `mjx.step`s."""
    if impl == "warp":
        model = mjx.put_model(mj_model, impl="warp")
        # One solver iteration always "reaches the iteration limit": without this, Warp
        # prints a warning for every step.
        model = model.tree_replace({"opt._impl.warn_overflow": 0})
        contacts_per_robot = 16  # 8 foot spheres against the floor, with room to spare

        def make_data(qpos, ctrl):
            data = mjx.make_data(mj_model, impl="warp", naconmax=contacts_per_robot * population,
                                 njmax=64)
            return data.replace(qpos=qpos, ctrl=ctrl)
    else:
        model = mjx.put_model(mj_model)

        def make_data(qpos, ctrl):
            return mjx.make_data(model).replace(qpos=qpos, ctrl=ctrl)

    step = jax.vmap(mjx.step, in_axes=(None, 0))

    def run(model, data):
        return jax.lax.scan(lambda d, _: (step(model, d), None), data, None, length=steps)[0]

    return model, jax.jit(jax.vmap(make_data)), jax.jit(run)


def time_mjx(mj_model, impl: str, qpos, ctrl, steps: int, repeats: int) -> dict:
    population = len(qpos)
    model, make_data, run = mjx_program(mj_model, impl, population, steps)
    data = jax.block_until_ready(make_data(jnp.asarray(qpos, jnp.float32),
                                           jnp.asarray(ctrl, jnp.float32)))
    start = time.perf_counter()
    compiled = run.lower(model, data).compile()
    compile_s = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        final = jax.block_until_ready(compiled(model, data))
        times.append(time.perf_counter() - start)
    best = min(times)
    return {"compile_s": compile_s, "run_s": times, "steps_per_s": population * steps / best,
            "us_per_step": best / steps * 1e6, "qpos": np.asarray(final.qpos, np.float64)}


def run_native(mj_model, qpos, ctrl, steps: int, threads: int) -> tuple[np.ndarray, float]:
    """(final qpos (P, nq), wall seconds) of the C engine."""
    population = len(qpos)
    data = mujoco.MjData(mj_model)
    state_size = mujoco.mj_stateSize(mj_model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states = np.empty((population, state_size))
    for i in range(population):
        mujoco.mj_resetData(mj_model, data)
        data.qpos[:] = qpos[i]
        mujoco.mj_getState(mj_model, data, states[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    controls = np.repeat(ctrl[:, None, :], steps, axis=1)
    datas = [mujoco.MjData(mj_model) for _ in range(threads)]
    with mujoco.rollout.Rollout(nthread=threads) as engine:
        start = time.perf_counter()
        state, _ = engine.rollout([mj_model] * population, datas, states, controls)
        wall_s = time.perf_counter() - start
    final = state[:, -1, 1:1 + mj_model.nq]  # FULLPHYSICS starts with the time
    return final, wall_s


def joint_error(qpos: np.ndarray, reference: np.ndarray) -> dict:
    """Median and largest over robots of the largest joint-angle difference [rad]."""
    per_robot = np.max(np.abs(qpos[:, 7:] - reference[:, 7:]), axis=1)
    return {"median_rad": float(np.median(per_robot)), "max_rad": float(np.max(per_robot))}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(prog="warp_step.py", description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,16384", help="comma-separated populations")
    parser.add_argument("--steps", type=int, default=1000, help="physics steps timed")
    parser.add_argument("--fidelity-steps", type=int, default=200,
                        help="physics steps of the comparison with the C engine")
    parser.add_argument("--repeats", type=int, default=2, help="timed runs; the best counts")
    parser.add_argument("--impls", default="jax,warp", help="MJX implementations to time")
    parser.add_argument("--native-threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="write the result to this JSON file")
    args = parser.parse_args(argv)
    try:
        sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    except ValueError:
        parser.error(f"--sizes must be comma-separated integers, got {args.sizes!r}")
    impls = [s.strip() for s in args.impls.split(",") if s.strip()]
    if not sizes or min(sizes) < 1:
        parser.error(f"--sizes must be positive integers, got {args.sizes!r}")
    if any(impl not in ("jax", "warp") for impl in impls):
        parser.error(f"--impls takes jax and warp, got {args.impls!r}")
    for name in ("steps", "fidelity_steps", "repeats", "native_threads"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1")

    mj_model = rollout.with_options(BIPED10.compile(), SimConfig())
    missing = warp_available()
    if "warp" in impls and missing:
        print(f"warp skipped: {missing}")
        impls.remove("warp")
    device = benchmark.describe_device()
    result = {"device": device, "versions": versions(), "steps": args.steps,
              "fidelity_steps": args.fidelity_steps, "warp_missing": missing, "sizes": {}}
    print(f"{device['device_kind']} | host {device['host_cpu_count']} cores | "
          f"{args.steps} steps | impls {','.join(impls)}")

    # Fidelity on the first robots, against the C engine in float64.
    qpos, ctrl = initial_states(mj_model, min(FIDELITY_ROBOTS, max(sizes)), args.seed)
    reference, _ = run_native(mj_model, qpos, ctrl, args.fidelity_steps, args.native_threads)
    fidelity = {}
    for impl in impls:
        final = time_mjx(mj_model, impl, qpos, ctrl, args.fidelity_steps, repeats=1)["qpos"]
        fidelity[impl] = joint_error(final, reference)
        print(f"fidelity {impl}: after {args.fidelity_steps} steps, joint error against C "
              f"median {fidelity[impl]['median_rad']:.2e} rad, max "
              f"{fidelity[impl]['max_rad']:.2e} rad ({len(qpos)} robots)")
    result["fidelity"] = fidelity

    print(f"{'robots':>7s} {'engine':>7s} {'compile s':>9s} {'us/step':>9s} {'steps/s':>9s}")
    for size in sizes:
        qpos, ctrl = initial_states(mj_model, size, args.seed)
        row = {}
        for impl in impls:
            try:
                timed = time_mjx(mj_model, impl, qpos, ctrl, args.steps, args.repeats)
            except Exception as error:  # noqa: BLE001  (an OOM or a Warp failure is a result)
                row[impl] = {"status": f"{type(error).__name__}: {str(error)[:300]}"}
                print(f"{size:7d} {impl:>7s} failed: {row[impl]['status']}")
                continue
            timed.pop("qpos")
            row[impl] = {"status": "ok", **timed}
            print(f"{size:7d} {impl:>7s} {timed['compile_s']:9.1f} {timed['us_per_step']:9.1f} "
                  f"{benchmark._si(timed['steps_per_s']):>9s}")
        _, wall_s = run_native(mj_model, qpos, ctrl, args.steps, args.native_threads)
        row["native"] = {"status": "ok", "run_s": wall_s, "steps_per_s": size * args.steps / wall_s,
                         "threads": args.native_threads}
        print(f"{size:7d} {'native':>7s} {'-':>9s} {wall_s / args.steps * 1e6:9.1f} "
              f"{benchmark._si(row['native']['steps_per_s']):>9s}")
        result["sizes"][str(size)] = row
        if args.json:  # after every size, so a later failure keeps what was measured
            with open(args.json, "w") as f:
                json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    main()
