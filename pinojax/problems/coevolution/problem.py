"""The paper's co-evolution problem (experiment B): genes -> biped body, controller, start.

`CoevolutionProblem` ties the genome layout, the robot, its morphology edit and the walking
controller to the shared robot problem (`pinojax.problems.robot.RobotProblem`: the batched MJX
rollout, the objectives, the replays and best/'s files): a genome decodes to a body (one edit
of the nominal model), a controller and a start; the history gains gait and morphology columns.
"""

from __future__ import annotations

import dataclasses
import functools
import copy
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax.control import cpg_walker
from pinojax.engine import morphology, replay, rollout
from pinojax.engine.sim_config import SimConfig
from pinojax.genome import GenomeLayout, Segment
from pinojax.problems.coevolution.body_map import BodyMap
from pinojax.problems.robot import RobotProblem
from pinojax.robots import BIPED10, Layout, Robot, biped10

#: Objectives the C engine's replay can score (`pinojax.engine.replay.native_episode`).
NATIVE_OBJECTIVES = ("walk", "distance", "movability", "forward")

LAYOUT = GenomeLayout((
    Segment("thigh_m", 1, 0.04, 0.24, "m", "thigh length (both legs)"),
    Segment("shank_m", 1, 0.04, 0.24, "m",
            "shank length (both legs); upper body = 1.074 - 2 (thigh + shank)"),
    Segment("intra_leg_weights", 12, 0.0, 4.0, "-",
            "w_ij among Hf, He, Kf, Ke of one leg (off-diagonal, row-major), both legs"),
    Segment("inter_leg_weights", 4, 0.0, 3.0, "-",
            "w between the same neuron of the two legs (Hf, He, Kf, Ke)"),
    Segment("time_constant_s", 1, 0.03, 0.1, "s", "T, inner-state time constant (eq. 3)"),
    Segment("adaptation_ratio", 1, 2.0, 6.0, "-",
            "T'/T, adaptation time constant (eq. 4) over T"),
    Segment("beta", 1, 2.5, 5.0, "-", "self-inhibition strength (eq. 3)"),
    Segment("tonic_input", 1, 1.0, 3.0, "-", "U0, constant input (eq. 3)"),
    Segment("slope", 1, 2.0, 10.0, "-", "tau, sigmoid slope (eq. 5)"),
    Segment("hip_gain_rad", 1, 0.0, 0.6, "rad", "p_k of eq. 6 for the hip pitch"),
    Segment("knee_gain_rad", 1, 0.0, 0.6, "rad", "p_k of eq. 6 for the knee"),
    Segment("angle_feedback", 4, -1.0, 1.0, "1/rad", "joint-angle feedback gain per neuron type"),
    Segment("force_feedback", 4, -2.0, 2.0, "-", "foot-force feedback gain per neuron type"),
    Segment("roll_amplitude_rad", 1, 0.0, 0.2, "rad", "sway oscillator amplitude (joints 1, 5, 6, 10)"),
    Segment("roll_frequency_hz", 1, 0.5, 2.5, "Hz", "sway oscillator frequency"),
    Segment("roll_phase_rad", 1, -math.pi, math.pi, "rad",
            "phase of the sway ahead of the oscillator's drive to the hip neurons"),
    Segment("sway_drive", 1, 0.0, 3.0, "-", "input of the sway oscillator to the hip neurons"),
    Segment("ramp_s", 1, 0.3, 2.0, "s", "fade-in time of the oscillation from the initial posture"),
    Segment("initial_knee_rad", 1, 0.0, 0.4, "rad", "initial (and neutral) knee angle, both legs"),
    Segment("initial_hip_ahead_m", 1, -0.01, 0.025, "m",
            "initial (and neutral) posture: hips this far ahead of the ankles (sets the hip pitch)"),
    Segment("initial_vx_m_s", 1, 0.0, 0.15, "m/s", "initial forward velocity v_x"),
    Segment("initial_vy_m_s", 1, -0.05, 0.05, "m/s", "initial lateral velocity v_y"),
))

#: The best body of the paper (section 5): upper body, thigh and shank [m].
PAPER_BODY_M = (0.667, 0.1309, 0.0726)

#: `LAYOUT` with the body held at the paper's: the thigh and shank genes decode to one value
#: each (a range of one point), so the controller and the start alone evolve.
PAPER_BODY_LAYOUT = GenomeLayout(tuple(
    dataclasses.replace(s, low=PAPER_BODY_M[k], high=PAPER_BODY_M[k],
                        description=f"{s.name[:-2]} length, held at the paper's {PAPER_BODY_M[k]} m")
    if (k := {"thigh_m": 1, "shank_m": 2}.get(s.name)) else s
    for s in LAYOUT.segments))

_OFF_DIAGONAL = np.array([(i, j) for i in range(4) for j in range(4) if i != j])


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Phenotype:
    """What one genome decodes to (add a leading (P,) axis for a population)."""

    lengths_m: jax.Array               # (3,) upper body, thigh, shank
    controller: cpg_walker.CPGWalkerParams
    initial: rollout.InitialState


def hip_pitch_for(hip_ahead_m, thigh_m, shank_m, knee_rad):
    """Hip pitch [rad] that puts the hip `hip_ahead_m` ahead of the ankle (horizontally) for a
    knee bent by `knee_rad`, with the foot flat and the pelvis level.

    The ankle lies thigh sin(h) + shank sin(h + k) behind the hip (a positive pitch swings the
    leg back), which is R sin(h + phi) with R, phi from the knee angle; solved in closed form.
    The upper body stands on the hips, so this places the centre of mass over the foot.
    """
    a = thigh_m + shank_m * jnp.cos(knee_rad)
    b = shank_m * jnp.sin(knee_rad)
    reach = jnp.sqrt(a**2 + b**2)
    return jnp.arcsin(jnp.clip(hip_ahead_m / reach, -1.0, 1.0)) - jnp.arctan2(b, a)


def decode(genes: jax.Array, spec: biped10.Biped10Spec,
           layout: GenomeLayout = LAYOUT) -> Phenotype:
    """The phenotype of one genome (G,) of `layout` for the robot described by `spec`."""
    v = {k: (x[0] if x.shape[-1] == 1 else x) for k, x in layout.decode(genes).items()}
    thigh, shank = v["thigh_m"], v["shank_m"]
    lengths = jnp.stack([spec.total_length_m - 2 * (thigh + shank), thigh, shank])
    intra = jnp.zeros((4, 4), genes.dtype).at[_OFF_DIAGONAL[:, 0], _OFF_DIAGONAL[:, 1]].set(
        v["intra_leg_weights"])
    controller = cpg_walker.CPGWalkerParams(
        intra_leg_weights=intra, inter_leg_weights=v["inter_leg_weights"],
        time_constant_s=v["time_constant_s"],
        adaptation_time_constant_s=v["adaptation_ratio"] * v["time_constant_s"], beta=v["beta"],
        tonic_input=v["tonic_input"], slope=v["slope"], hip_gain_rad=v["hip_gain_rad"],
        knee_gain_rad=v["knee_gain_rad"], angle_feedback=v["angle_feedback"],
        force_feedback=v["force_feedback"], roll_amplitude_rad=v["roll_amplitude_rad"],
        roll_frequency_hz=v["roll_frequency_hz"], roll_phase_rad=v["roll_phase_rad"],
        sway_drive=v["sway_drive"],
        neutral_hip_pitch_rad=hip_pitch_for(v["initial_hip_ahead_m"], thigh, shank,
                                            v["initial_knee_rad"]),
        neutral_knee_rad=v["initial_knee_rad"],
        ramp_s=v["ramp_s"])
    # Both legs start in the same posture, so both soles rest flat on the floor.
    hip, knee = controller.neutral_hip_pitch_rad, controller.neutral_knee_rad
    joints = jnp.tile(cpg_walker.foot_parallel_targets(jnp.zeros_like(hip), hip, knee), 2)
    velocity = jnp.stack([v["initial_vx_m_s"], v["initial_vy_m_s"]])
    return Phenotype(lengths_m=lengths, controller=controller,
                     initial=rollout.InitialState(joint_angles_rad=joints,
                                                  root_velocity_m_s=velocity))


@dataclasses.dataclass(frozen=True, eq=False)
class CoevolutionProblem(BodyMap, RobotProblem):
    """The biped co-evolution task: model, layout, rollout settings, body map (`body_map`)."""

    sim: SimConfig
    objectives: tuple[str, ...] = ("walk",)
    robot: Robot = BIPED10
    name = "coevolution"
    genome = LAYOUT
    native_objectives = NATIVE_OBJECTIVES
    varies_friction = False  # its conditions are pushes alone

    def __post_init__(self):
        self._build_robot()
        self._derive(controller=cpg_walker.make(self.layout.joint_low, self.layout.joint_high))

    @property
    def pd_gains(self) -> dict:
        spec = self.robot.spec
        return dict(kp=spec.kp_nm_per_rad, kd=spec.kd_nms_per_rad,
                    torque_limit=spec.torque_limit_nm)

    def decode(self, genes: jax.Array) -> Phenotype:
        """The phenotype of one genome (G,)."""
        return decode(genes, self.robot.spec, self.genome)

    def lengths(self, genes: jax.Array) -> jax.Array:
        """(upper body, thigh, shank) lengths [m] of one genome (G,)."""
        return self.decode(genes).lengths_m

    def edited_model(self, lengths: jax.Array):
        """The nominal MJX model with one genome's lengths (3,) [m]."""
        return morphology.edit_model(
            self.model, self.robot.edit_fields(self.model, self.index, lengths))

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def population_inputs(self, population: jax.Array):
        """The episodes of a population (P, G): one body per genome (the per-genome edit of the
        nominal model), its controller and starting state (`evaluate` adds the conditions)."""
        phenotype = jax.vmap(self.decode)(population)
        with jax.named_scope("build_models"):
            edit = functools.partial(self.robot.edit_fields, self.model, self.index)
            models, in_axes = morphology.build_models(self.model, edit, phenotype.lengths_m)
        return models, in_axes, phenotype.controller, phenotype.initial

    def task_summary(self, metrics: rollout.EpisodeMetrics, best, population) -> dict:
        """The best genome's distance [m] and the morphology columns: the best and the mean
        length [m] of each link."""
        lengths = jax.vmap(self.lengths)(population)
        out = {"episode/distance_best_m": metrics.distance_m[best]}
        for k, name in enumerate(self.robot.length_names):
            out[f"morphology/{name}_best_m"] = lengths[best, k]
            out[f"morphology/{name}_mean_m"] = jnp.mean(lengths[:, k])
        return out

    # -- one genome ------------------------------------------------------------------------------

    def genome_inputs(self, genes: jax.Array):
        """One genome's (G,) body, controller and starting state."""
        phenotype = self.decode(genes)
        return (self.edited_model(phenotype.lengths_m), phenotype.controller,
                phenotype.initial)

    def controller_inputs(self, genes: jax.Array):
        """One genome's (G,) controller and starting state."""
        phenotype = self.decode(genes)
        return phenotype.controller, phenotype.initial

    def native_episode(self, genes, **options):
        """One genome (G,) in the C engine, float64: `replay_genome` under this problem's
        simulation setting."""
        return replay_genome(genes, self.sim, problem=self, **options)

    def figures(self, out_dir: Path, history: list[dict]) -> None:
        """figures/morphology.png: the best and mean link lengths per generation (seed 0)."""
        from pinojax.viz import plots

        names = self.robot.length_names
        seed0 = [r for r in history if r["seed"] == 0]
        if not seed0:
            return
        generations = np.array([r["generation"] for r in seed0])
        best = np.array([[r[f"morphology/{n}_best_m"] for n in names] for r in seed0])
        mean = np.array([[r[f"morphology/{n}_mean_m"] for n in names] for r in seed0])
        plots.plot_morphology(generations, best, names, Path(out_dir) / "figures" /
                              "morphology.png", mean_lengths=mean)

    def show(self, run_dir: Path, *, video: bool = True, log=print) -> dict:
        """Video, filmstrip, joint plot and C-engine replay of the best robot
        (`pinojax.problems.coevolution.show`)."""
        from pinojax.problems.coevolution import show

        return show.show(run_dir, video=video, log=log)


def problem_for(sim: SimConfig, objectives: tuple[str, ...] = ("walk",)) -> CoevolutionProblem:
    """The co-evolution problem of a simulation setting (shared, so compiles are shared)."""
    return _shared(CoevolutionProblem, sim, tuple(objectives))


_shared = functools.lru_cache(maxsize=8)(lambda kind, sim, objectives: kind(sim, objectives))


def make(config) -> CoevolutionProblem:
    """The problem of a `RunConfig` (its simulation setting and objectives)."""
    return problem_for(config.sim, tuple(config.objectives))


@dataclasses.dataclass(frozen=True, eq=False)
class PaperBodyProblem(CoevolutionProblem):
    """The co-evolution's controller and start evolved alone on the paper's best body
    (`PAPER_BODY_M`): does it walk with this controller, against the bodies co-evolved?"""

    name = "coevolution_paper_body"
    genome = PAPER_BODY_LAYOUT


def make_paper_body(config) -> PaperBodyProblem:
    """The paper's-body problem of a `RunConfig` (its simulation setting and objectives)."""
    return _shared(PaperBodyProblem, config.sim, tuple(config.objectives))


def replay_genome(genes, sim, *, mj_model: mujoco.MjModel | None = None,
                  steps: int | None = None, until_stopped: bool = False,
                  tolerance: float | None = None, problem: CoevolutionProblem | None = None,
                  push: rollout.Push | None = None, slope_rad: float = 0.0,
                  friction_scale: float = 1.0, mass_scale=None, floor_elevation=None):
    """One genome (G,) simulated in the C engine, float64: (record of (T, ...), the episode's
    tally, whose `metrics` are its `EpisodeMetrics`).

    The model is `mj_model` (e.g. a run's best/robot.xml) or, if None, the robot compiled with
    the genome's lengths. The controller and PD gains are the co-evolution problem's, so this
    is the MJX rollout with the physics swapped. `steps` control steps (default: the episode).
    `tolerance` overrides the model's solver tolerance (a converged reference wants a small one).
    `problem` decodes the genome (default: the co-evolution's, `problem_for(sim)`); `push`
    shoves the robot once, as in the rollout, `slope_rad` tilts the floor, `friction_scale`
    scales its friction, `mass_scale` (nbody,) the links' masses and `floor_elevation`
    (nrow * ncol,) shapes a rough floor (`pinojax.engine.replay.native_episode`).
    See `pinojax.engine.replay.native_episode` for the record and the metrics.
    """
    problem = problem_for(sim) if problem is None else problem  # built outside the x64 context
    pushed = None if push is None else (float(np.asarray(push.time_s)),
                                        tuple(np.asarray(push.velocity_m_s, float).tolist()))
    masses = None if mass_scale is None else tuple(np.asarray(mass_scale, float).tolist())
    rough = None if floor_elevation is None else np.asarray(floor_elevation, float).tobytes()
    key = (problem.name, pushed, float(slope_rad), float(friction_scale), masses, rough,
           *_replay_key(genes, sim, mj_model, steps, tolerance))
    full = sim.control_steps if steps is None else steps
    for stopped in ((until_stopped,) if until_stopped else (False, True)):
        hit = _RECENT_REPLAYS.get((key, stopped))
        # An episode ended "until stopped" that never stopped is the full episode.
        if hit is not None and (stopped == until_stopped or len(hit[0]["time_s"]) == full):
            return copy.deepcopy(hit)
    with jax.enable_x64(True):
        phenotype = problem.decode(jnp.asarray(genes, dtype=jnp.float64))
        if mj_model is None:
            mj_model = problem.robot.compile(tuple(np.asarray(phenotype.lengths_m).tolist()),
                                             rough_floor_m=sim.rough_max_m)
        elif tolerance is not None:
            mj_model = copy.deepcopy(mj_model)  # leave the caller's model as it was
        if tolerance is not None:
            mj_model.opt.tolerance = tolerance
        layout = Layout.from_model(problem.robot, mj_model)
        result = replay.native_episode(
            mj_model, layout, sim, problem.controller, phenotype.controller,
            np.asarray(phenotype.initial.joint_angles_rad),
            np.asarray(phenotype.initial.root_velocity_m_s), steps=steps,
            until_stopped=until_stopped, push=push, slope_rad=slope_rad,
            friction_scale=friction_scale, mass_scale=mass_scale,
            floor_elevation=floor_elevation, **problem.pd_gains)
    _RECENT_REPLAYS[(key, until_stopped)] = copy.deepcopy(result)
    while len(_RECENT_REPLAYS) > 4:
        del _RECENT_REPLAYS[next(iter(_RECENT_REPLAYS))]
    return result


#: The last few C-engine episodes (`replay_genome`), by genome, model, settings and length:
#: choosing best/ replays the chosen robot, and `show` then replays it again for its report.
_RECENT_REPLAYS: dict = {}


def _replay_key(genes, sim, mj_model, steps, tolerance):
    """What determines a C-engine episode: the genes, the settings, the model's compiled
    bytes (None: the robot compiled from the genes), the steps and the solver tolerance."""
    model = b"" if mj_model is None else _model_bytes(mj_model)
    return (np.asarray(genes, np.float64).tobytes(), sim, model, steps, tolerance)


def _model_bytes(mj_model: mujoco.MjModel) -> bytes:
    buffer = np.zeros(mujoco.mj_sizeModel(mj_model), np.uint8)
    mujoco.mj_saveModel(mj_model, None, buffer)
    return buffer.tobytes()
