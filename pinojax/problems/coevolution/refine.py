"""Gradient refinement of an evolved biped through the MJX episode, with optax.

An evolved robot (genome.json and robot.xml: a run's best/, a seed's folder, or a committed
walker) is refined by gradient ascent on a differentiable surrogate of its walk:

    J(genes) = sum_t dx_t * u_t,   u_t = sigmoid((tilt_max - tilt_t) / 2 deg)
                                         * sigmoid((z_t - h z_0) / 1 cm)

dx_t [m] is the forward (+x) step of the centre of mass in control step t, tilt_t [deg] the
upper body's tilt from vertical, z_t [m] the height of the centre of mass and z_0 its start,
tilt_max and h the run's upright limits (`SimConfig.upright_tilt_deg`,
`upright_height_fraction`): J is the forward distance walked while upright (what the
`walk_distance` objective credits), with the hard "upright" test of `pinojax.engine.gait` smoothed
so that it has a gradient. The episode is the MJX rollout of the run
(`pinojax.engine.rollout.Episode.step`, one Newton iteration, so every step is
reverse-differentiable), never ended early.

The gradient is taken with `jax.grad` through the episode, truncated: the state entering each
window of `window_s` after the first is a constant (`lax.stop_gradient`), so a gene is
credited with what it does within a window, not with how it changed every later state. Each
control step is rematerialized (`jax.checkpoint`) to keep the memory of the backward pass
to one state per step. The genes move by Adam (optax), the gradient clipped to a global norm, the genes
clipped to [0, 1]; by default the controller's genes only (`morphology=True` adds the link
lengths). A step after which the surrogate falls more than `backtrack` below the best so far
(the gait overshoots into a fall: the surrogate is smooth within a walk, not across the
cliff where it falls) is undone, at half the learning rate.

Every `replay_every` steps the best genome so far (by the surrogate) is replayed in the C
engine (float64, on the robot.xml it makes): only a genome that still walks the whole episode
there and walks farther than the original counts, and the best such one is what `refine`
returns. When none does, the command (`python -m pinojax refine`, `commands.refine_main`)
says so and writes no robot, and the gradient report (`gradient_report`: the norm and the
spread of the gradient against the window) shows why.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import optax

from pinojax.engine import gait, mjcf
from pinojax.engine.sim_config import SimConfig
from pinojax.problems import objectives
from pinojax.problems.coevolution.problem import (LAYOUT, PAPER_BODY_LAYOUT,
                                                  PaperBodyProblem, problem_for)


@dataclasses.dataclass(frozen=True)
class RefineConfig:
    """How `refine` moves a genome."""

    steps: int = 30
    """Gradient steps."""
    learning_rate: float = 0.002
    """Adam's learning rate, in gene units (genes span [0, 1]) per step."""
    window_s: float = 0.5
    """Truncation window of the gradient [s] (the episode length: no truncation)."""
    clip_norm: float = 1.0
    """Largest global norm of a gradient step's gradient."""
    morphology: bool = False
    """Refine the link-length genes too (else the controller's genes only)."""
    replay_every: int = 2
    """Steps between C-engine replays of the best genome so far (by the surrogate)."""
    backtrack: float = 0.25
    """A step whose surrogate falls this fraction below the best one so far is undone: the
    genome goes back to the best one and the learning rate halves."""

    def __post_init__(self):
        if self.steps < 1 or self.replay_every < 1:
            raise ValueError("--steps and --replay-every must be at least 1")
        if not 0 <= self.backtrack < 1:
            raise ValueError(f"--backtrack must be in [0, 1), got {self.backtrack}")
        for name in ("learning_rate", "window_s", "clip_norm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"--{name.replace('_', '-')} must be a positive number, got "
                                 f"{value}")


# -- the solution to refine ----------------------------------------------------------------------

#: The tasks whose robots refine moves, by their registered names, and their genomes.
TASKS = {"coevolution": LAYOUT, "coevolution_paper_body": PAPER_BODY_LAYOUT}


@dataclasses.dataclass(frozen=True)
class Solution:
    """An evolved robot to refine: its folder (genome.json and robot.xml), genome.json, the
    simulation setting robot.xml records and the task that evolved it (a name of `TASKS`)."""

    folder: Path
    genome: dict
    sim: SimConfig
    task: str

    def problem(self, sim: SimConfig | None = None):
        """The task's problem under `sim` (default: the robot's own setting), shared."""
        return task_problem(self.task, self.sim if sim is None else sim)


def task_problem(task: str, sim: SimConfig):
    """The problem of the task `task` (a name of `TASKS`) under `sim`, scored by `walk`."""
    return problem_for(sim) if task == "coevolution" else _paper_body_problem(sim)


@functools.lru_cache(maxsize=4)
def _paper_body_problem(sim: SimConfig) -> PaperBodyProblem:
    return PaperBodyProblem(sim)


def load_solution(path) -> Solution:
    """The evolved robot in `path`: a folder with genome.json and robot.xml (best/,
    seeds/seed-k/, a committed walker) or a run folder (its best/). The simulation setting is
    the one robot.xml records (the default one if it records none, as the robots exported
    before the settings were recorded). A one-line ValueError for a folder without one, or a
    robot of a task refine does not know (`TASKS`)."""
    folder = Path(path)
    run = folder if (folder / "config.json").is_file() and (folder / "best").is_dir() else None
    if run is not None:
        folder = run / "best"
    genome, xml = folder / "genome.json", folder / "robot.xml"
    if not (genome.is_file() and xml.is_file()):
        raise ValueError(f"{path} holds no evolved robot (genome.json and robot.xml)")
    try:
        best = json.loads(genome.read_text())
        np.asarray(best["genes"], float)
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{genome} is not a readable genome ({error})") from None
    task = _task_of_run(run) if run is not None else _task_of_genome(best)
    if task not in TASKS:
        raise ValueError(f"refine is for the biped co-evolution ({', '.join(TASKS)}): {path} "
                         f"holds {'a robot of ' + task if task else 'no biped genome'}")
    model = mjcf.load_model(xml)
    try:
        sim = mjcf.read_settings(model)
    except KeyError:  # an MJCF written before the settings were recorded in it
        sim = SimConfig()
    return Solution(folder, best, sim, task)


def _task_of_run(run: Path) -> str:
    """The task a run folder's config.json names ("" if it names none)."""
    try:
        problem = json.loads((run / "config.json").read_text())["config"]["problem"]
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{run / 'config.json'} is not a readable run config ({error})") \
            from None
    return str(problem)


def _task_of_genome(genome: dict) -> str:
    """The task of a genome.json outside a run: the one of `TASKS` whose genome has its
    number of genes and decodes them to what it records ("" if none does)."""
    genes = np.asarray(genome["genes"], float)
    decoded = genome.get("decoded")
    for task, layout in TASKS.items():
        if genes.shape != (layout.size,):
            continue
        if not isinstance(decoded, dict):  # written before genome.json recorded it
            return task
        mine = layout.to_dict(genes)
        if all(k in decoded and np.allclose(np.asarray(decoded[k], float), v, rtol=1e-5,
                                            atol=1e-7) for k, v in mine.items()):
            return task
    return ""


def gene_mask(problem, morphology: bool) -> np.ndarray:
    """1 for the genes refine moves: all but the link lengths, or all with `morphology`."""
    mask = np.ones(problem.genome.size)
    if not morphology:
        for name, genes in problem.genome.slices().items():
            if name in ("thigh_m", "shank_m"):
                mask[genes] = 0.0
    return mask


# -- the differentiable walk -----------------------------------------------------------------------

def _soft_upright(problem, data, com_start_z):
    sim = problem.sim
    z_axis_z = data.xmat[problem.layout.upper_body, 2, 2]
    tilt = jnp.degrees(jnp.arccos(jnp.clip(z_axis_z, -1.0 + 1e-6, 1.0 - 1e-6)))
    height = data.subtree_com[problem.layout.root_body, 2]
    return (jax.nn.sigmoid((sim.upright_tilt_deg - tilt) / 2.0)
            * jax.nn.sigmoid((height - sim.upright_height_fraction * com_start_z) / 0.01))


def walk_surrogate(problem, genes, window, *, steps: int):
    """J of one genome (G,) over `steps` control steps, its gradient truncated to windows of
    `window` control steps (a traced int: one program serves every window) [m]."""
    phenotype = problem.decode(genes.astype(problem.model.opt.timestep.dtype))
    model = problem.edited_model(phenotype.lengths_m)
    step = jax.checkpoint(functools.partial(problem.episode.step, model, phenotype.controller))
    start = problem.episode.start(model, phenotype.controller, phenotype.initial)
    root = problem.layout.root_body
    com_start_z = jax.lax.stop_gradient(start.data.subtree_com[root, 2])

    def one(carry, t):
        # The state entering a window after the first is a constant for the gradient.
        cut = (t > 0) & (t % window == 0)
        carry = jax.tree_util.tree_map(
            lambda x: jnp.where(cut, jax.lax.stop_gradient(x), x), carry)
        new = step(carry)
        dx = new.data.subtree_com[root, 0] - carry.data.subtree_com[root, 0]
        return new, dx * _soft_upright(problem, new.data, com_start_z)

    _, credit = jax.lax.scan(one, start, jnp.arange(steps))
    return jnp.sum(credit)


@functools.lru_cache(maxsize=16)
def value_and_grad(problem, steps: int):
    """jit(value_and_grad(walk_surrogate)) for one episode length: f(genes, window) ->
    (J, dJ/dgenes), compiled once for every window."""
    return jax.jit(jax.value_and_grad(functools.partial(walk_surrogate, problem, steps=steps)))


def _control_steps(sim: SimConfig, seconds: float) -> int:
    return max(1, int(round(seconds / sim.control_dt_s)))


# -- the C engine's verdict -------------------------------------------------------------------

def native_walk(problem, genes) -> dict:
    """The genome (G,) replayed in the C engine (float64) on the robot.xml it makes: forward
    distance [m], time alive [s], steps, whether it walks, and its walk and walk_distance."""
    lengths = np.asarray(problem.lengths(jnp.asarray(genes)), dtype=float)
    model = mujoco.MjModel.from_xml_string(problem.robot_xml(lengths))
    _, tally = problem.native_episode(np.asarray(genes), mj_model=model)
    m = tally.metrics
    with jax.enable_x64(True):
        walk, walk_distance = np.asarray(objectives.evaluate(("walk", "walk_distance"), m,
                                                             problem.sim), float)
        walks = bool(gait.walks(m, problem.sim))
        forward = float(np.asarray(m.forward_m))
    return {"forward_m": forward, "time_alive_s": float(m.time_alive_s),
            "steps": int(m.steps), "walks": walks, "walk": float(walk),
            "walk_distance": float(walk_distance)}


# -- refine ------------------------------------------------------------------------------------

def refine(problem, genes, config: RefineConfig = RefineConfig(), *, log=print) -> dict:
    """Gradient ascent on J from `genes` (G,). Returns {"history": rows (one per step: J, the
    gradient's norm, and the C engine's replay where one ran), "start": the original's replay,
    "best": the best replayed genome that walks farther than the original (or None), "genes"}."""
    sim = problem.sim
    steps = sim.control_steps
    window = min(steps, _control_steps(sim, config.window_s))
    grad_fn = functools.partial(value_and_grad(problem, steps), window=window)
    mask = jnp.asarray(gene_mask(problem, config.morphology), jnp.float32)
    def optimizer(learning_rate):
        return optax.chain(optax.clip_by_global_norm(config.clip_norm),
                           optax.adam(learning_rate))

    learning_rate = config.learning_rate
    x = jnp.asarray(genes, jnp.float32)
    state = optimizer(learning_rate).init(x)
    start = native_walk(problem, np.asarray(genes))
    log(f"start: C engine {start['forward_m']:.3f} m in {start['time_alive_s']:.2f} s, "
        f"{'walks' if start['walks'] else 'does not walk'}")
    best, history = None, []
    top_value, top_x, replayed_top = -np.inf, x, False
    for k in range(config.steps + 1):
        t = time.perf_counter()
        value, grad = grad_fn(x)
        value = float(value)
        row = {"step": k, "surrogate_m": value, "learning_rate": learning_rate,
               "grad_norm": float(jnp.linalg.norm(grad * mask)), "seconds": 0.0}
        if value < top_value - config.backtrack * abs(top_value):
            # Overshot (the walk falls apart): back to the best genome, at half the step
            x, learning_rate = top_x, learning_rate / 2
            state = optimizer(learning_rate).init(x)
            row["backtracked"] = True
            log(f"step {k:3d}: J {value:.4f} m fell below the best {top_value:.4f} m: back to "
                f"it, learning rate {learning_rate:.3g}")
            history.append(row)
            continue
        if value > top_value:
            top_value, top_x, replayed_top = value, x, False
        if k > 0 and (k % config.replay_every == 0 or k == config.steps) and not replayed_top:
            native = native_walk(problem, np.asarray(top_x))
            replayed_top = True
            row.update({f"native_{key}": v for key, v in native.items()})
            if native["walks"] and native["forward_m"] > start["forward_m"] and (
                    best is None or native["forward_m"] > best["native"]["forward_m"]):
                best = {"step": k, "genes": np.asarray(top_x), "native": native,
                        "surrogate_m": top_value}
            log(f"step {k:3d}: J {value:.4f} m (best {top_value:.4f}), |grad| "
                f"{row['grad_norm']:.3g}; C engine, best so far: {native['forward_m']:.3f} m "
                f"in {native['time_alive_s']:.2f} s{', walks' if native['walks'] else ''}")
        if k < config.steps:
            updates, state = optimizer(learning_rate).update(-grad * mask, state, x)
            x = jnp.clip(optax.apply_updates(x, updates), 0.0, 1.0)
        row["seconds"] = time.perf_counter() - t
        history.append(row)
    return {"history": history, "start": start, "best": best, "genes": np.asarray(x)}


def gradient_report(problem, genes, windows_s=(0.05, 0.2, 0.5, 1.0, 2.0, None),
                    samples: int = 4, jitter: float = 0.01, seed: int = 0) -> list[dict]:
    """How the surrogate's gradient behaves against the truncation window: for each window
    [s] (None: the whole episode), the gradient at `samples` genomes within `jitter` (uniform,
    gene units) of `genes`: mean norm, and the spread of its direction (1 - mean cosine to the
    mean gradient: 0 when every sample points the same way)."""
    sim = problem.sim
    steps = sim.control_steps
    rng = np.random.default_rng(seed)
    points = np.clip(np.asarray(genes)[None] + rng.uniform(-jitter, jitter,
                                                           (samples, len(genes))), 0, 1)
    rows = []
    for window_s in windows_s:
        window = steps if window_s is None else min(steps, _control_steps(sim, window_s))
        grad_fn = functools.partial(value_and_grad(problem, steps), window=window)
        grads, values = [], []
        t = time.perf_counter()
        for p in points:
            value, grad = grad_fn(jnp.asarray(p, jnp.float32))
            grads.append(np.asarray(grad, float))
            values.append(float(value))
        grads = np.stack(grads)
        norms = np.linalg.norm(grads, axis=1)
        mean = grads.mean(axis=0)
        cosine = grads @ mean / np.maximum(norms * np.linalg.norm(mean), 1e-30)
        rows.append({"window_s": window * sim.control_dt_s, "surrogate_m": float(np.mean(values)),
                     "grad_norm_mean": float(norms.mean()), "grad_norm_std": float(norms.std()),
                     "direction_spread": float(1.0 - cosine.mean()),
                     "finite": bool(np.all(np.isfinite(grads))),
                     "seconds_per_gradient": (time.perf_counter() - t) / samples})
    return rows


def write_refined(folder: Path, problem, result: dict, original: dict) -> dict:
    """The refined robot as a best/-shaped folder: genome.json, robot.xml, trajectory.npz (the
    MJX episode, `write_solution`) and replay.json (the C engine's); the caller writes the
    steps (refine.json)."""
    best = result["best"]
    genes = best["genes"]
    fitness = np.asarray(problem.replay_fitness(genes, "alone"), float)
    written = problem.write_solution(folder, genes, fitness, seed=original.get("seed", 0))
    (folder / "replay.json").write_text(json.dumps({"native": best["native"]}, indent=1))
    return written
