"""Experiment A: a walking controller (eq. 1) for the PINO-like humanoid, scored by eq. 2.

Only the controller is evolved; the body is `pinojax.robots.PINO26`. The ten walking joints
(every leg joint but the hip yaw) follow eq. 1,

    d theta_i / dt = a_i sin(w t + p1_i) + b_i cos(w t + p2_i),

tracked by the saturated PD law; the other 16 joints hold their initial angles. Two gaits of
eq. 1 are registered (`GAITS`):

- `symmetric` (problem `pino_controller`, the default): the left leg's eq. 1 terms for three
  coordinates, its sway (both hip rolls, the ankle rolls opposite), its swing (the hip pitch)
  and its lift (the knee, the hip and the ankle pitch each following half of it, so that a
  bent knee raises the foot straight up); the right leg runs the same pattern half a period
  later, mirrored; the ankles keep the soles parallel to the pelvis (ankle pitch = -(hip
  pitch + knee), ankle roll = -hip roll, the rule of experiment B). Every joint then moves by a
  sum of the three coordinates, which at one shared w is again one eq. 1 sinusoid
  (`sinusoid.combine`): each of the ten joints follows eq. 1 with derived a_i, b_i, p1_i, p2_i.
  The oscillation is centred on the initial posture and faded in over `FADE_IN_S`. 13 genes.
- `paper` (problem `pino_controller_paper`): a_i, b_i, p1_i, p2_i of each of the ten joints
  and one w, 41 genes, the target integrated from the initial posture as the paper states,
  applied at once.
Why the symmetric gait is the default, with the surveys behind its ranges: experiments/PINO.md.

The default objective is `pino_walk` (eq. 2 read so that walking, not standing, earns the time
term; `pinojax.objectives.pino_walk`) over a 10-s episode; `pino` is eq. 2 as read before.

`hand_designed_gait` is a reference gait written from first principles (not by this GA), and
`compare` scores a gait over perturbed starts (pushes, floor friction), for the paper's claim
that the evolved gait is the more stable one.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax import gait, objectives, replay, rollout
from pinojax.config import MJCF_INTEGRATORS, GAConfig, RunConfig, SimConfig
from pinojax.control import sinusoid
from pinojax.ga import sanitize_fitness
from pinojax.genome import GenomeLayout, Segment
from pinojax.io import mjcf, results
from pinojax.problems.base import remembers_recent
from pinojax.robots import PINO26, Layout, Robot, pino

WALKING = len(pino.WALKING_JOINTS)

#: The paper's genome: eq. 1's four numbers for each walking joint and the shared w.
PAPER_LAYOUT = GenomeLayout((
    Segment("sin_gain_rad_s", WALKING, -1.5, 1.5, "rad/s",
            "a_i of eq. 1, per walking joint (hip roll, hip pitch, knee, ankle pitch, ankle "
            "roll; left, then right)"),
    Segment("cos_gain_rad_s", WALKING, -1.5, 1.5, "rad/s", "b_i of eq. 1"),
    Segment("sin_phase_rad", WALKING, -math.pi, math.pi, "rad", "p1_i of eq. 1"),
    Segment("cos_phase_rad", WALKING, -math.pi, math.pi, "rad", "p2_i of eq. 1"),
    Segment("frequency_rad_s", 1, math.pi, 4 * math.pi, "rad/s",
            "w of eq. 1, shared by all joints (0.5 to 2 steps of each leg per second)"),
))

#: The leg coordinates of the symmetric gait, and what each moves.
COORDINATES = ("sway", "swing", "lift")

_PHASE = (-math.pi, math.pi)
SYMMETRIC_LAYOUT = GenomeLayout((
    Segment("sway_amplitude_rad", 2, -0.12, 0.12, "rad",
            "a/w and b/w of eq. 1 for the sway: both hip rolls (the ankle rolls opposite)"),
    Segment("sway_phase_rad", 2, *_PHASE, "rad", "p1 and p2 of the sway"),
    Segment("swing_amplitude_rad", 2, -0.06, 0.06, "rad",
            "a/w and b/w for the swing of the left hip pitch (the right one half a period "
            "later)"),
    Segment("swing_phase_rad", 2, *_PHASE, "rad", "p1 and p2 of the swing"),
    Segment("lift_amplitude_rad", 2, -0.2, 0.2, "rad",
            "a/w and b/w for the lift: the left knee, the hip and ankle pitch following half "
            "of it (the right leg half a period later)"),
    Segment("lift_phase_rad", 2, *_PHASE, "rad", "p1 and p2 of the lift"),
    Segment("frequency_hz", 1, 1.75, 3.5, "Hz",
            "w / 2 pi of eq. 1, shared: steps of each leg per second"),
))

#: The symmetric genome with w limited to 1.75-2.5 Hz (experiments/PINO.md, "Turning less":
#: a slower variant of an evolved 3-Hz walker turns less than the hand march and falls less,
#: and the GA's population gathers at 3 Hz before it finds one). Measured: at 4 x 32 x 30 its
#: walkers fell more often than the full genome's, so it is an option, not the default.
SLOW_LAYOUT = GenomeLayout(tuple(
    dataclasses.replace(s, high=2.5) if s.name == "frequency_hz" else s
    for s in SYMMETRIC_LAYOUT.segments))

_JOINT = {name: k for k, name in enumerate(pino.WALKING_JOINTS)}


def _coordinate_weights() -> np.ndarray:
    """(10, 3): how far each walking joint moves per radian of sway, swing and lift of the left
    leg. The right leg's pattern is the left's half a period later, which for one sinusoid is
    the left's negated; mirrored left to right, its rolls change sign again."""
    weights = np.zeros((WALKING, len(COORDINATES)))
    for side, pitch_sign in (("l", 1.0), ("r", -1.0)):
        def row(joint, sway=0.0, swing=0.0, lift=0.0):
            weights[_JOINT[f"{side}_{joint}"]] = (sway, pitch_sign * swing, pitch_sign * lift)
        row("hip_roll", sway=1.0)
        row("ankle_roll", sway=-1.0)
        row("hip_pitch", swing=1.0, lift=-0.5)
        row("knee", lift=1.0)
        row("ankle_pitch", swing=-1.0, lift=-0.5)
    return weights


COORDINATE_WEIGHTS = _coordinate_weights()

#: Fade-in of the symmetric gait's oscillation from the initial posture [s]: measured, the
#: walkers of a C-engine survey stayed up with a fade of 1.5-3 s, but only 1 of 6 with none
#: (experiments/PINO.md).
FADE_IN_S = 2.0


def decode_paper(genes: jax.Array) -> sinusoid.SinusoidParams:
    """Eq. 1's parameters of the ten walking joints of one paper-layout genome (41,)."""
    v = PAPER_LAYOUT.decode(genes)
    return sinusoid.SinusoidParams(
        sin_gain_rad_s=v["sin_gain_rad_s"], cos_gain_rad_s=v["cos_gain_rad_s"],
        sin_phase_rad=v["sin_phase_rad"], cos_phase_rad=v["cos_phase_rad"],
        frequency_rad_s=v["frequency_rad_s"][0])


def encode_paper(params: sinusoid.SinusoidParams) -> np.ndarray:
    """The paper-layout genes (41,) of eq. 1's parameters of ten joints (the inverse of
    `decode_paper`; phases wrapped to [-pi, pi), clipped to [0, 1])."""
    values = {"sin_gain_rad_s": params.sin_gain_rad_s, "cos_gain_rad_s": params.cos_gain_rad_s,
              "sin_phase_rad": _wrap(params.sin_phase_rad),
              "cos_phase_rad": _wrap(params.cos_phase_rad),
              "frequency_rad_s": np.atleast_1d(params.frequency_rad_s)}
    return _encode(PAPER_LAYOUT, values)


def symmetric_coordinates(genes: jax.Array,
                          layout: GenomeLayout = SYMMETRIC_LAYOUT) -> sinusoid.SinusoidParams:
    """Eq. 1's parameters of the three leg coordinates (sway, swing, lift) of one symmetric
    genome (13,) (read in `layout`, a variant of the ranges of `SYMMETRIC_LAYOUT`)."""
    v = layout.decode(genes)
    w = 2 * jnp.pi * v["frequency_hz"][0]
    amplitude = jnp.stack([v[f"{c}_amplitude_rad"] for c in COORDINATES])   # (3, 2)
    phase = jnp.stack([v[f"{c}_phase_rad"] for c in COORDINATES])
    return sinusoid.SinusoidParams(
        sin_gain_rad_s=amplitude[:, 0] * w, cos_gain_rad_s=amplitude[:, 1] * w,
        sin_phase_rad=phase[:, 0], cos_phase_rad=phase[:, 1], frequency_rad_s=w)


def decode_symmetric(genes: jax.Array,
                     layout: GenomeLayout = SYMMETRIC_LAYOUT) -> sinusoid.SinusoidParams:
    """Eq. 1's parameters of the ten walking joints of one symmetric genome (13,)."""
    return sinusoid.combine(symmetric_coordinates(genes, layout), COORDINATE_WEIGHTS)


def encode_symmetric(coordinates: sinusoid.SinusoidParams,
                     layout: GenomeLayout = SYMMETRIC_LAYOUT) -> np.ndarray:
    """The symmetric genes (13,) of eq. 1's parameters of the three leg coordinates (the
    inverse of `symmetric_coordinates`; clipped to [0, 1], so to `layout`'s ranges)."""
    w = float(coordinates.frequency_rad_s)
    a, b = np.asarray(coordinates.sin_gain_rad_s) / w, np.asarray(coordinates.cos_gain_rad_s) / w
    p1, p2 = _wrap(coordinates.sin_phase_rad), _wrap(coordinates.cos_phase_rad)
    values = {"frequency_hz": [w / (2 * math.pi)]}
    for k, name in enumerate(COORDINATES):
        values[f"{name}_amplitude_rad"] = [a[k], b[k]]
        values[f"{name}_phase_rad"] = [p1[k], p2[k]]
    return _encode(layout, values)


def _wrap(phase) -> np.ndarray:
    """Phases [rad] wrapped to [-pi, pi)."""
    return (np.asarray(phase, float) + math.pi) % (2 * math.pi) - math.pi


def _encode(layout: GenomeLayout, values: dict) -> np.ndarray:
    genes = [(np.asarray(values[s.name], float) - s.low) / (s.high - s.low)
             for s in layout.segments]
    return np.clip(np.concatenate(genes), 0.0, 1.0)


@dataclasses.dataclass(frozen=True)
class Gait:
    """One form of eq. 1's controller: its genome, how genes become the ten joints' eq. 1
    parameters, and how the target follows them (`sinusoid.make`)."""

    problem: str
    layout: GenomeLayout
    decode: Callable[[jax.Array], sinusoid.SinusoidParams]
    encode: Callable[[sinusoid.SinusoidParams], np.ndarray]
    """Genes of a hand-designed gait given by its leg coordinates (`hand_designed_gait`)."""
    centred: bool
    fade_in_s: float


GAITS = {
    "symmetric": Gait("pino_controller", SYMMETRIC_LAYOUT, decode_symmetric, encode_symmetric,
                      centred=True, fade_in_s=FADE_IN_S),
    "symmetric_slow": Gait("pino_controller_slow", SLOW_LAYOUT,
                           functools.partial(decode_symmetric, layout=SLOW_LAYOUT),
                           functools.partial(encode_symmetric, layout=SLOW_LAYOUT),
                           centred=True, fade_in_s=FADE_IN_S),
    "paper": Gait("pino_controller_paper", PAPER_LAYOUT, decode_paper,
                  lambda c: encode_paper(sinusoid.combine(c, COORDINATE_WEIGHTS)),
                  centred=False, fade_in_s=0.0),
}


def oscillation(amplitude_rad, phase_rad, frequency_rad_s, term: str):
    """Eq. 1's (gain, phase) of one term whose zero-mean integral is amplitude sin(w t + phase):
    the sin term ("a") or the cos term ("b")."""
    if term == "a":  # -a/w cos(w t + p1) with p1 = phase - pi/2
        return -amplitude_rad * frequency_rad_s, phase_rad - math.pi / 2
    return amplitude_rad * frequency_rad_s, phase_rad  # b/w sin(w t + p2)


def hand_designed_gait(step_hz: float = 3.0, sway_rad: float = 0.0, stride_rad: float = 0.06,
                       lift_rad: float = 0.2, stride_phase_rad: float = math.pi / 2,
                       lift_phase_rad: float = 0.0) -> sinusoid.SinusoidParams:
    """An open-loop walking pattern written from first principles, as eq. 1's parameters of
    the three leg coordinates (`COORDINATES`); `hand_designed_params` gives its ten joints'.

    One gait period of 1 / `step_hz` s is a step of each leg; each coordinate oscillates about
    the initial posture at w = 2 pi step_hz:
    - sway: both hip rolls by `sway_rad` sin(w t) and both ankle rolls by the opposite, so the
      pelvis rocks over the right foot (a positive hip roll moves the pelvis to the robot's
      right), then the left, with the soles flat;
    - lift: the left knee bends by `lift_rad` sin(w t + `lift_phase_rad`) (0: while the
      weight is on the right foot), the hip and ankle following half of it so the foot rises;
    - stride: the left hip pitch swings by `stride_rad` sin(w t + `stride_phase_rad`) (pi/2: it
      swings forward, a falling pitch, while that foot is lifted);
    - the right leg does the same half a period later, and the ankle pitches keep both soles
      parallel to the pelvis.
    The defaults are the ones `experiments/pino_controller.py --hand-search` picks from its
    grid of 288 (a designer's small search, not this GA: the farthest unpushed walk among the
    gaits that stay up 10 s): a quick 3-Hz march of small steps without sway, 2.48 m in the
    10 s in MJX; see experiments/PINO.md.
    """
    w = 2 * math.pi * step_hz
    gains, phases = zip(*(oscillation(amplitude, phase, w, "a") for amplitude, phase in (
        (sway_rad, 0.0), (stride_rad, stride_phase_rad), (lift_rad, lift_phase_rad))))
    zeros = jnp.zeros(len(COORDINATES))
    return sinusoid.SinusoidParams(
        sin_gain_rad_s=jnp.asarray(gains), cos_gain_rad_s=zeros,
        sin_phase_rad=jnp.asarray(_wrap(phases)), cos_phase_rad=zeros,
        frequency_rad_s=jnp.asarray(w))


def hand_designed_params(**gait_settings) -> sinusoid.SinusoidParams:
    """Eq. 1's parameters of the ten walking joints of `hand_designed_gait(**gait_settings)`."""
    return sinusoid.combine(hand_designed_gait(**gait_settings), COORDINATE_WEIGHTS)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Perturbation:
    """The conditions of N episodes (a leading (N,) axis): a push and a floor friction."""

    push: rollout.Push            # (N,) pushes
    friction_scale: jax.Array     # (N,) factor on every geom's sliding friction

#: Episode objectives the C engine's replay scores (`replay.native_episode_metrics`).
NATIVE_OBJECTIVES = tuple(objectives.REGISTRY)


@dataclasses.dataclass(frozen=True, eq=False)
class PinoControllerProblem:
    """Eq. 1's controller of the PINO-like humanoid (the body fixed), scored by `objectives`."""

    sim: SimConfig
    objectives: tuple[str, ...] = ("pino_walk",)
    gait: str = "symmetric"
    """A key of `GAITS`."""
    robot: Robot = PINO26

    def __post_init__(self):
        object.__setattr__(self, "objectives", objectives.check_names(self.objectives))
        if self.gait not in GAITS:
            raise ValueError(f"unknown gait {self.gait!r}; choose one of {', '.join(GAITS)}")
        mj_model = self.robot.compile()
        layout = Layout.from_model(self.robot, mj_model)
        form = GAITS[self.gait]
        walking = np.array([pino.JOINT_NAMES.index(n) for n in pino.WALKING_JOINTS])
        posture = self.robot.spec.initial_posture_rad()
        for name, value in dict(
                mj_model=mj_model, layout=layout, model=rollout.configure(mj_model, self.sim),
                walking_index=walking, posture_rad=posture, form=form,
                controller=sinusoid.make(posture, walking, centred=form.centred,
                                         fade_in_s=form.fade_in_s, low_rad=layout.joint_low,
                                         high_rad=layout.joint_high)).items():
            object.__setattr__(self, name, value)

    @property
    def name(self) -> str:
        return self.form.problem

    @property
    def genome(self) -> GenomeLayout:
        return self.form.layout

    @property
    def pd_gains(self) -> dict:
        spec, dtype = self.robot.spec, self.model.opt.timestep.dtype
        kp, kd = spec.pd_gains()
        return dict(kp=jnp.asarray(kp, dtype), kd=jnp.asarray(kd, dtype),
                    torque_limit=jnp.asarray(spec.torque_limits_nm(), dtype))

    @property
    def hypervolume_reference(self) -> tuple[float, ...]:
        return (0.0,) * len(self.objectives)

    def decode(self, genes) -> sinusoid.SinusoidParams:
        """Eq. 1's parameters of the ten walking joints of one genome (G,)."""
        return self.form.decode(genes)

    def encode_gait(self, coordinates: sinusoid.SinusoidParams) -> np.ndarray:
        """The genes (G,) of a gait given by its leg coordinates (`hand_designed_gait`)."""
        return self.form.encode(coordinates)

    def _initial(self, count: int, dtype) -> rollout.InitialState:
        return rollout.InitialState(
            joint_angles_rad=jnp.broadcast_to(jnp.asarray(self.posture_rad, dtype),
                                              (count, len(self.posture_rad))),
            root_velocity_m_s=jnp.zeros((count, 2), dtype))

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def sample_conditions(self, key, count) -> Perturbation | None:
        """`count` random conditions: pushes as `SimConfig.push_max_m_s` says (as the biped's)
        and floor frictions scaled uniformly between `friction_scale_min` and `_max`; None
        when neither varies."""
        sim, dtype = self.sim, self.model.opt.timestep.dtype
        pushed = sim.push_max_m_s > 0
        low, high = sim.friction_scale_min, sim.friction_scale_max
        if not pushed and low == high == 1.0:
            return None
        key_push, key_friction = jax.random.split(key)
        push = (rollout.random_pushes(key_push, count, sim, dtype) if pushed
                else jax.vmap(lambda _: rollout.no_push(dtype))(jnp.arange(count)))
        return Perturbation(push=push, friction_scale=jax.random.uniform(
            key_friction, (count,), dtype, low, high))

    def evaluate(self, population, conditions: Perturbation | None = None):
        """Episode metrics (P, ...) of a population of controllers (P, G), each under its
        conditions (P,) (a push and a floor friction) if given. A gene outside [0, 1] flags
        the genome diverged."""
        dtype = self.model.opt.timestep.dtype
        outside = ~jnp.all((population >= 0) & (population <= 1), axis=-1)
        params = jax.vmap(self.decode)(population.astype(dtype))
        models, axes, push = self.model, None, None
        if conditions is not None:
            models, axes = _scaled_friction(self.model, conditions.friction_scale.astype(dtype))
            push = conditions.push
        metrics = rollout.simulate_population(
            models, axes, self.layout, self.sim, self.controller, params,
            self._initial(population.shape[0], dtype), push=push, **self.pd_gains)
        return dataclasses.replace(metrics, diverged=metrics.diverged | outside)

    def fitness(self, metrics):
        return objectives.evaluate(self.objectives, metrics, self.sim)

    def summary(self, fitness, metrics, population) -> dict:
        """Episode and gait columns of one generation (of its best genome by the first
        objective, and of the whole population)."""
        best = jnp.argmax(sanitize_fitness(fitness[:, 0]))
        walking = gait.walks(metrics, self.sim)
        return {
            "episode/time_alive_best_s": metrics.time_alive_s[best],
            "episode/time_alive_mean_s": jnp.mean(metrics.time_alive_s),
            "episode/time_walked_best_s": objectives.time_walked_s(metrics, self.sim)[best],
            "episode/forward_best_m": metrics.forward_m[best],
            "episode/steps_best": metrics.steps[best],
            "episode/foot_lift_best_m": metrics.foot_lift_max_m[best],
            "episode/energy_best_j": metrics.energy_j[best],
            "episode/head_tilt_best_deg": metrics.tilt_max_deg[best],
            "episode/fell": jnp.sum(metrics.fell),
            "episode/stalled": jnp.sum(metrics.stalled),
            "episode/diverged": jnp.sum(metrics.diverged),
            "gait/walkers": jnp.sum(walking),
            "gait/best_walks": walking[best],
            "gait/walker_distance_best_m": jnp.max(jnp.where(walking, metrics.forward_m, 0.0)),
        }

    def memory_bytes(self, count: int) -> int:
        """About twice each robot's simulation state and model (as the biped's estimate)."""
        return int(2 * count * rollout.robot_bytes(self.model))

    def fingerprint(self) -> dict:
        return {"genome": self.genome.fingerprint(), **self.robot.fingerprint(),
                "sim": self.sim.fingerprint(), "gait": self.gait,
                "centred": self.form.centred, "fade_in_s": self.form.fade_in_s}

    def program_settings(self) -> dict:
        """What shapes the traced generation step beyond the fingerprint (`program_cache`)."""
        return {"sim": dataclasses.asdict(self.sim)}

    # -- the run folder --------------------------------------------------------------------------

    @functools.cached_property
    def jit_trajectory(self):
        return remembers_recent(jax.jit(self.trajectory))

    def warm_up(self, genes) -> None:
        """Compile the recorded episode (`jit_trajectory`) by simulating `genes` (G,) once."""
        jax.block_until_ready(self.jit_trajectory.__wrapped__(jnp.asarray(genes)))

    @functools.cached_property
    def jit_evaluate(self):
        return jax.jit(self.evaluate)

    def trajectory(self, genes, steps: int | None = None):
        """Recorded episode of one controller (G,), unpushed: (record of (T, ...), metrics)."""
        dtype = self.model.opt.timestep.dtype
        initial = jax.tree_util.tree_map(lambda x: x[0], self._initial(1, dtype))
        return rollout.trajectory(self.model, self.layout, self.sim, self.controller,
                                  self.decode(genes.astype(dtype)), initial, steps=steps,
                                  **self.pd_gains)

    def native_episode(self, genes, *, mj_model: mujoco.MjModel | None = None,
                       until_stopped: bool = False, steps: int | None = None):
        """One controller (G,) in the C engine (float64; `mj_model`, e.g. a run's
        best/robot.xml, or the robot): (record of (T, ...), metrics dict), unpushed, as
        `pinojax.replay.native_episode` steps it."""
        mj_model = self.mj_model if mj_model is None else mj_model
        with jax.enable_x64(True):
            params = self.decode(jnp.asarray(genes, jnp.float64))
            kp, kd = (np.asarray(g, np.float64) for g in self.robot.spec.pd_gains())
            return replay.native_episode(
                mj_model, Layout.from_model(self.robot, mj_model), self.sim, self.controller,
                params, self.posture_rad, np.zeros(2), kp=kp, kd=kd,
                torque_limit=self.robot.spec.torque_limits_nm(), until_stopped=until_stopped,
                steps=steps)

    def describe(self, genes) -> dict:
        m = rollout.evaluate_padded(self.jit_evaluate, genes)
        return {"time_alive_s": m.time_alive_s, "distance_m": m.distance_m, "fell": m.fell,
                "stalled": m.stalled, "walks": np.asarray(gait.walks(m, self.sim)),
                "gait": gait.classify(m, self.sim)}

    def robot_xml(self) -> str:
        xml = self.robot.mjcf(None, self.robot.spec, timestep_s=self.sim.timestep_s,
                              integrator=MJCF_INTEGRATORS[self.sim.integrator],
                              name=f"{self.robot.name}")
        return mjcf.with_settings(xml, self.sim)

    replays = ("alone", "native")
    """The replays best/ is chosen by (`replay_fitness`): alone in MJX, as best/ records it,
    and in the C engine on best/robot.xml, as `show` replays it."""

    def replay_fitness(self, genes, name: str = "alone") -> np.ndarray:
        """Fitness (K,) of one genome (G,) unpushed: "alone", the MJX episode `write_solution`
        records; "native", the C engine's (float64), ended when the robot stops."""
        if name == "alone":
            _, metrics = self.jit_trajectory(jnp.asarray(genes))
            return np.asarray(objectives.evaluate(self.objectives, metrics, self.sim), float)
        if name != "native":
            raise ValueError(f"unknown replay {name!r}; choose from alone, native")
        model = mujoco.MjModel.from_xml_string(self.robot_xml())
        _, metrics = self.native_episode(genes, mj_model=model, until_stopped=True)
        with jax.enable_x64(True):
            values = objectives.evaluate(self.objectives, replay.native_episode_metrics(metrics),
                                         self.sim)
        return np.asarray(values, float)

    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """genome.json (eq. 1's decoded parameters, the eq. 2 terms and the gait of the
        recorded, unpushed episode), robot.xml and trajectory.npz of one controller."""
        genes = np.asarray(genes)
        record, metrics = self.jit_trajectory(jnp.asarray(genes))
        record = {k: np.asarray(v) for k, v in record.items()}
        episode = episode_terms(metrics, self.sim)
        episode_fitness = np.asarray(objectives.evaluate(self.objectives, metrics, self.sim))
        with jax.enable_x64(True):
            joints = self.decode(jnp.asarray(genes, jnp.float64))
        best = {
            "fitness": float(episode_fitness[0]), "objective": self.objectives[0],
            "objectives": dict(zip(self.objectives, episode_fitness.tolist())),
            "evolution_fitness": dict(zip(self.objectives,
                                          np.asarray(fitness, float).tolist())),
            "seed": seed, "gait": self.gait, "genes": genes.tolist(),
            "decoded": self.genome.to_dict(genes),
            "eq1": {"joints": list(pino.WALKING_JOINTS),
                    **{f.name: np.asarray(getattr(joints, f.name), float).tolist()
                       for f in dataclasses.fields(joints)}},
            "episode": episode,
        }
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        (folder / "robot.xml").write_text(self.robot_xml())
        np.savez_compressed(folder / "trajectory.npz", **record)
        return best

    def figures(self, out_dir: Path, history: list[dict]) -> None:
        pass

    def summary_lines(self, best: dict) -> list[str]:
        """What the command line prints of best/genome.json at the end of a run."""
        ep = best["episode"]
        return [f"best {best['objective']} {best['fitness']:.3f} (seed {best['seed']}): "
                f"{'walks' if ep['walks'] else 'does not walk'}, {ep['forward_m']:.3f} m "
                f"forward in {ep['time_alive_s']:.2f} s{', then fell' if ep['fell'] else ''}, "
                f"{ep['steps']} alternating steps, time walked {ep['time_walked_s']:.2f} s",
                f"eq. 2 terms: foot lift {ep['foot_lift_max_m'] * 1000:.1f} mm, peak power "
                f"{ep['power_max_w']:.2f} W, energy {ep['energy_j']:.2f} J, head tilt "
                f"{ep['head_tilt_max_deg']:.1f} deg"]

    def native_report(self, run_dir: Path, best_dir: str = "best") -> dict:
        """The C engine's replay of best/ (or `best_dir`, e.g. seeds/seed-1) on its robot.xml
        beside its MJX episode, written to replay.json there: how each ends, its steps, forward
        distance, eq. 2's terms and whether it walks."""
        folder = Path(run_dir) / best_dir
        best = results.load_best(run_dir, best_dir, genome=self.genome)
        model = mjcf.load_model(folder / "robot.xml")
        _, metrics = self.native_episode(np.asarray(best["genes"]), mj_model=model)
        with jax.enable_x64(True):
            native = episode_terms(replay.native_episode_metrics(metrics), self.sim)
        keys = ("time_alive_s", "forward_m", "steps", "fell", "stalled", "walks",
                "foot_lift_max_m", "power_max_w", "energy_j", "head_tilt_max_deg")
        report = {"mjx": {k: best["episode"].get(k) for k in keys},
                  "native": {k: native[k] for k in keys},
                  "settings": {"timestep_s": self.sim.timestep_s,
                               "integrator": self.sim.integrator, "native_dtype": "float64",
                               "episode_s": self.sim.episode_s}}
        (folder / results.REPLAY).write_text(json.dumps(report, indent=2))
        return report

    def write_filmstrip(self, folder: Path, path: Path, frames: int = 8) -> Path:
        """`frames` evenly spaced frames of the walked part of the episode recorded in
        `folder`/trajectory.npz, with their times, as one image at `path`."""
        from pinojax.viz import render

        npz = results.load_trajectory(Path(folder) / "trajectory.npz")
        qpos, time_s, alive = npz["qpos"], npz["time_s"], npz["alive"]
        stop = int(np.argmin(alive)) if not alive.all() else len(alive) - 1
        shown = np.unique(np.rint(np.linspace(0, stop, frames)).astype(int))
        images = render.render_trajectory(self.mj_model, qpos[shown], timestep_s=1.0, fps=1.0,
                                          width=240, height=320, distance_m=1.6,
                                          track_body="pelvis")
        return render.filmstrip(images, path, num_frames=len(shown), times_s=time_s[shown])

    def show(self, run_dir: Path, *, video: bool = True, log=print) -> dict:
        """A filmstrip (and video) of the best controller's recorded episode, and its replay in
        the C engine (best/replay.json)."""
        from pinojax.viz import render

        run_dir = Path(run_dir)
        # What is shown must be one robot: check best/ whole before drawing any of it.
        results.load_best(run_dir, genome=self.genome)
        results.load_trajectory(run_dir / "best" / "trajectory.npz")
        mjcf.load_model(run_dir / "best" / "robot.xml")
        out = {}
        try:
            out["filmstrip"] = str(self.write_filmstrip(run_dir / "best",
                                                        run_dir / results.FILMSTRIP))
            log(f"wrote {out['filmstrip']}")
            if video:
                qpos = results.load_trajectory(run_dir / "best" / "trajectory.npz")["qpos"]
                frames = render.render_trajectory(self.mj_model, qpos,
                                                  timestep_s=self.sim.control_dt_s, fps=30.0,
                                                  track_body="pelvis", distance_m=1.6)
                out["video"] = str(render.write_video(frames, run_dir / results.VIDEO))
                log(f"wrote {out['video']}")
        except render.RenderError as error:
            log(f"skipped the video and filmstrip: {error}")
        report = self.native_report(run_dir)
        for engine in ("mjx", "native"):
            e = report[engine]
            log(f"{engine:>6}: {'walks' if e['walks'] else 'does not walk'}: "
                f"{e['forward_m']:.3f} m forward in {e['time_alive_s']:.2f} s, {e['steps']} "
                f"alternating steps{', fell' if e['fell'] else ''}")
        out["replay"] = str(run_dir / "best" / results.REPLAY)
        return out

    # -- experiment A's comparison ---------------------------------------------------------------

    def perturbations(self, key, count: int, push_m_s: float, friction=(0.5, 1.5)) -> Perturbation:
        """`count` perturbed starts: a push of `push_m_s` in a random horizontal direction at a
        random time in the middle of the episode (`SimConfig`'s push window), and a floor
        friction scaled uniformly in `friction`."""
        dtype = self.model.opt.timestep.dtype
        key_push, key_friction = jax.random.split(key)
        sim = dataclasses.replace(self.sim, push_max_m_s=push_m_s)
        push = rollout.random_pushes(key_push, count, sim, dtype, fixed_size=True)
        scale = jax.random.uniform(key_friction, (count,), dtype, *friction)
        return Perturbation(push=push, friction_scale=scale)

    def compare(self, gaits: dict, perturbation: Perturbation) -> dict:
        """Episode metrics of each gait {name: genes (G,)} over every perturbed start (N,):
        {name: {metric: (N,) array}} of time walked [s], whether it fell and walked, forward
        distance [m], steps, head tilt [deg], upper-body angular-velocity integral [rad] and
        its mean over the time alive [rad/s] (a robot that falls early integrates less),
        energy [J] and the `pino` and `pino_walk` fitness."""
        count = perturbation.friction_scale.shape[0]
        out = {}
        for name, genes in gaits.items():
            batch = jnp.broadcast_to(jnp.asarray(genes, self.model.opt.timestep.dtype),
                                     (count, self.genome.size))
            m = self.jit_evaluate(batch, perturbation)
            fitness = np.asarray(objectives.evaluate(("pino", "pino_walk"), m, self.sim))
            out[name] = {"time_walked_s": np.asarray(objectives.time_walked_s(m, self.sim)),
                         "time_alive_s": np.asarray(m.time_alive_s),
                         "fell": np.asarray(m.fell),
                         "walks": np.asarray(gait.walks(m, self.sim)),
                         "forward_m": np.asarray(m.forward_m),
                         "steps": np.asarray(m.steps),
                         "head_tilt_max_deg": np.asarray(m.tilt_max_deg),
                         "angular_velocity_integral_rad": np.asarray(
                             m.angular_velocity_integral_rad),
                         "angular_velocity_mean_rad_s": np.asarray(
                             m.angular_velocity_integral_rad / m.time_alive_s),
                         "energy_j": np.asarray(m.energy_j),
                         "fitness_eq2": fitness[:, 0], "fitness_pino_walk": fitness[:, 1]}
        return out


def episode_terms(metrics, sim: SimConfig) -> dict:
    """Eq. 2's terms of one episode, with units, how it ended and its gait."""
    return {"foot_lift_max_m": float(metrics.foot_lift_max_m),
            "power_max_w": float(metrics.power_max_w), "energy_j": float(metrics.energy_j),
            "head_tilt_max_deg": float(metrics.tilt_max_deg),
            "time_alive_s": float(metrics.time_alive_s),
            "time_walked_s": float(objectives.time_walked_s(metrics, sim)),
            "distance_m": float(metrics.distance_m), "forward_m": float(metrics.forward_m),
            "steps": int(metrics.steps), "walks": bool(gait.walks(metrics, sim)),
            "fell": bool(metrics.fell), "stalled": bool(metrics.stalled),
            "diverged": bool(metrics.diverged)}


def _scaled_friction(model, scale):
    """Models (N,) whose geoms' sliding friction is scaled by `scale` (N,), and their in_axes."""
    friction = model.geom_friction[None] * jnp.stack(
        [scale, jnp.ones_like(scale), jnp.ones_like(scale)], axis=-1)[:, None, :]
    in_axes = jax.tree_util.tree_map(lambda _: None, model).tree_replace({"geom_friction": 0})
    return model.tree_replace({"geom_friction": friction}), in_axes


#: The 10-s episode of eq. 2 ("after 10 second dynamic simulation"); walking means at least
#: 0.05 m/s forward (0.5 m in the episode); every evaluation pushes each robot once by up to
#: 0.1 m/s and scales its floor friction by 0.5-1.5, the perturbations of the comparison with
#: the hand-designed gait (drawn anew each generation); pino_walk credits a second
#: of walking for every 15 cm walked forward. A robot stalls when it has
#: stayed in place for the fade-in and 0.5 s more (the biped's 0.5 s would stop every robot
#: before its gait has faded in).
SIM = SimConfig(episode_s=10.0, walk_min_speed_m_s=0.05, push_max_m_s=0.1,
                friction_scale_min=0.5, friction_scale_max=1.5,
                stall_time_s=FADE_IN_S + 0.5, walk_pace_m_s=0.15)
#: Table 1 of the paper: population 100, 300 generations, crossover 0.9, mutation 0.02.
#: Selection by tournament: eq. 2's scores lie near 800 for every robot, where fitness-
#: proportional draws barely prefer the best (experiments/PINO.md).
GA = GAConfig(population_size=100, crossover_rate=0.9, mutation_rate=0.02,
              selection="tournament")


def presets(problem: str = "pino_controller") -> dict[str, RunConfig]:
    """The named run configs of experiment A (`--preset`): paper and default are table 1 with
    the default simulation (Euler at 1 ms, 10-s episodes); quick is a few minutes on a
    laptop CPU."""
    base = RunConfig(problem=problem, objectives=("pino_walk",), ga=GA, sim=SIM)
    return {
        "paper": dataclasses.replace(base, preset="paper"),
        "default": dataclasses.replace(base, preset="default"),
        "quick": dataclasses.replace(
            base, ga=dataclasses.replace(GA, population_size=24), generations=8,
            checkpoint_every=2, preset="quick"),
    }


@functools.lru_cache(maxsize=8)
def problem_for(sim: SimConfig, objective_names: tuple[str, ...] = ("pino_walk",),
                gait_name: str = "symmetric") -> PinoControllerProblem:
    return PinoControllerProblem(sim, tuple(objective_names), gait_name)


def make(config) -> PinoControllerProblem:
    """The symmetric-gait problem of a `RunConfig`: its simulation setting and objectives."""
    return problem_for(config.sim, tuple(config.objectives), "symmetric")


def make_slow(config) -> PinoControllerProblem:
    """The symmetric-gait problem with w limited to 1.75-2.5 Hz (`SLOW_LAYOUT`)."""
    return problem_for(config.sim, tuple(config.objectives), "symmetric_slow")


def make_paper(config) -> PinoControllerProblem:
    """The paper-layout problem (41 genes, eq. 1 integrated from the posture, no fade-in)."""
    return problem_for(config.sim, tuple(config.objectives), "paper")
