"""The interface between the evolution loop and what it evolves.

A problem owns everything task-specific: what the genes mean, how a population is evaluated
and scored, which history columns a generation adds, what a run folder keeps of the best
genome, and how it is shown. The loop (`pinojax.evolve`), the runner, the run folder
(`pinojax.io.results`) and the command line call only the members of `Problem`, the base
class every problem derives from. Shapes: P genomes,
G genes, K objectives; the traced methods are called inside the jitted generation step.
"""

from __future__ import annotations

import abc
import json
from pathlib import Path
from typing import Any, Callable

import jax
import numpy as np

from pinojax.genome import GenomeLayout


class Problem(abc.ABC):
    """The base of every problem: the members the loop, the run folder and the command line call,
    with defaults where a problem may have nothing to say (EvoTorch's `Problem`, Brax's `Env`).
    A subclass sets `name`, `genome`, `objectives` and `hypervolume_reference` and writes
    `evaluate`, `fitness` and `write_solution`; it overrides the rest where it has more to say.
    """

    name: str
    """The registered name (config.json's `problem`)."""
    genome: GenomeLayout
    """What the G genes in [0, 1] mean."""
    objectives: tuple[str, ...]
    """The K objective names, in the order of the fitness columns."""
    hypervolume_reference: tuple[float, ...]
    """(K,) the point the history's hypervolume of a multi-objective run is measured from:
    every solution worth counting is better than it in each objective."""
    front_kept: str | None = None
    """pareto.csv's boolean column (of `describe`) whose true members are also written to
    front/member-<i>/; None: none are."""
    front_kept_end: str = "first_kept"
    """The folder under front/ that also holds the first of the `front_kept` members."""
    front_label: str | None = None
    """pareto.csv's column (of `describe`) that labels the points of figures/pareto.png."""

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def sample_conditions(self, key: jax.Array, count: int) -> Any:
        """Random conditions of one evaluation of `count` genomes (a pytree with a leading
        (count,) axis, e.g. a robot's pushes), or None (the default) for a deterministic one."""
        return None

    @abc.abstractmethod
    def evaluate(self, population: jax.Array, conditions: Any) -> Any:
        """Metrics (a pytree with a leading (P,) axis) of a population (P, G)."""

    @abc.abstractmethod
    def fitness(self, metrics: Any) -> jax.Array:
        """Fitness (P, K), higher is better; a quarantined genome gets -inf."""

    def summary(self, fitness: jax.Array, metrics: Any, population: jax.Array) -> dict:
        """The problem's history columns of one evaluated generation: {name: scalar}; none by
        default (the loop writes the fitness columns)."""
        return {}

    # -- what the runner and the program cache ask -----------------------------------------------

    def memory_bytes(self, count: int) -> int:
        """Estimated device memory [bytes] of evaluating `count` genomes at once (checked
        against the device before a run compiles); by default 16 bytes a gene."""
        return 16 * count * self.genome.size

    def fingerprint(self) -> dict:
        """JSON-able settings a checkpoint must share to be resumed by this problem."""
        return {"genome": self.genome.fingerprint()}

    def program_settings(self) -> dict | None:
        """JSON-able, everything beyond `fingerprint()`, `objectives` and the input shapes that
        shapes the traced generation step (a simulation's compaction, say). With it, the traced
        step is stored and reused by later runs of the same setting (`pinojax.program_cache`);
        None (the default): every run traces the step anew."""
        return None

    # -- the run folder and the command line ---------------------------------------------------

    def describe(self, genes) -> dict:
        """Columns of pareto.csv for genomes (F, G) of a Pareto front (host side): {name: (F,)}
        of what a user compares them by (decoded body, how the episode ended, ...); none by
        default."""
        return {}

    @abc.abstractmethod
    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """Write one genome (the best of a seed) into `folder` (genome.json at least);
        `fitness` (K,) is its score in evolution. Returns what genome.json holds."""

    def summary_lines(self, best: dict) -> list[str]:
        """What the command line prints of best/genome.json when a run ends: the best score."""
        return [f"best {best['objective']} {best['fitness']:.6g} (seed {best['seed']})"]

    def front_summary(self, rows: list[dict]) -> str:
        """What the command line and the front's figure add to their line on a multi-objective
        run's final front (pareto.csv's `rows`); nothing by default."""
        return ""

    # -- the map of --algorithm map_elites (`pinojax.ga.map_elites`) ---------------------------

    descriptor_bounds: tuple[tuple[float, float], ...] | None = None
    """((low, high), (low, high)): the range of each of the two descriptors of `descriptors`,
    which the map's grid spans; None (the default): the problem gives no descriptors."""
    descriptor_names: tuple[str, ...] = ()
    """The names of the two descriptors (map.csv's columns)."""

    def descriptors(self, population: jax.Array) -> jax.Array:
        """(P, 2), traced: where each genome (P, G) sits on the map, in the units of
        `descriptor_bounds`; the base gives none (`descriptor_bounds` is None)."""
        raise ValueError(f"{self.name} gives no descriptors of its genomes")

    def solved(self, metrics: Any) -> jax.Array | None:
        """(P,) bool, traced: whether each genome's episode did what the task asks (the history
        then counts the map's cells whose genome did, map/solved_cells); None (the default):
        the task says nothing of solving."""
        return None

    def figures(self, out_dir: Path, history: list[dict]) -> None:
        """Problem-specific figures of a finished run (the fitness plot is generic); none by
        default."""

    def show(self, run_dir: Path, *, video: bool = True, log: Callable = print) -> dict:
        """`python -m pinojax show RUN`: what the problem shows of a finished run (the paths it
        wrote); by default the best genome.json's score, logged."""
        best = json.loads((Path(run_dir) / "best" / "genome.json").read_text())
        log(self.summary_lines(best)[0])
        return {}

    shown: tuple[str, ...] = ()
    """What `show` draws of best/ (paths in the run folder), removed when the results are
    written again: a folder never shows a genome that best/ does not hold."""
    replays: tuple[str, ...] = ()
    """The replays best/ is chosen by (`replay_fitness`), the first being the episode
    `write_solution` records; none (the default): best/ is the best of evolution's fitness."""

    def replay_fitness(self, genes, name: str) -> np.ndarray:
        """Fitness (K,) of one genome (G,) in the replay `name` of `replays` (e.g. alone and
        unpushed, or in another engine): best/ is chosen among several candidates by the worse
        of their replays (`pinojax.io.results.write_results`). The base has no replays."""
        raise ValueError(f"{self.name} has no replay {name!r}")

    def warm_up(self, genes) -> None:
        """Compile (and maybe run once on `genes`, one genome (G,)) the programs the results
        phase will use. The runner calls it in a background thread while the generation step
        compiles, so that on a CPU of two cores the two compiles share the machine instead of
        following each other; nothing to do by default."""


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
