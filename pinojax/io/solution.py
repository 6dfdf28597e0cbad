"""What best/ and the trajectories of a run hold, read back: genome.json and trajectory.npz."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pinojax.io.checkpoint import CheckpointError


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


def load_trajectory(path, required=("time_s",)) -> dict:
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
