"""The run folder on disk: config.json, history.csv, population.json, best/ and figures/.

    runs/<name>/
      config.json          the RunConfig and the versions of pinojax, jax and mujoco
      history.csv          one row per generation and seed
      checkpoints/<gen>/   orbax checkpoints (pinojax.io.checkpoint)
      population.json      the last population of best/'s seed
      pareto.csv           multi-objective runs (vega, nsga2): the final non-dominated set, one
                           row per genome (its objectives and the problem's `describe` columns)
      front/knee/          ... the front's knee point, written as best/ is
      best/                the best genome, as its problem writes it (`Problem.write_solution`;
                           for the biped: genome.json, robot.xml, trajectory.npz), and
                           selection.csv: the candidates replayed to choose it
      seeds/seed-<k>/      the same for each seed of a run of several
      figures/fitness.png  best and mean fitness per generation (fig. 7), and the problem's own
      videos/, best/replay.json, figures/filmstrip.png, joints.png  what `show` draws of best/
      results.json         written last by the results phase: the generation of the results
                           above and each file's SHA-256 (`check_results`)
      .lock                while a process writes the folder (`pinojax.io.lock`)

This module knows no problem: what best/ holds and which figures besides the fitness plot are
drawn is the problem's business.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import NamedTuple

import jax
import numpy as np

from pinojax import _faults
from pinojax.ga import algorithms
from pinojax.io.checkpoint import CheckpointError
from pinojax.io.lock import LOCK, RunFolderBusy

HISTORY = "history.csv"

#: What `show` draws of best/ (videos, filmstrips, the joint plot, the C-engine replay). Written
#: again, best/ may hold another genome, so these go (until `show` draws them again): a folder
#: never shows a robot that best/ does not hold.
VIDEO, GIF = "videos/best.mp4", "videos/best.gif"
FILMSTRIP, KNEE_FILMSTRIP = "figures/filmstrip.png", "figures/knee_filmstrip.png"
STRIDE_FILMSTRIP = "figures/stride.png"
JOINTS = "figures/joints.png"
REPLAY = "replay.json"
"""The C-engine replay's report, beside the genome it replays (best/ or front/knee/)."""
#: A multi-objective run's front members written as best/ is: the knee point, the walker of
#: the highest first objective, and the member of the lowest (the trivial end), each with the
#: filmstrip `show` draws of it.
FRONT_ENDS = {"front/knee": KNEE_FILMSTRIP,
              "front/walking_end": "figures/walking_end_filmstrip.png",
              "front/trivial_end": "figures/trivial_end_filmstrip.png"}
SHOWN = (VIDEO, GIF, FILMSTRIP, STRIDE_FILMSTRIP, *FRONT_ENDS.values(), JOINTS,
         f"best/{REPLAY}")


def versions() -> dict:
    """Versions of the packages that decide a run's numbers (None where not installed)."""
    out = {}
    for package in ("pinojax", "jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy",
                    "orbax-checkpoint"):
        try:
            out[package] = importlib_metadata.version(package)
        except importlib_metadata.PackageNotFoundError:
            out[package] = None
    return out


def create_run_folder(out_dir, config: dict, lock=None) -> bool:
    """Create a new run folder with its config.json, taking `lock` (a `RunFolderLock` of it)
    first; refuses to touch an existing run. Returns whether the folder itself was created
    (so that a run failing before its first checkpoint can remove what it wrote)."""
    out_dir = Path(out_dir)
    if (out_dir / "config.json").exists():
        raise FileExistsError(f"{out_dir} already holds a run; resume it with --resume {out_dir} "
                              "or choose another --out")
    if out_dir.exists() and not out_dir.is_dir():
        raise FileExistsError(f"{out_dir} is a file, not a folder; choose another --out")
    created = not out_dir.exists()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if lock is not None:
            lock.acquire()
        if (out_dir / "config.json").exists():  # a run started beside us got there first
            raise FileExistsError(f"{out_dir} already holds a run; resume it with --resume "
                                  f"{out_dir} or choose another --out")
        if any(p.name != LOCK for p in out_dir.iterdir()):
            raise FileExistsError(f"{out_dir} is not empty; choose another --out")
        write_config(out_dir, config)
    except FileExistsError:
        raise
    except OSError as error:  # no permission, a read-only or virtual file system, a file on the way
        if isinstance(error, RunFolderBusy):
            raise
        raise OSError(f"cannot create the run folder {out_dir}: "
                      f"{error.strerror or error}") from None
    return created


def remove_new_run(out_dir, created: bool, lock=None) -> None:
    """Undo `create_run_folder` for a run that failed before its first checkpoint: its files
    go, then `lock`, and the folder too when the run created it, so that the same command can
    run again."""
    out_dir = Path(out_dir)
    for name in ("config.json", "config.json.tmp", HISTORY, "checkpoints", "orbax.log"):
        path = out_dir / name
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    if lock is not None:
        lock.release()
    if created:
        try:
            out_dir.rmdir()  # only if nothing else is there
        except OSError:
            pass


def write_config(out_dir, config: dict) -> None:
    """config.json: `config` and the versions of the packages running it, written atomically.
    A resume writes it again, since it may change a resumable setting (the generations, devices
    or compaction): the file says what the run is now doing."""
    _write_json_atomically(Path(out_dir) / "config.json",
                           {"config": config, "versions": versions()}, indent=2)


def history_rows(generation: int, metrics: dict, wall_s: float) -> list[dict]:
    """One history row per seed from the (seeds,)-batched metrics of one generation."""
    seeds = int(np.shape(next(iter(metrics.values())))[0])
    rows = []
    for k in range(seeds):
        row = {"generation": generation, "seed": k}
        row.update({name: float(np.asarray(v)[k]) for name, v in metrics.items()})
        row["wall_s"] = wall_s
        rows.append(row)
    return rows


def append_history(out_dir, rows: list[dict], *, name: str = HISTORY) -> None:
    """Append `rows` to history.csv (or `name`; written with its header when new) and sync it
    to disk; a failed write (a full disk) leaves the file as it was, with a one-line OSError,
    and rows whose columns are not the file's (a run resumed by another version) a one-line
    ValueError, the file untouched."""
    path = Path(out_dir) / name
    size = path.stat().st_size if path.exists() else 0
    new = size == 0  # missing, or emptied by a resume from generation 0: write the header
    if not new:
        with path.open(newline="") as f:
            header = next(csv.reader(f), [])
        if header != list(rows[0]):
            # Rows written under another header would land in the wrong columns.
            added = [c for c in rows[0] if c not in header]
            missing = [c for c in header if c not in rows[0]]
            raise ValueError(
                f"{path} has other columns than this run writes (new: "
                f"{', '.join(added) or 'none'}; gone: {', '.join(missing) or 'none'}): it was "
                "written by another version of pinojax; resume it with that version")
    try:
        with path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            if new:
                writer.writeheader()
            writer.writerows(rows)
            f.flush()
            os.fsync(f.fileno())
    except OSError as error:
        try:
            os.truncate(path, size)  # no half-written row for a resume to trip over
        except OSError:
            pass
        raise OSError(f"cannot write {path}: {error.strerror or error}") from None


def read_history(out_dir, before_generation: int | None = None) -> list[dict]:
    """Rows of history.csv, values as floats; with before_generation, later rows are dropped
    from the file too (kept rows are rewritten as they were), so that a resumed run rewrites
    them exactly once. A one-line ValueError names the file if it cannot be read."""
    path = Path(out_dir) / HISTORY
    if not path.exists():
        return []
    try:
        with path.open(newline="") as f:
            raw = list(csv.DictReader(f))
        rows = [{k: float(v) for k, v in row.items()} for row in raw]
    except (OSError, ValueError, TypeError, csv.Error) as error:
        raise ValueError(f"cannot read {path}: {error}") from None
    if before_generation is not None:
        kept = [i for i, r in enumerate(rows) if r["generation"] < before_generation]
        if len(kept) != len(rows):
            tmp = path.with_name(HISTORY + ".tmp")
            tmp.unlink(missing_ok=True)
            if kept:
                append_history(tmp.parent, [raw[i] for i in kept], name=tmp.name)
            else:
                tmp.touch()
            os.replace(tmp, path)  # the old file stays whole until the new one is
        rows = [rows[i] for i in kept]
    return rows


def clear_history(out_dir) -> None:
    """Remove history.csv (a run that starts over)."""
    (Path(out_dir) / HISTORY).unlink(missing_ok=True)


POPULATION = "population.json"


def write_population(path, genes, genome) -> None:
    """Save genomes (N, G) with the layout they belong to (`GenomeLayout`) as JSON."""
    Path(path).write_text(json.dumps({"genome": genome.fingerprint(),
                                      "genes": np.asarray(genes, np.float64).tolist()}))


def read_population(path, genome) -> np.ndarray:
    """Genomes (N, G) of a population.json written for `genome`, or (S, N, G): one population
    for each of S seeds; one-line ValueError if not."""
    path = Path(path)
    try:
        saved = json.loads(path.read_text())
        genes = np.asarray(saved["genes"], np.float64)
        fingerprint = saved["genome"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"cannot read the population {path}: {error}") from None
    if fingerprint != json.loads(json.dumps(genome.fingerprint())):
        raise ValueError(f"{path} holds genomes of another layout than this problem's")
    if genes.ndim not in (2, 3) or 0 in genes.shape or genes.shape[-1] != genome.size:
        raise ValueError(f"{path} holds genes of shape {genes.shape}, not (N, {genome.size}) "
                         f"or (seeds, N, {genome.size})")
    if not np.all(np.isfinite(genes)) or genes.min() < 0 or genes.max() > 1:
        raise ValueError(f"{path} holds genes outside [0, 1]")
    return genes


def load_best(run_dir, best_dir: str = "best", genome=None) -> dict:
    """best/genome.json (or `best_dir`'s) of a run; a one-line ValueError naming the file if it
    is missing or not a JSON object, or (given the problem's `genome` layout) if its `genes`
    are not a list of that many numbers."""
    path = Path(run_dir) / best_dir / "genome.json"
    if not path.is_file():
        raise CheckpointError(f"{run_dir} has no {best_dir}/genome.json; has the run finished a "
                              "generation?")
    try:
        best = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise CheckpointError(f"cannot read {path}: {error}") from None
    if not isinstance(best, dict):
        raise CheckpointError(f"{path} is not a genome.json (a JSON object)")
    genes = best.get("genes")
    if genome is not None and (
            not isinstance(genes, list) or len(genes) != genome.size
            or not all(isinstance(g, (int, float)) and not isinstance(g, bool) for g in genes)):
        raise CheckpointError(f"{path} holds no genome of this problem (expected 'genes', a "
                              f"list of {genome.size} numbers)")
    return best


def load_trajectory(path, required=("time_s", "qpos", "alive")) -> dict:
    """The arrays of a trajectory.npz; a one-line CheckpointError (a ValueError) naming the
    file if it is missing, unreadable (truncated, say) or lacks one of `required`."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path.parent} has no {path.name}; has the run finished?")
    try:
        with np.load(path) as npz:
            trajectory = {k: npz[k] for k in npz.files}
    except Exception as error:  # a truncated zip raises zipfile.BadZipFile, EOFError, ...
        raise CheckpointError(f"{path} is not a readable trajectory "
                              f"({type(error).__name__}: {error})") from None
    missing = set(required) - set(trajectory)
    if missing:
        raise CheckpointError(f"{path} lacks {', '.join(sorted(missing))}")
    return trajectory


#: Exported trajectories (`experiments/*.py --export`) keep every THIN-th recorded step: 10 ms
#: at the default 1 ms step, enough to replay and draw a gait, and a tenth of the bytes.
THIN = 10


def thin_trajectory(path, every: int = THIN) -> None:
    """Keep every `every`-th row of each per-step array of trajectory.npz `path` (and the last
    row, so that the episode's end stays), in place."""
    record = load_trajectory(path, ("time_s",))
    steps = len(record["time_s"])
    rows = np.unique(np.r_[np.arange(0, steps, every), steps - 1])
    np.savez_compressed(path, **{k: (v[rows] if v.ndim and len(v) == steps else v)
                                 for k, v in record.items()})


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


def write_results(out_dir, problem, state, history: list[dict], config, screen=None, *,
                  generation: int | None = None, algorithm=None) -> dict:
    """best/, seeds/seed-<k>/ (several seeds only), population.json and figures/ of a run (and
    pareto.csv and front/ of a multi-objective one); returns what best/genome.json holds.

    They are written into a staging folder and moved into place together, then results.json
    (`RESULTS`) records the generation they come from and each file's size and SHA-256: a run
    killed while writing them leaves the previous results whole or a results.json that says
    they are not complete (`check_results`), never a new genome.json beside an old
    trajectory. `generation` is the generation of the state (the run's last checkpoint);
    `algorithm` the run's (default: the one `config.ga.algorithm` names), whose archive
    holds a multi-objective run's final front.

    best/ holds, of up to `config.best_candidates` genomes (`best_candidates`: the evolution's
    best, then the best scored of each seed's best and of the final populations, whose batched
    scores (S, P, K) are `screen`), the one whose replays (the problem's `replay_fitness` for
    each of its `replays`, e.g. alone in MJX and in the C engine) score best by the first
    objective in the worse of them (`replay_candidates`); best/selection.csv lists them. A
    problem without `replay_fitness` gets the evolution's best. population.json holds the next
    generation of best/'s seed (what `--initial-population` starts from); seeds/seed-<k>/ each
    seed's best of the evolution.
    """
    out_dir = Path(out_dir)
    staging = out_dir / _STAGING
    _remove_tree(staging)
    try:
        best = _write_results_into(staging, problem, state, history, config, screen,
                                   algorithms.get(config.ga.algorithm, algorithm))
        _faults.point("results:staged")
        _publish(out_dir, staging, generation)
    except OSError as error:  # a full disk, say: the message names the folder and the way on
        where = f" ({error.filename})" if getattr(error, "filename", None) else ""
        raise OSError(f"cannot write the results in {out_dir}{where}: "
                      f"{error.strerror or error}; once that is fixed, finish them with "
                      f"--resume {out_dir}") from None
    finally:
        _remove_tree(staging)
    return best


def _write_results_into(out_dir, problem, state, history, config, screen, algorithm) -> dict:
    best_fitness = np.asarray(state.best_fitness)  # (S, K)
    replay = getattr(problem, "replay_fitness", None)
    count = config.best_candidates if replay is not None else 1
    candidates = best_candidates(state, screen, count)
    replays = tuple(getattr(problem, "replays", ("alone",)))
    scores, chosen = replay_candidates(candidates, replay, replays) if replay else ([], 0)
    pick = candidates[chosen]

    def write(folder, seed):
        return problem.write_solution(folder, np.asarray(state.best_genome[seed]),
                                      best_fitness[seed], seed=config.seed + seed)

    best = problem.write_solution(out_dir / "best", pick.genes, pick.fitness,
                                  seed=config.seed + pick.seed)
    if replay is not None:
        write_selection(out_dir / "best" / "selection.csv", candidates, scores, chosen,
                        problem.objectives, replays, first_seed=config.seed)
    write_population(out_dir / POPULATION, np.asarray(state.population[pick.seed]),
                     problem.genome)
    if len(best_fitness) > 1:
        for seed in range(len(best_fitness)):
            write(out_dir / "seeds" / f"seed-{config.seed + seed}", seed)
    front = algorithm.front
    if len(problem.objectives) > 1:
        for seed in range(len(best_fitness)):
            archive = jax.tree_util.tree_map(lambda x: np.asarray(x)[seed], state.archive)
            genomes_fitness = front(archive)
            if genomes_fitness is None:
                break
            folder = out_dir if seed == 0 else out_dir / "seeds" / f"seed-{config.seed + seed}"
            write_front(folder, problem, *genomes_fitness, seed=config.seed + seed)
    write_figures(out_dir, history, problem)
    return best


RESULTS = "results.json"
"""What the results phase wrote last: the generation, whether complete, each file's digest."""
_STAGING, _REPLACED = ".results-new", ".results-old"


class ResultsIncomplete(ValueError):
    """A run folder's results are missing, partial, edited or older than its checkpoint."""


def _remove_tree(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)


def _digest(path: Path) -> dict:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"bytes": path.stat().st_size, "sha256": h.hexdigest()}


def _write_json_atomically(path: Path, value, indent: int = 1) -> None:
    """`value` as JSON at `path`, synced, then renamed into place: never half a file."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w") as f:
        json.dump(value, f, indent=indent)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _publish(out_dir: Path, staging: Path, generation: int | None) -> None:
    """Move everything in `staging` into `out_dir` (replacing what was there under the same
    names, and dropping what `show` drew of the former results), then write results.json."""
    entries = sorted(p.name for p in staging.iterdir())
    files = {str(p.relative_to(staging)): _digest(p)
             for p in sorted(staging.rglob("*")) if p.is_file()}
    _write_json_atomically(out_dir / RESULTS, {"generation": generation, "complete": False})
    replaced = out_dir / _REPLACED
    _remove_tree(replaced)
    replaced.mkdir()
    for i, name in enumerate(entries):
        if i == len(entries) // 2:
            _faults.point("results:moving")
        if (out_dir / name).exists():
            os.replace(out_dir / name, replaced / name)
        os.replace(staging / name, out_dir / name)
    for name in SHOWN:  # drawn of the former best: `show` draws them again
        (out_dir / name).unlink(missing_ok=True)
    _write_json_atomically(out_dir / RESULTS, {"generation": generation, "complete": True,
                                                "files": files})
    _remove_tree(replaced)


def results_generation(run_dir) -> int | None:
    """The generation whose complete results the folder holds (per results.json), else None."""
    try:
        record = json.loads((Path(run_dir) / RESULTS).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("complete") is not True:
        return None
    return record.get("generation")


def results_whole(run_dir, generation: int) -> bool:
    """Whether the folder holds whole results (`check_results`) of `generation`."""
    try:
        check_results(run_dir)
    except ResultsIncomplete:
        return False
    return results_generation(run_dir) == generation


def last_checkpoint(run_dir) -> int | None:
    """The newest generation with a checkpoint folder in `run_dir` (unverified), else None."""
    steps = [int(p.name) for p in (Path(run_dir) / "checkpoints").glob("*") if p.name.isdigit()]
    return max(steps, default=None)


def check_results(run_dir) -> None:
    """ResultsIncomplete (one line) unless the folder's results are whole: results.json says
    complete, they are of the newest checkpoint's generation (where the folder has
    checkpoints), and every file it lists has its recorded size and digest. A folder written
    before results.json existed passes when it has best/genome.json."""
    run_dir = Path(run_dir)
    generation = last_checkpoint(run_dir)
    path = run_dir / RESULTS
    hint = f"finish them with --resume {run_dir}"
    if not path.exists():
        if (run_dir / "best" / "genome.json").is_file() and not (run_dir / _STAGING).exists():
            return  # results of an older version of pinojax, unrecorded
        raise ResultsIncomplete(f"{run_dir} has no results yet; {hint}")
    try:
        record = json.loads(path.read_text())
        complete, files = record["complete"], record.get("files", {})
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ResultsIncomplete(f"cannot read {path}: {error}") from None
    if complete is not True:
        raise ResultsIncomplete(f"the results in {run_dir} were interrupted while being "
                                f"written; {hint}")
    if generation is not None and record.get("generation") != generation:
        raise ResultsIncomplete(f"the results in {run_dir} are of generation "
                                f"{record.get('generation')}, its last checkpoint is of "
                                f"generation {generation}; {hint}")
    for name, expected in files.items():
        file = run_dir / name
        if not file.is_file() or _digest(file) != expected:
            raise ResultsIncomplete(f"{file} is missing or is not the file the run wrote; "
                                    f"{hint}")


PARETO = "pareto.csv"


def knee_index(fitness: np.ndarray) -> int:
    """The front's knee point (F, K): the most balanced row, whose worst objective is best
    when every objective is scaled to [0, 1] over the front (a flat one counts as 1). Unlike
    the row nearest the ideal point, this never picks an extreme of an L-shaped front."""
    low, high = fitness.min(axis=0), fitness.max(axis=0)
    span = np.where(high > low, high - low, 1.0)
    scaled = np.where(high > low, (fitness - low) / span, 1.0)
    return int(np.argmax(scaled.min(axis=1)))


def write_front(folder, problem, genomes: np.ndarray, fitness: np.ndarray, *, seed: int) -> None:
    """pareto.csv (the front's distinct designs sorted by the first objective, with the
    problem's `describe` columns), figures/pareto.png, and in front/ the members written as
    `Problem.write_solution` writes a genome: knee/ (the knee point), walking_end/ and
    trivial_end/ (`FRONT_ENDS`; walking_end/ is the first member kept) and member-<i>/ for every
    member kept: whose `describe` column named by the problem's `front_kept` is true (i: its
    row in pareto.csv), of one seed's final non-dominated set (F, G), (F, K). The problem's
    `front_label` column, if any, labels the points of figures/pareto.png."""
    from pinojax.viz import plots

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(folder / "front", ignore_errors=True)  # members of a former front
    _, distinct = np.unique(np.asarray(genomes), axis=0, return_index=True)
    genomes, fitness = genomes[np.sort(distinct)], fitness[np.sort(distinct)]
    order = np.argsort(-fitness[:, 0], kind="stable")
    genomes, fitness = genomes[order], fitness[order]
    columns = problem.describe(genomes) if len(genomes) else {}
    rows = []
    for i in range(len(genomes)):
        row = {"rank_in_front": i}
        row.update({name: float(fitness[i, k]) for k, name in enumerate(problem.objectives)})
        row.update({name: np.asarray(values)[i].item() for name, values in columns.items()})
        rows.append(row)
    with (folder / PARETO).open("w", newline="") as f:
        names = list(rows[0]) if rows else ["rank_in_front", *problem.objectives]
        writer = csv.DictWriter(f, fieldnames=names)
        writer.writeheader()
        writer.writerows(rows)
    if not rows:
        return
    knee = knee_index(fitness)
    kept_column = getattr(problem, "front_kept", None)
    kept = np.asarray(columns.get(kept_column, np.zeros(len(rows), bool)), bool)
    members = {"front/knee": knee, "front/trivial_end": len(rows) - 1}
    if kept.any():
        members["front/walking_end"] = int(np.argmax(kept))  # rows run from high to low
    members.update({f"front/member-{i}": i for i in np.flatnonzero(kept)})
    for name, i in members.items():
        problem.write_solution(folder / name, genomes[i], fitness[i], seed=seed)
    if fitness.shape[1] == 2:
        labels = np.asarray(columns.get(getattr(problem, "front_label", None), [""] * len(rows)))
        summary = getattr(problem, "front_summary", None)
        marks = {str(label): labels == label for label in dict.fromkeys(labels.tolist()) if label}
        plots.plot_pareto(fitness, np.ones(len(fitness), bool), problem.objectives,
                          folder / "figures" / "pareto.png", marks=marks, knee=knee,
                          title=f"final front: {len(fitness)} distinct non-dominated designs"
                                f"{summary(rows) if summary else ''}")


def write_figures(out_dir, history: list[dict], problem) -> None:
    """figures/fitness.png (seed 0's best and mean of the first objective per generation) and
    the problem's own figures."""
    from pinojax.viz import plots

    if not history:
        return
    figures = Path(out_dir) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    seed0 = [r for r in history if r["seed"] == 0]
    generations = np.array([r["generation"] for r in seed0])
    plots.plot_fitness(generations, np.array([r["fitness/best"] for r in seed0]),
                       np.array([r["fitness/mean"] for r in seed0]), figures / "fitness.png",
                       std=np.array([r["fitness/std"] for r in seed0]))
    problem.figures(out_dir, history)
