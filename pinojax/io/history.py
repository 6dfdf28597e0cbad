"""history.csv: one row per generation and seed, appended as the run goes."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from pinojax.io.inside import OutsideFolder, open_append, refuse_link
from pinojax.io.run_folder import HISTORY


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
    path = refuse_link(out_dir, Path(out_dir) / name)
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
        with open_append(out_dir, path, newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            if new:
                writer.writeheader()
            writer.writerows(rows)
            f.flush()
            os.fsync(f.fileno())
    except OSError as error:
        if isinstance(error, OutsideFolder):
            raise
        try:
            os.truncate(path, size)  # no half-written row for a resume to trip over
        except OSError:
            pass
        raise OSError(f"cannot write {path}: {error.strerror or error}") from None


def read_history(out_dir, before_generation: int | None = None) -> list[dict]:
    """Rows of history.csv, values as floats; with before_generation, later rows are dropped
    from the file too (kept rows are rewritten as they were), so that a resumed run rewrites
    them exactly once. A last row cut short (a write the process was killed in) is dropped. A
    one-line ValueError names the file if it cannot be read, or if it holds a generation and
    seed twice or a row cut short before its last."""
    path = refuse_link(out_dir, Path(out_dir) / HISTORY)
    if not path.exists():
        return []
    try:
        with path.open(newline="") as f:
            raw = list(csv.DictReader(f))
        cut = bool(raw) and (None in raw[-1].values() or None in raw[-1])
        if cut:
            raw = raw[:-1]  # cut short by a kill: its generation is written again
        rows = [{k: float(v) for k, v in row.items()} for row in raw]
    except (OSError, ValueError, TypeError, csv.Error) as error:
        brief = " ".join(str(error).split())[:120]
        raise ValueError(f"cannot read {path}: {brief} (a row cut short or edited?)") from None
    keys = [(row.get("generation"), row.get("seed")) for row in rows]
    if len(set(keys)) != len(keys):
        twice = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"{path} holds generation {twice[0]} of seed {twice[1]} twice: "
                         "it is not the history the run wrote")
    if before_generation is not None:
        kept = [i for i, r in enumerate(rows) if r["generation"] < before_generation]
        if len(kept) != len(rows) or cut:
            tmp = path.with_name(HISTORY + ".tmp")
            tmp.unlink(missing_ok=True)
            if kept:
                append_history(tmp.parent, [raw[i] for i in kept], name=tmp.name)
            else:
                open_append(out_dir, tmp).close()
            os.replace(tmp, path)  # the old file stays whole until the new one is
        rows = [rows[i] for i in kept]
    return rows


def clear_history(out_dir) -> None:
    """Remove history.csv (a run that starts over); a link there is removed as a link."""
    (Path(out_dir) / HISTORY).unlink(missing_ok=True)
