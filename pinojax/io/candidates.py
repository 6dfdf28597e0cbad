"""Choosing best/: the candidates replayed, their scores, and best/selection.csv."""

from __future__ import annotations

import csv
from typing import NamedTuple

import numpy as np


class Candidate(NamedTuple):
    """A genome that may become best/: where it comes from and its batched score."""

    seed: int
    """Index of its seed in the run (0 .. S-1)."""
    source: str
    """"best" (the seed's best of the evolution) or "final" (a row of its final population)."""
    row: int
    """Its row in the final population (-1 for a seed's best)."""
    genes: np.ndarray
    """(G,)"""
    fitness: np.ndarray
    """(K,) its score in a batch: evolution's for a seed's best, the final screening's else."""


def _ranked(values) -> np.ndarray:
    """Scores as floats for ranking, higher is better: every non-finite one as -inf."""
    values = np.asarray(values, dtype=float)
    return np.where(np.isfinite(values), values, -np.inf)


def best_candidates(state, screen, count: int) -> list[Candidate]:
    """At most `count` distinct genomes to replay for best/, the evolution's best first.

    The evolution's best (of all seeds, by the first objective) comes first; then, by their
    batched score (first objective, best first; ties in this order), each seed's best and every
    row of the final populations `state.population` (S, P, G), whose scores are `screen`
    (S, P, K) (their evaluation as the next generation; None: no final rows).
    """
    best_fitness = np.asarray(state.best_fitness)  # (S, K)
    best_genomes = np.asarray(state.best_genome)   # (S, G)
    pool = [Candidate(s, "best", -1, best_genomes[s], best_fitness[s])
            for s in range(len(best_fitness))]
    if screen is not None:
        population, screen = np.asarray(state.population), np.asarray(screen)
        pool += [Candidate(s, "final", r, population[s, r], screen[s, r])
                 for s in range(population.shape[0]) for r in range(population.shape[1])]
    first = int(np.argmax(_ranked(best_fitness[:, 0])))
    order = np.argsort(-_ranked([c.fitness[0] for c in pool]), kind="stable")
    chosen, seen = [], set()
    for i in [first, *order]:
        key = pool[i].genes.tobytes()
        if key not in seen and len(chosen) < count:
            seen.add(key)
            chosen.append(pool[i])
    return chosen


def replay_candidates(candidates: list[Candidate], replay_fitness, replays=("alone",)):
    """Replay the candidates and choose best/: returns ([{replay: fitness (K,)}, ...], index).

    A candidate's score is its lowest first objective over the `replays` (names passed to
    `replay_fitness(genes, name)`); the best score wins, ties (and all non-finite) go to the
    earlier candidate. Every candidate gets the first replay; the others run in the order of
    its score, best first, only while a candidate may still win (its score is at most the first
    replay's, and it loses a tie to an earlier one), so a replay that costs more runs for few.
    """
    first, rest = replays[0], replays[1:]
    scores = [{first: np.asarray(replay_fitness(c.genes, first), float)} for c in candidates]
    bound = _ranked([s[first][0] for s in scores])
    chosen, chosen_score = 0, -np.inf
    for i in np.argsort(-bound, kind="stable"):
        # Ties go to the earlier candidate, and equal bounds come in the candidates' order.
        if bound[i] == -np.inf or bound[i] < chosen_score or (
                bound[i] == chosen_score and i > chosen):
            break
        for name in rest:
            scores[i][name] = np.asarray(replay_fitness(candidates[i].genes, name), float)
        score = min(float(_ranked(s[0])) for s in scores[i].values())
        if score > chosen_score or (score == chosen_score and i < chosen):
            chosen, chosen_score = int(i), score
    return scores, chosen


def write_selection(path, candidates: list[Candidate], scores: list[dict], chosen: int,
                    objectives, replays=("alone",), first_seed: int = 0) -> None:
    """selection.csv: one row per candidate: its origin (the seed numbered as the run's seeds
    are, from `first_seed`), its batched fitness and each replay's (empty where not run)."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["seed", "source", "row", *(f"batch_{k}" for k in objectives),
                         *(f"{r}_{k}" for r in replays for k in objectives), "chosen"])
        for i, (c, score) in enumerate(zip(candidates, scores)):
            replayed = [np.asarray(score[r], float).tolist() if r in score
                        else [""] * len(objectives) for r in replays]
            writer.writerow([first_seed + c.seed, c.source, c.row,
                             *np.asarray(c.fitness, float).tolist(),
                             *(v for values in replayed for v in values), int(i == chosen)])
