"""The interface between the evolution loop and what it evolves.

A problem owns everything task-specific: what the genes mean, how a population is evaluated
and scored, which history columns a generation adds, what a run folder keeps of the best
genome, and how it is shown. The loop (`pinojax.evolve`), the runner, the run folder
(`pinojax.io.results`) and the command line call only these members. Shapes: P genomes,
G genes, K objectives; the traced methods are called inside the jitted generation step.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Protocol

import jax
import numpy as np

from pinojax.genome import GenomeLayout


class Problem(Protocol):
    name: str
    """The registered name (config.json's `problem`)."""
    genome: GenomeLayout
    """What the G genes in [0, 1] mean."""
    objectives: tuple[str, ...]
    """The K objective names, in the order of the fitness columns."""
    hypervolume_reference: tuple[float, ...]
    """(K,) the point the history's hypervolume of a multi-objective run is measured from:
    every solution worth counting is better than it in each objective."""

    def describe(self, genes) -> dict:
        """Columns of pareto.csv for genomes (F, G) of a Pareto front (host side): {name: (F,)}
        of what a user compares them by (decoded body, how the episode ended, ...)."""

    def sample_conditions(self, key: jax.Array, count: int) -> Any:
        """Random conditions of one evaluation of `count` genomes (a pytree with a leading
        (count,) axis, e.g. the biped's pushes), or None for a deterministic evaluation."""

    def evaluate(self, population: jax.Array, conditions: Any) -> Any:
        """Metrics (a pytree with a leading (P,) axis) of a population (P, G)."""

    def fitness(self, metrics: Any) -> jax.Array:
        """Fitness (P, K), higher is better; a quarantined genome gets -inf."""

    def summary(self, fitness: jax.Array, metrics: Any, population: jax.Array) -> dict:
        """The problem's history columns of one evaluated generation: {name: scalar}."""

    def memory_bytes(self, count: int) -> int:
        """Estimated device memory [bytes] of evaluating `count` genomes at once (checked
        against the device before a run compiles)."""

    def fingerprint(self) -> dict:
        """JSON-able settings a checkpoint must share to be resumed by this problem."""

    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """Write one genome (the best of a seed) into `folder` (genome.json at least);
        `fitness` (K,) is its score in evolution. Returns what genome.json holds."""

    # Optional: summary_lines(best: dict) -> list[str], what the command line prints of
    # best/genome.json when a run ends (without it, the best score); front_summary(rows) -> str,
    # what it adds to its line on a multi-objective run's front (pareto.csv's rows);
    # front_kept and front_label, the names of pareto.csv columns (of `describe`): the members
    # whose boolean `front_kept` is true are also written to front/member-<i>/ (the first of
    # them to `front_kept_end` too), and `front_label` labels the points of figures/pareto.png.

    # Optional: program_settings() -> dict, JSON-able, of everything beyond `fingerprint()`,
    # `objectives` and the input shapes that shapes the traced generation step (the simulation's
    # compaction, say). With it, the traced step is stored and reused by later runs of the same
    # setting (`pinojax.program_cache`); without it, every run traces the step anew.

    # Optional: `replays` (names, the first being the episode `write_solution` records) and
    # replay_fitness(genes (G,), replay) -> (K,) the fitness of one genome in that replay (e.g.
    # alone and unpushed, or in another engine). With them, best/ is chosen among several
    # candidates by the worse of their replays (`pinojax.io.results.write_results`).

    # Optional, for --algorithm map_elites (`pinojax.ga.map_elites`): descriptors(population)
    # -> (P, 2), traced, where each genome sits on the map, in the units of
    # `descriptor_bounds` ((low, high), (low, high)), named by `descriptor_names`; and
    # solved(metrics) -> (P,) bool, traced, whether each genome's episode did what the task
    # asks (the history then counts the cells whose genome did, map/solved_cells).

    def figures(self, out_dir: Path, history: list[dict]) -> None:
        """Problem-specific figures of a finished run (the fitness plot is generic)."""

    def show(self, run_dir: Path, *, video: bool, log: Callable) -> dict:
        """`python -m pinojax show RUN`: what the problem shows of a finished run."""

    # Optional: `warm_up(genes)` compiles (and may run once on `genes`, one genome (G,)) the
    # programs the results phase will use, e.g. the recorded episode of `replay_fitness`. The
    # runner calls it in a background thread while the generation step compiles, so that on a
    # CPU of two cores the two compiles share the machine instead of following each other.


def remembers_recent(fn: Callable[[jax.Array], Any], size: int = 16
                     ) -> Callable[[jax.Array], Any]:
    """`fn(genes)` that returns a result again when called with the same genes (same values,
    shape and dtype) as one of its last `size` calls: choosing best/ replays its candidates'
    episodes, then writing best/ records the chosen one's, and this simulates it once."""
    recent: dict = {}

    def call(genes):
        array = np.asarray(genes)
        key = (array.dtype.str, array.shape, array.tobytes())
        if key in recent:
            recent[key] = recent.pop(key)  # now the most recent
        else:
            recent[key] = fn(genes)
            if len(recent) > size:
                del recent[next(iter(recent))]
        return recent[key]

    call.__wrapped__ = fn
    return call
