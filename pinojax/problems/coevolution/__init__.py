"""Experiment B, the paper's co-evolution: the biped's body and its neural-oscillator controller.

`problem` holds the genome, the decoding and the `Problem` the evolution loop runs;
`show` draws and replays a finished run's best robot (video, filmstrip, joint plot, the C
engine's replay).
"""

from pinojax.problems.coevolution.problem import (LAYOUT, NATIVE_OBJECTIVES, PAPER_BODY_LAYOUT,
                                                  PAPER_BODY_M, CoevolutionProblem,
                                                  PaperBodyProblem, Phenotype, decode,
                                                  hip_pitch_for, make, make_paper_body,
                                                  problem_for, replay_genome)

__all__ = ["LAYOUT", "NATIVE_OBJECTIVES", "PAPER_BODY_LAYOUT", "PAPER_BODY_M",
           "CoevolutionProblem", "PaperBodyProblem", "Phenotype", "decode", "hip_pitch_for",
           "make", "make_paper_body", "problem_for", "replay_genome"]
