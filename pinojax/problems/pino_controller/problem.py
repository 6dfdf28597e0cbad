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
term; `pinojax.problems.objectives.pino_walk`) over a 10-s episode; `pino` is eq. 2 as read before.

`hand_designed_gait` is a reference gait written from first principles (not by this GA), and
`compare` scores a gait over perturbed starts (pushes, floor friction), for the paper's claim
that the evolved gait is the more stable one.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from pinojax.config import GAConfig, RunConfig
from pinojax.control import sinusoid
from pinojax.engine import gait, rollout
from pinojax.engine.conditions import Perturbation
from pinojax.engine.sim_config import SimConfig
from pinojax.genome import GenomeLayout
from pinojax.problems import objectives
from pinojax.problems.robot import RobotProblem
from pinojax.problems.robot_show import COMPARED
from pinojax.problems.pino_controller.gaits import FADE_IN_S, GAITS
from pinojax.robots import PINO26, Robot, pino


#: Episode objectives the C engine's replay scores (`replay.native_episode`): all.
NATIVE_OBJECTIVES = RobotProblem.native_objectives


@dataclasses.dataclass(frozen=True, eq=False)
class PinoControllerProblem(RobotProblem):
    """Eq. 1's controller of the PINO-like humanoid (the body fixed), scored by `objectives`."""

    sim: SimConfig
    objectives: tuple[str, ...] = ("pino_walk",)
    gait: str = "symmetric"
    """A key of `GAITS`."""
    robot: Robot = PINO26
    distance_metric = "forward_m"  # eq. 2 counts the walk forward
    replay_keys = (*COMPARED, "forward_m", "foot_lift_max_m", "power_max_w", "energy_j",
                   "head_tilt_max_deg")
    view_distance_m = 1.6
    push_test_episode_s = 10.0  # eq. 2's episode

    def __post_init__(self):
        if self.gait not in GAITS:
            raise ValueError(f"unknown gait {self.gait!r}; choose one of {', '.join(GAITS)}")
        self._build_robot()
        form = GAITS[self.gait]
        walking = np.array([pino.JOINT_NAMES.index(n) for n in pino.WALKING_JOINTS])
        posture = self.robot.spec.initial_posture_rad()
        self._derive(walking_index=walking, posture_rad=posture, form=form,
                     controller=sinusoid.make(posture, walking, centred=form.centred,
                                              fade_in_s=form.fade_in_s,
                                              low_rad=self.layout.joint_low,
                                              high_rad=self.layout.joint_high))

    @property
    def name(self) -> str:
        return self.form.problem

    @property
    def genome(self) -> GenomeLayout:
        return self.form.layout

    @property
    def pd_gains(self) -> dict:
        """The servos' gains, one per joint, as NumPy arrays of the model's dtype (constants
        of every program that reads them)."""
        spec, dtype = self.robot.spec, self.dtype
        kp, kd = spec.pd_gains()
        return dict(kp=np.asarray(kp, dtype), kd=np.asarray(kd, dtype),
                    torque_limit=np.asarray(spec.torque_limits_nm(), dtype))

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

    def controller_fingerprint(self) -> dict:
        return {"gait": self.gait, "centred": self.form.centred,
                "fade_in_s": self.form.fade_in_s}

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def population_inputs(self, population):
        """The episodes of a population of controllers (P, G): the one body (`evaluate` sets
        each episode's floor), from the initial posture."""
        params = jax.vmap(self.decode)(population)
        return self.model, None, params, self._initial(population.shape[0], self.dtype)

    def task_summary(self, metrics, best, population) -> dict:
        """Eq. 2's terms of the best genome: time walked [s], forward distance [m], foot lift
        [m], energy [J] and head tilt [deg]."""
        return {
            "episode/time_walked_best_s": objectives.time_walked_s(metrics, self.sim)[best],
            "episode/forward_best_m": metrics.forward_m[best],
            "episode/foot_lift_best_m": metrics.foot_lift_max_m[best],
            "episode/energy_best_j": metrics.energy_j[best],
            "episode/head_tilt_best_deg": metrics.tilt_max_deg[best],
        }

    # -- one controller ------------------------------------------------------------------------

    def controller_inputs(self, genes):
        """One controller's (G,) eq. 1 parameters and the initial posture (of the genes'
        dtype: float64 in the C engine's replay)."""
        initial = jax.tree_util.tree_map(lambda x: x[0], self._initial(1, genes.dtype))
        return self.decode(genes), initial

    @property
    def native_pd_gains(self) -> dict:
        """The servos' gains in float64, for the C engine's episode."""
        kp, kd = (np.asarray(g, np.float64) for g in self.robot.spec.pd_gains())
        return dict(kp=kp, kd=kd, torque_limit=self.robot.spec.torque_limits_nm())

    def episode_record(self, metrics, fitness) -> dict:
        """genome.json's `episode`: the robot tasks' record (`RobotSolution.episode_record`)
        and eq. 2's terms by their names: time walked [s] and head tilt [deg]."""
        return {**super().episode_record(metrics, fitness),
                "time_walked_s": float(objectives.time_walked_s(metrics, self.sim)),
                "head_tilt_max_deg": float(metrics.tilt_max_deg)}

    def solution_fields(self, genes) -> dict:
        """genome.json's `gait` and `eq1`: eq. 1's decoded parameters of the ten joints."""
        with jax.enable_x64(True):
            joints = self.decode(jnp.asarray(genes, jnp.float64))
        return {"gait": self.gait,
                "eq1": {"joints": list(pino.WALKING_JOINTS),
                        **{f.name: np.asarray(getattr(joints, f.name), float).tolist()
                           for f in dataclasses.fields(joints)}}}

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
                             objectives.turning_rate_rad_s(m, self.sim)),
                         "energy_j": np.asarray(m.energy_j),
                         "fitness_eq2": fitness[:, 0], "fitness_pino_walk": fitness[:, 1]}
        return out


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
