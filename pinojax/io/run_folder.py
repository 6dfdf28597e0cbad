"""A run folder's creation and its config.json (see `pinojax.io.results` for the layout)."""

from __future__ import annotations

import json
from importlib import metadata as importlib_metadata
from pathlib import Path

from pinojax.io.inside import remove_tree, write_atomically
from pinojax.io.lock import LOCK, RunFolderBusy

HISTORY = "history.csv"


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
        remove_tree(out_dir / name)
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
    write_json_atomically(out_dir, Path(out_dir) / "config.json",
                          {"config": config, "versions": versions()}, indent=2)


def write_json_atomically(folder, path: Path, value, indent: int = 1) -> None:
    """`value` as JSON at `path` (in the run folder `folder`), synced, then renamed into place:
    never half a file, and never written through a link (`pinojax.io.inside`)."""
    write_atomically(folder, path, json.dumps(value, indent=indent))
