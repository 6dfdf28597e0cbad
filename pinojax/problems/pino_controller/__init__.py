"""Experiment A: a walking controller (eq. 1) for the PINO-like humanoid, scored by eq. 2.

`gaits` holds eq. 1's genomes, their decoding and the hand-designed reference gait;
`problem` the `Problem` the evolution loop runs (the 10-s episode, the perturbed evaluations,
the run folder, the comparison over perturbed starts) and experiment A's presets.
"""

from pinojax.problems.pino_controller.gaits import (COORDINATE_WEIGHTS, COORDINATES, FADE_IN_S,
                                                    GAITS, PAPER_LAYOUT, SLOW_LAYOUT,
                                                    SYMMETRIC_LAYOUT, WALKING, Gait,
                                                    decode_paper, decode_symmetric,
                                                    encode_paper, encode_symmetric,
                                                    hand_designed_gait, hand_designed_params,
                                                    oscillation, symmetric_coordinates)
from pinojax.problems.pino_controller.problem import (GA, NATIVE_OBJECTIVES, SIM, Perturbation,
                                                      PinoControllerProblem,
                                                      make, make_paper, make_slow, presets,
                                                      problem_for)

__all__ = ["COORDINATE_WEIGHTS", "COORDINATES", "FADE_IN_S", "GA", "GAITS", "NATIVE_OBJECTIVES",
           "PAPER_LAYOUT", "SIM", "SLOW_LAYOUT", "SYMMETRIC_LAYOUT", "WALKING", "Gait",
           "Perturbation", "PinoControllerProblem", "decode_paper", "decode_symmetric",
           "encode_paper", "encode_symmetric", "hand_designed_gait",
           "hand_designed_params", "make", "make_paper", "make_slow", "oscillation", "presets",
           "problem_for", "symmetric_coordinates"]
