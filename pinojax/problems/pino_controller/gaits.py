"""Eq. 1's gaits for the PINO-like humanoid: the genomes, how genes become the ten walking joints'
sinusoids, and the hand-designed reference gait.

Each of the ten walking joints (every leg joint but the hip yaw) follows eq. 1,

    d theta_i / dt = a_i sin(w t + p1_i) + b_i cos(w t + p2_i).

`GAITS` names the forms of it a problem can evolve: `symmetric` (13 genes: three leg
coordinates, the right leg half a period after the left), `symmetric_slow` (the same with w
limited to 1.75-2.5 Hz) and `paper` (41 genes: a_i, b_i, p1_i, p2_i of each joint and one w).
Why the symmetric gait is the default: experiments/PINO.md.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from pinojax.control import sinusoid
from pinojax.genome import GenomeLayout, Segment
from pinojax.robots import pino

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


