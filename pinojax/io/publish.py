"""The results of a run put in place together, and results.json, which vouches for them.

The results phase writes into a staging folder, then `publish` moves its entries into the run
folder and writes results.json: the generation the results come from and each file's size and
SHA-256. `check_results` tells whole results from partial, edited or outdated ones.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path

from pinojax import _faults
from pinojax.io.inside import OutsideFolder, check_inside, remove_tree
from pinojax.io.run_folder import write_json_atomically

RESULTS = "results.json"
"""What the results phase wrote last: the generation, whether complete, each file's digest."""
_STAGING, _REPLACED = ".results-new", ".results-old"


class ResultsIncomplete(ValueError):
    """A run folder's results are missing, partial, edited or older than its checkpoint."""


def _digest(path: Path) -> dict:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"bytes": path.stat().st_size, "sha256": h.hexdigest()}


def publish(out_dir: Path, staging: Path, generation: int | None, shown=()) -> None:
    """Move everything in `staging` into `out_dir` (replacing what was there under the same
    names, and dropping `shown`: the names, relative to `out_dir`, of what the problem's `show`
    drew of the former results), then write results.json."""
    entries = sorted(p.name for p in staging.iterdir())
    files = {str(p.relative_to(staging)): _digest(p)
             for p in sorted(staging.rglob("*")) if p.is_file()}
    write_json_atomically(out_dir, out_dir / RESULTS, {"generation": generation, "complete": False})
    replaced = out_dir / _REPLACED
    remove_tree(replaced)
    replaced.mkdir()
    for i, name in enumerate(entries):
        if i == len(entries) // 2:
            _faults.point("results:moving")
        if (out_dir / name).exists():
            os.replace(out_dir / name, replaced / name)
        os.replace(staging / name, out_dir / name)
    for name in shown:  # drawn of the former best: `show` draws them again
        with contextlib.suppress(OutsideFolder):  # never a file outside the folder
            check_inside(out_dir, out_dir / name).unlink(missing_ok=True)
    write_json_atomically(out_dir, out_dir / RESULTS, {"generation": generation, "complete": True,
                                               "files": files})
    remove_tree(replaced)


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
