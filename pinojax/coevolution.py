"""The paper's co-evolution problem (experiment B): genes -> biped body, controller, start.

`CoevolutionProblem` ties together the genome layout, the robot, its morphology edit, the
walking controller and the rollout, and exposes `evaluate(population) -> metrics` for the GA.
The evolution loop (`pinojax.evolve`) only sees that function.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from pinojax import morphology, rollout
from pinojax.config import SimConfig
from pinojax.control import cpg_walker
from pinojax.genome import GenomeLayout, Segment
from pinojax.robots import BIPED10, Layout, Robot, biped10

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


def decode(genes: jax.Array, spec: biped10.Biped10Spec = biped10.DEFAULT_SPEC) -> Phenotype:
    """The phenotype of one genome (G,)."""
    v = {k: (x[0] if x.shape[-1] == 1 else x) for k, x in LAYOUT.decode(genes).items()}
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
class CoevolutionProblem:
    """The biped co-evolution task: a nominal model, its layout and the rollout settings."""

    sim: SimConfig
    robot: Robot = BIPED10

    def __post_init__(self):
        mj_model = self.robot.compile()
        object.__setattr__(self, "mj_model", mj_model)
        object.__setattr__(self, "layout", Layout.from_model(self.robot, mj_model))
        object.__setattr__(self, "index", morphology.MorphologyIndex.from_model(mj_model))
        object.__setattr__(self, "model", rollout.configure(mj_model, self.sim))
        object.__setattr__(self, "controller",
                           cpg_walker.make(self.layout.joint_low, self.layout.joint_high))

    @property
    def genome(self) -> GenomeLayout:
        return LAYOUT

    @property
    def pd_gains(self) -> dict:
        spec = self.robot.spec
        return dict(kp=spec.kp_nm_per_rad, kd=spec.kd_nms_per_rad,
                    torque_limit=spec.torque_limit_nm)

    def lengths(self, genes: jax.Array) -> jax.Array:
        """(upper body, thigh, shank) lengths [m] of one genome (G,)."""
        return decode(genes).lengths_m

    def random_pushes(self, key: jax.Array, count: int) -> rollout.Push:
        """`count` pushes (leading (count,) axis) drawn as `SimConfig.push_max_m_s` says."""
        sim, dtype = self.sim, self.model.opt.timestep.dtype
        key_time, key_angle, key_size = jax.random.split(key, 3)
        episode_s = sim.control_steps * sim.control_dt_s
        time_s = episode_s * jax.random.uniform(
            key_time, (count,), dtype, sim.push_earliest_fraction, sim.push_latest_fraction)
        angle = jax.random.uniform(key_angle, (count,), dtype, 0.0, 2 * jnp.pi)
        size = sim.push_max_m_s * jnp.sqrt(jax.random.uniform(key_size, (count,), dtype))
        velocity = size[:, None] * jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=-1)
        return rollout.Push(time_s=time_s, velocity_m_s=velocity)

    def evaluate(self, population: jax.Array,
                 pushes: rollout.Push | None = None) -> rollout.EpisodeMetrics:
        """Episode metrics (P, ...) of a population (P, G): one batched MJX rollout, each robot
        pushed as `pushes` (P,) says (none if None)."""
        phenotype = jax.vmap(decode)(population.astype(self.model.opt.timestep.dtype))
        with jax.named_scope("build_models"):
            models, in_axes = morphology.build_models(self.model, self.index, phenotype.lengths_m,
                                                      self.robot.spec)
        return rollout.simulate_population(models, in_axes, self.layout, self.sim,
                                           self.controller, phenotype.controller,
                                           phenotype.initial, push=pushes, **self.pd_gains)

    @functools.cached_property
    def jit_trajectory(self):
        """`trajectory` jitted once per problem (full episode)."""
        return jax.jit(self.trajectory)

    def trajectory(self, genes: jax.Array, steps: int | None = None):
        """Recorded episode of one genome (G,): (record dict of (T, ...), metrics)."""
        phenotype = decode(genes.astype(self.model.opt.timestep.dtype))
        model = morphology.edit_model(self.model, self.index, phenotype.lengths_m,
                                      self.robot.spec)
        return rollout.trajectory(model, self.layout, self.sim, self.controller,
                                  phenotype.controller, phenotype.initial, steps=steps,
                                  **self.pd_gains)
