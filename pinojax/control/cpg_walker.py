"""The paper's walking controller for the biped (fig. 5): oscillators -> joint targets.

Wiring (joints numbered as in `pinojax.robots.biped10`):
- Eight Matsuoka neurons, four per leg, ordered [Hf, He, Kf, Ke] for the left leg then the
  right: hip flexor/extensor, knee flexor/extensor.
- Eq. 6 about a neutral posture: hip pitch target = hip_0 - p_hip (y_Hf - y_He) (flexion swings
  the leg forward, which is a negative pitch here); knee target = knee_0 + p_knee (y_Kf - y_Ke),
  clipped to the knee's 0..pi/2. The neutral posture (hip_0, knee_0) is the genome's initial
  posture; the paper's eq. 6 is the case hip_0 = knee_0 = 0.
- Roll joints 1, 5, 6, 10 follow one shared sine oscillator (frontal sway): both hip rolls get
  A sin(2 pi f t + phi), both ankle rolls the opposite, so the feet stay level.
- The same oscillator paces the legs: sin(2 pi f t) is an input of strength `sway_drive` to the
  hip neurons (+ to the left flexor and the right extensor, - to the other two), so the leg
  rhythm entrains to the sway and phi sets where in the stride the body sways. Without it the
  network's own frequency would have to match f to a few hundredths of a hertz for the stepping
  to stay in step with the sway over an episode; with drives of 1..4, 96-100 % of random
  networks lock to a drive of 0.8-2.5 Hz (without: 24 % are within 0.34 Hz by chance).
- Start-up: the oscillation (pitch and roll) is faded in linearly over `ramp_s` seconds, so the
  first target is the initial posture and the controller does not kick the robot at t = 0
  (without it the first target differed from the initial posture by a median 0.66 rad).
- Feet parallel to the ground (the paper's rule): ankle pitch = -(hip pitch + knee) and ankle
  roll = -hip roll keep a foot parallel to the pelvis. A foot in the air is levelled in the world
  frame instead, by also subtracting the measured pelvis pitch and roll (an IMU); the blend is
  linear in the foot's load, full levelling when unloaded and none from half the body weight up,
  so that a loaded foot keeps pushing the body back upright through its ankle.
- Feedback (FB_k in eq. 3): each neuron gets its joint's measured angle [rad] times a gain, and
  its leg's foot normal force divided by the robot's weight times another gain. Gains are per
  neuron type (Hf, He, Kf, Ke), shared by both legs.
- Connection weights: one 4x4 intra-leg matrix (zero diagonal) shared by both legs, and one
  weight per neuron type coupling it to the same neuron of the other leg.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from pinojax.control import matsuoka
from pinojax.control.base import Controller, Observation

NEURONS_PER_LEG = 4
#: Sign of the sway oscillator's input to each neuron, [Hf, He, Kf, Ke] left then right.
_DRIVE = (1.0, -1.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0)
#: Neurons whose joint is the hip pitch (True) or the knee (False), in [Hf, He, Kf, Ke] order.
_IS_HIP = np.array([True, True, False, False])  # numpy: importing must not start JAX
#: Foot load (fraction of the robot's weight) from which a foot is no longer levelled in the
#: world frame.
STANCE_LOAD = 0.5


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CPGWalkerParams:
    """Everything the walking controller of one genome needs (traced arrays)."""

    intra_leg_weights: jax.Array   # (4, 4), diagonal ignored
    inter_leg_weights: jax.Array   # (4,)
    time_constant_s: jax.Array     # T
    adaptation_time_constant_s: jax.Array  # T'
    beta: jax.Array
    tonic_input: jax.Array         # U0
    slope: jax.Array               # tau of eq. 5
    hip_gain_rad: jax.Array        # p_k of eq. 6 for the hip pitch
    knee_gain_rad: jax.Array       # p_k of eq. 6 for the knee
    angle_feedback: jax.Array      # (4,) per neuron type [1/rad]
    force_feedback: jax.Array      # (4,) per neuron type, per unit body weight
    roll_amplitude_rad: jax.Array
    roll_frequency_hz: jax.Array
    roll_phase_rad: jax.Array
    sway_drive: jax.Array             # strength of the sway oscillator's input to the hips
    neutral_hip_pitch_rad: jax.Array  # hip_0, both legs
    neutral_knee_rad: jax.Array       # knee_0, both legs
    ramp_s: jax.Array                 # fade-in time of the oscillation [s]

    def network(self) -> matsuoka.MatsuokaParams:
        """The 8-neuron Matsuoka parameters implied by the symmetric weights."""
        intra = self.intra_leg_weights * (1.0 - jnp.eye(NEURONS_PER_LEG))
        inter = jnp.diag(self.inter_leg_weights)
        weights = jnp.block([[intra, inter], [inter, intra]])
        return matsuoka.MatsuokaParams(
            weights=weights, time_constant_s=self.time_constant_s,
            adaptation_time_constant_s=self.adaptation_time_constant_s, beta=self.beta,
            tonic_input=self.tonic_input, slope=self.slope)


def init(params: CPGWalkerParams) -> matsuoka.MatsuokaState:
    """Initial neuron state: the left flexors and right extensors start slightly ahead."""
    del params
    bias = 0.1 * jnp.array([1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0])
    return matsuoka.init(bias)


def foot_parallel_targets(hip_roll, hip_pitch, knee, pelvis_roll=0.0, pelvis_pitch=0.0):
    """Joint targets (..., 5) of one leg whose foot is parallel to the ground when the pelvis
    has the given roll and pitch [rad] (zero: parallel to the pelvis)."""
    return jnp.stack([hip_roll, hip_pitch, knee, -(hip_pitch + knee) - pelvis_pitch,
                      -hip_roll - pelvis_roll], axis=-1)


def step(params: CPGWalkerParams, state: matsuoka.MatsuokaState, obs: Observation,
         dt_s: float, joint_low, joint_high):
    """One control update: returns (new state, target joint angles (10,) [rad])."""
    # Feedback: each neuron sees its own joint angle and its own foot's load.
    legs = obs.joint_angles_rad.reshape(2, 5)
    angle_of_neuron = jnp.where(_IS_HIP[None], legs[:, 1:2], legs[:, 2:3])  # (2, 4)
    feedback = (params.angle_feedback[None] * angle_of_neuron
                + params.force_feedback[None] * obs.foot_force_per_weight[:, None])
    sway = 2 * jnp.pi * params.roll_frequency_hz * obs.time_s
    # Built at trace time in the feedback's dtype: a float64 module-level array here was
    # cached by JAX as float32 after a float32 trace and broke a later float64 one.
    drive = params.sway_drive * jnp.sin(sway) * jnp.asarray(_DRIVE, feedback.dtype)
    network = params.network()
    state = matsuoka.step(network, state, feedback.reshape(-1) + drive, dt_s)
    y = matsuoka.output(network, state).reshape(2, NEURONS_PER_LEG)

    # Eq. 6 about the neutral posture, and the shared sine, faded in over ramp_s.
    fade = jnp.clip(obs.time_s / params.ramp_s, 0.0, 1.0)
    hip_pitch = jnp.clip(params.neutral_hip_pitch_rad - fade * params.hip_gain_rad
                         * (y[:, 0] - y[:, 1]), joint_low[1], joint_high[1])
    knee = jnp.clip(params.neutral_knee_rad + fade * params.knee_gain_rad * (y[:, 2] - y[:, 3]),
                    joint_low[2], joint_high[2])
    roll = fade * params.roll_amplitude_rad * jnp.sin(sway + params.roll_phase_rad)

    # Swing feet levelled in the world frame, loaded feet parallel to the pelvis.
    swing = jnp.clip(1.0 - obs.foot_force_per_weight / STANCE_LOAD, 0.0, 1.0)  # (2,)
    targets = foot_parallel_targets(jnp.stack([roll, roll]), hip_pitch, knee,
                                    swing * obs.trunk_roll_rad, swing * obs.trunk_pitch_rad)
    return state, jnp.clip(targets.reshape(-1), joint_low, joint_high)


def make(joint_low, joint_high) -> Controller:
    """The walking controller for a robot with these joint limits (10,) [rad]."""
    joint_low, joint_high = jnp.asarray(joint_low), jnp.asarray(joint_high)
    return Controller(
        init=init,
        step=lambda p, s, o, dt: step(p, s, o, dt, joint_low, joint_high))
