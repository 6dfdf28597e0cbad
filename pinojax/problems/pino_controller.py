"""Experiment A: a walking controller (eq. 1) for the PINO-like humanoid, scored by eq. 2.

Only the controller is evolved; the body is `pinojax.robots.PINO26`. The ten walking joints
(every leg joint but the hip yaw) follow the integral of eq. 1 from the initial posture,

    d theta_i / dt = a_i sin(w t + p1_i) + b_i cos(w t + p2_i),

tracked by the saturated PD law; the other 16 joints hold their initial angles under the same
law. The default objective is `pino` (eq. 2, `pinojax.objectives.pino`) over a 10 s episode.

`hand_designed_params` is a reference gait written from first principles (not by this GA), and
`compare` scores a gait over perturbed starts (pushes, floor friction), for the paper's claim
that the evolved gait is the more stable one.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from pinojax import objectives, rollout
from pinojax.config import MJCF_INTEGRATORS, SimConfig
from pinojax.control import sinusoid
from pinojax.genome import GenomeLayout, Segment
from pinojax.io import mjcf, results
from pinojax.problems.base import remembers_recent
from pinojax.robots import PINO26, Layout, Robot, pino

WALKING = len(pino.WALKING_JOINTS)
LAYOUT = GenomeLayout((
    Segment("sin_gain_rad_s", WALKING, -1.5, 1.5, "rad/s",
            "a_i of eq. 1, per walking joint (hip roll, hip pitch, knee, ankle pitch, ankle "
            "roll; left, then right)"),
    Segment("cos_gain_rad_s", WALKING, -1.5, 1.5, "rad/s", "b_i of eq. 1"),
    Segment("sin_phase_rad", WALKING, -math.pi, math.pi, "rad", "p1_i of eq. 1"),
    Segment("cos_phase_rad", WALKING, -math.pi, math.pi, "rad", "p2_i of eq. 1"),
    Segment("frequency_rad_s", 1, math.pi, 4 * math.pi, "rad/s",
            "w of eq. 1, shared by all joints (0.5 to 2 steps of each leg per second)"),
))

#: The paper's 10 s episode (eq. 2 is evaluated "after 10 second dynamic simulation").
EPISODE_S = 10.0


def decode(genes: jax.Array) -> sinusoid.SinusoidParams:
    """Eq. 1's parameters of one genome (G,)."""
    v = LAYOUT.decode(genes)
    return sinusoid.SinusoidParams(
        sin_gain_rad_s=v["sin_gain_rad_s"], cos_gain_rad_s=v["cos_gain_rad_s"],
        sin_phase_rad=v["sin_phase_rad"], cos_phase_rad=v["cos_phase_rad"],
        frequency_rad_s=v["frequency_rad_s"][0])


def encode(params: sinusoid.SinusoidParams) -> np.ndarray:
    """The genes (G,) of eq. 1's parameters (the inverse of `decode`, clipped to [0, 1])."""
    values = {"sin_gain_rad_s": params.sin_gain_rad_s, "cos_gain_rad_s": params.cos_gain_rad_s,
              "sin_phase_rad": params.sin_phase_rad, "cos_phase_rad": params.cos_phase_rad,
              "frequency_rad_s": np.atleast_1d(params.frequency_rad_s)}
    genes = [(np.asarray(values[s.name], float) - s.low) / (s.high - s.low)
             for s in LAYOUT.segments]
    return np.clip(np.concatenate(genes), 0.0, 1.0)


def oscillation(amplitude_rad, phase_rad, frequency_rad_s, term: str):
    """Eq. 1's (gain, phase) of one term that moves a joint by amplitude (sin(w t + phase) -
    sin(phase)) from its initial angle: the sin term ("a") or the cos term ("b")."""
    if term == "a":  # a/w (cos p1 - cos(w t + p1)) with p1 = phase - pi/2
        return -amplitude_rad * frequency_rad_s, phase_rad - math.pi / 2
    return amplitude_rad * frequency_rad_s, phase_rad  # b/w (sin(w t + p2) - sin p2)


def hand_designed_params(step_hz: float = 1.5, sway_rad: float = 0.04,
                         stride_rad: float = 0.0, knee_rad: float = 0.05,
                         stride_phase_rad: float = 3 * math.pi / 2) -> sinusoid.SinusoidParams:
    """An open-loop walking pattern written from first principles, in eq. 1's form.

    One gait period of 1 / `step_hz` s is a step of each leg; every joint oscillates about its
    initial angle at w = 2 pi step_hz:
    - lateral sway: both hip rolls by `sway_rad` and both ankle rolls by the opposite, so the
      pelvis rocks over one foot, then the other, with the soles flat;
    - stride: the hip pitches swing in antiphase by `stride_rad`, `stride_phase_rad` behind the
      sway (a quarter period: a leg swings while the weight is on the other foot);
    - bend: the knees bend and stretch by `knee_rad` a quarter period ahead of their hip, so the
      swinging leg is the shorter one;
    - the ankle pitches cancel hip and knee (ankle = -(hip + knee) about the initial posture),
      so each sole stays parallel to the floor: the hip part in eq. 1's sin term, the knee part
      in its cos term.
    The defaults were picked by a small documented search over these five numbers
    (`experiments/pino_controller.py --hand-search`, 108 gaits in the C engine), not by the GA:
    the only gait of that grid that stays up for the whole 10 s and moves forward (0.21 m) is a
    quick sway-and-bend shuffle at 1.5 Hz; every stride of the hip pitches of 0.08 rad tipped
    this robot within 3.5 s and those of 0.04 rad that stay up move 6 mm at most, so the best
    hand design takes no stride.
    """
    w = 2 * math.pi * step_hz
    a, p1 = np.zeros(WALKING), np.zeros(WALKING)
    b, p2 = np.zeros(WALKING), np.zeros(WALKING)
    index = {name: k for k, name in enumerate(pino.WALKING_JOINTS)}
    for side, offset in (("l", 0.0), ("r", math.pi)):
        def joint(name):
            return index[f"{side}_{name}"]
        hip_phase = stride_phase_rad + offset
        knee_phase = hip_phase + math.pi / 2
        a[joint("hip_roll")], p1[joint("hip_roll")] = oscillation(sway_rad, 0.0, w, "a")
        a[joint("ankle_roll")], p1[joint("ankle_roll")] = oscillation(-sway_rad, 0.0, w, "a")
        a[joint("hip_pitch")], p1[joint("hip_pitch")] = oscillation(stride_rad, hip_phase, w, "a")
        b[joint("knee")], p2[joint("knee")] = oscillation(knee_rad, knee_phase, w, "b")
        a[joint("ankle_pitch")], p1[joint("ankle_pitch")] = oscillation(-stride_rad, hip_phase,
                                                                        w, "a")
        b[joint("ankle_pitch")], p2[joint("ankle_pitch")] = oscillation(-knee_rad, knee_phase,
                                                                        w, "b")
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi  # noqa: E731 (the genes' range)
    return sinusoid.SinusoidParams(
        sin_gain_rad_s=jnp.asarray(a), cos_gain_rad_s=jnp.asarray(b),
        sin_phase_rad=jnp.asarray(wrap(p1)), cos_phase_rad=jnp.asarray(wrap(p2)),
        frequency_rad_s=jnp.asarray(w))


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """A perturbed start of `PinoControllerProblem.compare`: a push and a floor friction."""

    push: rollout.Push            # (N,) pushes
    friction_scale: jax.Array     # (N,) factor on every geom's sliding friction


@dataclasses.dataclass(frozen=True, eq=False)
class PinoControllerProblem:
    """Eq. 1's controller of the PINO-like humanoid (the body fixed), scored by `objectives`."""

    sim: SimConfig
    objectives: tuple[str, ...] = ("pino",)
    robot: Robot = PINO26
    name = "pino_controller"
    genome = LAYOUT

    def __post_init__(self):
        object.__setattr__(self, "objectives", objectives.check_names(self.objectives))
        mj_model = self.robot.compile()
        spec = self.robot.spec
        walking = np.array([pino.JOINT_NAMES.index(n) for n in pino.WALKING_JOINTS])
        object.__setattr__(self, "mj_model", mj_model)
        object.__setattr__(self, "layout", Layout.from_model(self.robot, mj_model))
        object.__setattr__(self, "model", rollout.configure(mj_model, self.sim))
        object.__setattr__(self, "walking_index", walking)
        object.__setattr__(self, "posture_rad", spec.initial_posture_rad())
        object.__setattr__(self, "controller",
                           sinusoid.make(self.posture_rad, walking))

    @property
    def pd_gains(self) -> dict:
        spec, dtype = self.robot.spec, self.model.opt.timestep.dtype
        kp, kd = spec.pd_gains()
        return dict(kp=jnp.asarray(kp, dtype), kd=jnp.asarray(kd, dtype),
                    torque_limit=jnp.asarray(spec.torque_limits_nm(), dtype))

    @property
    def hypervolume_reference(self) -> tuple[float, ...]:
        return (0.0,) * len(self.objectives)

    def decode(self, genes):
        return decode(genes)

    def _initial(self, count: int, dtype) -> rollout.InitialState:
        return rollout.InitialState(
            joint_angles_rad=jnp.broadcast_to(jnp.asarray(self.posture_rad, dtype),
                                              (count, len(self.posture_rad))),
            root_velocity_m_s=jnp.zeros((count, 2), dtype))

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def sample_conditions(self, key, count):
        """`count` random pushes as `SimConfig.push_max_m_s` says (as the biped's), or None."""
        sim, dtype = self.sim, self.model.opt.timestep.dtype
        if not sim.push_max_m_s > 0:
            return None
        return rollout.random_pushes(key, count, sim, dtype)

    def evaluate(self, population, pushes=None, friction_scale=None):
        """Episode metrics (P, ...) of a population of controllers (P, G); optionally pushed
        and on a floor of scaled friction (P,). A gene outside [0, 1] flags the genome
        diverged."""
        dtype = self.model.opt.timestep.dtype
        outside = ~jnp.all((population >= 0) & (population <= 1), axis=-1)
        params = jax.vmap(decode)(population.astype(dtype))
        models, axes = self.model, None
        if friction_scale is not None:
            models, axes = _scaled_friction(self.model, friction_scale.astype(dtype))
        metrics = rollout.simulate_population(
            models, axes, self.layout, self.sim, self.controller, params,
            self._initial(population.shape[0], dtype), push=pushes, **self.pd_gains)
        return dataclasses.replace(metrics, diverged=metrics.diverged | outside)

    def fitness(self, metrics):
        return objectives.evaluate(self.objectives, metrics, self.sim)

    def summary(self, fitness, metrics, population) -> dict:
        best = jnp.argmax(jnp.where(jnp.isfinite(fitness[:, 0]), fitness[:, 0], -jnp.inf))
        return {
            "episode/time_alive_best_s": metrics.time_alive_s[best],
            "episode/time_alive_mean_s": jnp.mean(metrics.time_alive_s),
            "episode/distance_best_m": metrics.distance_m[best],
            "episode/foot_lift_best_m": metrics.foot_lift_max_m[best],
            "episode/energy_best_j": metrics.energy_j[best],
            "episode/head_tilt_best_deg": metrics.tilt_max_deg[best],
            "episode/fell": jnp.sum(metrics.fell),
            "episode/stalled": jnp.sum(metrics.stalled),
            "episode/diverged": jnp.sum(metrics.diverged),
        }

    def memory_bytes(self, count: int) -> int:
        """About twice each robot's simulation state and model (as the biped's estimate)."""
        return int(2 * count * rollout.robot_bytes(self.model))

    def fingerprint(self) -> dict:
        return {"genome": self.genome.fingerprint(), **self.robot.fingerprint(),
                "sim": self.sim.fingerprint()}

    def program_settings(self) -> dict:
        """What shapes the traced generation step beyond the fingerprint (`program_cache`)."""
        return {"sim": dataclasses.asdict(self.sim)}

    # -- the run folder --------------------------------------------------------------------------

    @functools.cached_property
    def jit_trajectory(self):
        return remembers_recent(jax.jit(self.trajectory))

    @functools.cached_property
    def jit_evaluate(self):
        return jax.jit(self.evaluate)

    def trajectory(self, genes, steps: int | None = None):
        """Recorded episode of one controller (G,), unpushed: (record of (T, ...), metrics)."""
        dtype = self.model.opt.timestep.dtype
        initial = jax.tree_util.tree_map(lambda x: x[0], self._initial(1, dtype))
        return rollout.trajectory(self.model, self.layout, self.sim, self.controller,
                                  decode(genes.astype(dtype)), initial, steps=steps,
                                  **self.pd_gains)

    def describe(self, genes) -> dict:
        m = rollout.evaluate_padded(self.jit_evaluate, genes)
        return {"time_alive_s": m.time_alive_s, "distance_m": m.distance_m, "fell": m.fell,
                "stalled": m.stalled}

    def robot_xml(self) -> str:
        xml = self.robot.mjcf(None, self.robot.spec, timestep_s=self.sim.timestep_s,
                              integrator=MJCF_INTEGRATORS[self.sim.integrator],
                              name=f"{self.robot.name}")
        return mjcf.with_settings(xml, self.sim)

    replays = ("alone",)
    """The replays best/ is chosen by (`replay_fitness`)."""

    def replay_fitness(self, genes, name: str = "alone") -> np.ndarray:
        """Fitness (K,) of one genome (G,) in the episode `write_solution` records: simulated
        alone and unpushed."""
        if name != "alone":
            raise ValueError(f"unknown replay {name!r}; choose from alone")
        _, metrics = self.jit_trajectory(jnp.asarray(genes))
        return np.asarray(objectives.evaluate(self.objectives, metrics, self.sim), dtype=float)

    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """genome.json (eq. 1's decoded parameters, the eq. 2 terms of the recorded, unpushed
        episode), robot.xml and trajectory.npz of one controller."""
        genes = np.asarray(genes)
        record, metrics = self.jit_trajectory(jnp.asarray(genes))
        record = {k: np.asarray(v) for k, v in record.items()}
        episode = episode_terms(metrics)
        episode_fitness = np.asarray(objectives.evaluate(self.objectives, metrics, self.sim))
        best = {
            "fitness": float(episode_fitness[0]), "objective": self.objectives[0],
            "objectives": dict(zip(self.objectives, episode_fitness.tolist())),
            "evolution_fitness": dict(zip(self.objectives,
                                          np.asarray(fitness, float).tolist())),
            "seed": seed, "genes": genes.tolist(), "decoded": self.genome.to_dict(genes),
            "episode": episode,
        }
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        (folder / "robot.xml").write_text(self.robot_xml())
        np.savez_compressed(folder / "trajectory.npz", **record)
        return best

    def figures(self, out_dir: Path, history: list[dict]) -> None:
        pass

    def show(self, run_dir: Path, *, video: bool = True, log=print) -> dict:
        """A video and filmstrip of the best controller's recorded episode."""
        from pinojax.viz import render

        run_dir = Path(run_dir)
        with np.load(run_dir / "best" / "trajectory.npz") as npz:
            qpos, time_s, alive = npz["qpos"], npz["time_s"], npz["alive"]
        out = {}
        try:
            stop = int(np.argmin(alive)) if not alive.all() else len(alive) - 1
            shown = np.unique(np.rint(np.linspace(0, stop, 8)).astype(int))
            frames = render.render_trajectory(self.mj_model, qpos[shown], timestep_s=1.0, fps=1.0,
                                              width=240, height=320, distance_m=1.6,
                                              track_body="pelvis")
            out["filmstrip"] = str(render.filmstrip(frames, run_dir / results.FILMSTRIP,
                                                    num_frames=len(shown), times_s=time_s[shown]))
            log(f"wrote {out['filmstrip']}")
            if video:
                frames = render.render_trajectory(self.mj_model, qpos, timestep_s=self.sim.control_dt_s,
                                                  fps=30.0, track_body="pelvis", distance_m=1.6)
                out["video"] = str(render.write_video(frames, run_dir / results.VIDEO))
                log(f"wrote {out['video']}")
        except render.RenderError as error:
            log(f"skipped the video and filmstrip: {error}")
        return out

    # -- experiment A's comparison ---------------------------------------------------------------

    def perturbations(self, key, count: int, push_m_s: float, friction=(0.5, 1.5)):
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
        {name: {metric: (N,) array}} of time walked [s], distance [m], head tilt [deg],
        upper-body angular-velocity integral [rad], energy [J] and the eq. 2 fitness."""
        count = perturbation.friction_scale.shape[0]
        out = {}
        for name, genes in gaits.items():
            batch = jnp.broadcast_to(jnp.asarray(genes, self.model.opt.timestep.dtype),
                                     (count, self.genome.size))
            m = self.jit_evaluate(batch, perturbation.push, perturbation.friction_scale)
            fitness = np.asarray(objectives.evaluate(("pino",), m, self.sim))[:, 0]
            out[name] = {"time_walked_s": np.asarray(m.time_alive_s),
                         "fell": np.asarray(m.fell),
                         "distance_m": np.asarray(m.distance_m),
                         "head_tilt_max_deg": np.asarray(m.tilt_max_deg),
                         "angular_velocity_integral_rad": np.asarray(
                             m.angular_velocity_integral_rad),
                         "energy_j": np.asarray(m.energy_j), "fitness_eq2": fitness}
        return out


def episode_terms(metrics) -> dict:
    """Eq. 2's terms of one episode, with units, and how it ended."""
    return {"foot_lift_max_m": float(metrics.foot_lift_max_m),
            "power_max_w": float(metrics.power_max_w), "energy_j": float(metrics.energy_j),
            "head_tilt_max_deg": float(metrics.tilt_max_deg),
            "time_walked_s": float(metrics.time_alive_s),
            "distance_m": float(metrics.distance_m), "fell": bool(metrics.fell),
            "stalled": bool(metrics.stalled), "diverged": bool(metrics.diverged)}


def _scaled_friction(model, scale):
    """Models (N,) whose geoms' sliding friction is scaled by `scale` (N,), and their in_axes."""
    friction = model.geom_friction[None] * jnp.stack(
        [scale, jnp.ones_like(scale), jnp.ones_like(scale)], axis=-1)[:, None, :]
    in_axes = jax.tree_util.tree_map(lambda _: None, model).tree_replace({"geom_friction": 0})
    return model.tree_replace({"geom_friction": friction}), in_axes


@functools.lru_cache(maxsize=4)
def problem_for(sim: SimConfig, objective_names: tuple[str, ...] = ("pino",)):
    return PinoControllerProblem(sim, tuple(objective_names))


def make(config) -> PinoControllerProblem:
    """The problem of a `RunConfig`: its simulation setting and objectives
    (experiments/pino_controller.py sets the paper's: eq. 2 over 10 s)."""
    return problem_for(config.sim, tuple(config.objectives))
