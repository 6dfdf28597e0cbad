"""Shared fixtures. Physics checks against the C engine run in float64, so the whole suite does.

Compiled MJX functions are expensive on a CPU (tens of seconds), so they are built once per
session and shared between tests, and every compiled program goes to one persistent cache
folder for the whole test run: the pytest-xdist workers (the suite runs on two, a file per
worker at a time: `addopts` in pyproject.toml) and the subprocesses they start all read and
write it, so a program compiled once anywhere in the run is loaded everywhere else.
"""

import functools
import importlib.util
import os
import pathlib
import sys
import tempfile

# Tests run tiny populations briefly, so compiling dominates their time: XLA's backend
# optimisations off compile a generation step about a quarter faster (set before JAX starts
# its backend; the subprocesses inherit it).
os.environ.setdefault("XLA_FLAGS", "--xla_backend_optimization_level=0")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)


def _compilation_cache() -> str:
    """The run's cache folder, out of the user's cache: one per pytest-xdist run (its workers
    share the run's id), else a new one."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if run is None:
        return tempfile.mkdtemp(prefix="pinojax-xla-")
    folder = pathlib.Path(tempfile.gettempdir()) / f"pinojax-xla-{run}"
    folder.mkdir(exist_ok=True)
    return str(folder)


os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", _compilation_cache())
jax.config.update("jax_compilation_cache_dir", os.environ["JAX_COMPILATION_CACHE_DIR"])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pinojax.engine import morphology, rollout  # noqa: E402
from pinojax.control import cpg_walker  # noqa: E402
from pinojax.robots import BIPED10, Layout  # noqa: E402
from pinojax.engine.sim_config import SimConfig  # noqa: E402


@pytest.fixture(scope="session")
def biped():
    """Nominal native model, its layout, morphology index and the walking controller."""
    mj_model = BIPED10.compile()
    layout = Layout.from_model(BIPED10, mj_model)
    return dict(mj_model=mj_model, layout=layout,
                index=BIPED10.morphology_index(mj_model),
                controller=cpg_walker.make(layout.joint_low, layout.joint_high),
                pd=dict(kp=BIPED10.spec.kp_nm_per_rad, kd=BIPED10.spec.kd_nms_per_rad,
                        torque_limit=BIPED10.spec.torque_limit_nm))


def controller_params(hip=0.5, knee=0.6, roll=0.05, feedback=0.1, ramp_s=1e-3):
    """A hand-set oscillating controller (hip=knee=roll=0 holds the legs straight) about the
    straight posture; `ramp_s` short, so the oscillation starts at once."""
    f = lambda x: jnp.asarray(x, jnp.float64)  # noqa: E731
    inhibit = np.array([[0, 2.5, 0, 0], [2.5, 0, 0, 0], [0, 0, 0, 2.5], [0, 0, 2.5, 0]])
    return cpg_walker.CPGWalkerParams(
        intra_leg_weights=f(inhibit), inter_leg_weights=f([1.0, 1.0, 0.0, 0.0]),
        time_constant_s=f(0.1), adaptation_time_constant_s=f(0.2), beta=f(2.5),
        tonic_input=f(1.0), slope=f(5.0), hip_gain_rad=f(hip), knee_gain_rad=f(knee),
        angle_feedback=f(np.full(4, feedback)), force_feedback=f(np.full(4, 2 * feedback)),
        roll_amplitude_rad=f(roll), roll_frequency_hz=f(1.0), roll_phase_rad=f(0.0), sway_drive=f(0.0),
        neutral_hip_pitch_rad=f(0.0), neutral_knee_rad=f(0.0), ramp_s=f(ramp_s))


#: 1 ms Euler; stalls never end an episode, so standing robots run to the end. The solver runs
#: 4 Newton iterations (8 line search), where MJX's and the C engine's solvers both converge for
#: this robot: at the default single iteration their unconverged steps differ (1.1e-2 in qpos
#: after 0.5 s of falling), which says nothing about the model edits these tests check.
PHYSICS_SIM = SimConfig(episode_s=1.0, stall_time_s=1e3, solver_iterations=4,
                        line_search_iterations=8)


# The edits run jitted: executed op by op, recomputing the derived constants of two models
# took 25 s on the 2-core CPU, compiling and running them 4 s.
@functools.partial(jax.jit, static_argnums=1)
def edit_model(model, index, lengths):
    """The biped `model` with link lengths (3,) [m]: its robot's edit, derived constants included."""
    return morphology.edit_model(model, BIPED10.edit_fields(model, index, lengths))


def build_models(model, index, lengths):
    """A batch of biped models for lengths (P, 3) [m] and the in_axes that vmap over it (static:
    taken from the trace, not returned through jit, which would turn its zeros into arrays)."""
    static = {}

    def build(model, lengths):
        models, static["in_axes"] = morphology.build_models(
            model, lambda one: BIPED10.edit_fields(model, index, one), lengths)
        return models

    return jax.jit(build)(model, lengths), static["in_axes"]


@pytest.fixture(scope="session")
def trajectory_fn(biped):
    """jit(model, params, initial) -> (record, metrics) over 1 s at 1 ms, compiled once."""
    spec = rollout.Episode(biped["layout"], PHYSICS_SIM, biped["controller"], **biped["pd"])
    return jax.jit(lambda m, p, i: rollout.trajectory(spec, m, p, i))


@pytest.fixture(scope="session")
def nominal_mjx(biped):
    return rollout.configure(biped["mj_model"], PHYSICS_SIM)


def load_experiment(name: str):
    """The script experiments/<name>.py, experiments/analysis/<name>.py or
    experiments/perf/<name>.py imported as the module `experiments_<name>`."""
    root = pathlib.Path(__file__).resolve().parents[1] / "experiments"
    path = next(folder / f"{name}.py" for folder in (root, root / "analysis", root / "perf")
                if (folder / f"{name}.py").is_file())
    spec = importlib.util.spec_from_file_location(f"experiments_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here
    spec.loader.exec_module(module)
    return module
