"""Checkpoints of the evolving state in a run folder, through orbax's ``CheckpointManager``.

A run folder looks like::

    runs/<name>/
      config.json                 written by the caller, not by this module
      checkpoints/<generation>/   one orbax checkpoint per saved generation
        state/                    the state pytree, flattened to named arrays (orbax PyTree)
        metadata/                 the caller's metadata dict (JSON), e.g. a config fingerprint
        manifest/                 per array: shape, dtype, PRNG implementation, sha256 (JSON)

The state is any pytree whose leaves are jax arrays (typed PRNG keys included), numpy arrays or
numpy/Python scalars. It is stored flattened, one named array per leaf (names are the leaf paths,
e.g. ``population`` or ``archive.genomes``), so the files need none of our classes to be read.
Typed keys are stored as ``jax.random.key_data`` and rewrapped with ``jax.random.wrap_key_data``.
No pickles anywhere.

Restoring goes into a template state (concrete arrays or ``jax.ShapeDtypeStruct`` leaves) and
gives back exactly its structure, dtypes, shapes and shardings, bit for bit. Before the arrays are
read, the stored metadata must equal the expected metadata and the stored arrays must fit the
template; otherwise :class:`CheckpointError` is raised. A checkpoint that cannot be read, or whose
arrays do not match the sha256 recorded when it was saved, is corrupted: it is skipped with a
warning and the newest earlier checkpoint is used instead. How a leaf is stored and what the
manifest checks is `pinojax.io.manifest`; how orbax is kept quiet, `pinojax.io.orbax_quiet`.

Example::

    with Checkpointer("runs/demo", metadata={"population_size": 100}) as checkpointer:
        checkpointer.save(generation, state)
    generation, state = restore_checkpoint("runs/demo", template, {"population_size": 100})
"""

import contextlib
import io
import pathlib
import shutil
import sys
import threading
import time
import warnings
from collections.abc import Mapping
from typing import Any, TypeVar

import jax
import orbax.checkpoint as ocp
from jax.experimental import multihost_utils

from pinojax.io.manifest import FORMAT as MANIFEST_FORMAT
from pinojax.io.manifest import (abstract_leaf, describe_differences, from_stored, named_leaves,
                                 normalize_metadata, parse_manifest, sha256, template_mismatches,
                                 to_stored)
from pinojax.io.orbax_quiet import ORBAX_LOG, brief, collect_abandoned_reads, quiet


State = TypeVar("State")

CHECKPOINTS_FOLDER = "checkpoints"
"""Name of the folder, inside a run folder, that holds one orbax checkpoint per generation."""

_STATE_ITEM, _METADATA_ITEM, _MANIFEST_ITEM = "state", "metadata", "manifest"
_ITEM_NAMES = (_STATE_ITEM, _METADATA_ITEM, _MANIFEST_ITEM)


STOP_THREADS_S = 60.0
"""How long a failed save waits for orbax's threads to end."""


def _orbax_threads() -> list[threading.Thread]:
    """The threads of this process that orbax started (its signalling threads and the
    executors of its event loops), still running."""
    current = threading.current_thread()
    return [thread for thread in threading.enumerate()
            if thread is not current and thread.is_alive()
            and (type(thread).__module__.startswith("orbax")
                 or thread.name.startswith("asyncio_"))]


@contextlib.contextmanager
def _holding_stderr(buffer: io.StringIO):
    """sys.stderr is `buffer` inside (for every thread: Python has one sys.stderr)."""
    previous, sys.stderr = sys.stderr, buffer
    try:
        yield
    finally:
        sys.stderr = previous


class CheckpointError(ValueError):
    """A run folder has no usable checkpoint, or its checkpoint does not fit this run."""


class _CorruptCheckpoint(Exception):
    """One checkpoint cannot be read or fails its checksums (internal: triggers a fallback)."""


class Checkpointer:
    """Saves and restores the state of one run, one orbax checkpoint per generation.

    Saving is synchronous: :meth:`save` returns once the checkpoint is complete on disk (orbax
    writes into a temporary folder and renames it when done, so an interrupted save leaves no
    half-written generation behind). The manager is not thread-safe, so from a SIGTERM handler
    prefer setting a flag that the run loop checks between chunks and saves on.

    Args:
      run_dir: the run folder; checkpoints go to ``run_dir/checkpoints/<generation>/``.
      metadata: a JSON-able dict stored with every checkpoint and required to match on restore,
        e.g. the part of the config that fixes shapes (population size, genome layout, robot).
      max_to_keep: how many of the newest checkpoints to keep; ``None`` keeps all.
    """

    def __init__(
        self,
        run_dir: str | pathlib.Path,
        metadata: Mapping[str, Any],
        *,
        max_to_keep: int | None = 3,
    ):
        if max_to_keep is not None and max_to_keep < 1:
            raise ValueError(f"max_to_keep must be at least 1 or None, got {max_to_keep}")
        self.run_dir = pathlib.Path(run_dir).absolute()  # orbax needs absolute paths
        self.directory = self.run_dir / CHECKPOINTS_FOLDER
        self.log_path = self.run_dir / ORBAX_LOG
        self.metadata = normalize_metadata(metadata)
        options = ocp.CheckpointManagerOptions(
            preservation_policy=ocp.checkpoint_managers.LatestN(max_to_keep),
            enable_async_checkpointing=False,
            # Nothing is written until the first save, so that a reader (a notebook looking at
            # a live run) never creates folders or removes the writer's in-progress ones.
            create=False,
            cleanup_tmp_directories=False,
        )
        with quiet(self.log_path):
            self._manager = ocp.CheckpointManager(
                self.directory, options=options, item_names=_ITEM_NAMES
            )

    def generations(self) -> list[int]:
        """The generations with a checkpoint folder on disk, oldest first (unverified)."""
        with quiet(self.log_path):
            self._manager.reload()
            return sorted(self._manager.all_steps())

    def save(self, generation: int, state: Any) -> pathlib.Path:
        """Writes the checkpoint of ``generation`` and returns its folder once it is complete.

        A checkpoint of the same generation is replaced. Later ones are removed first, with a
        warning: they belong to an earlier run of this folder that went further before it was
        resumed from here. So are the temporary folders of interrupted saves. Older checkpoints
        beyond ``max_to_keep`` are removed after the save.
        """
        generation = int(generation)
        if generation < 0:
            raise ValueError(f"generation must be non-negative, got {generation}")
        arrays, manifest_leaves = {}, {}
        for name, leaf in named_leaves(state).items():
            arrays[name], manifest_leaves[name] = to_stored(name, leaf)
        manifest = {"format": MANIFEST_FORMAT, "leaves": manifest_leaves}

        # Clear what an interrupted save or an abandoned later run left behind (one process
        # of a multi-process run does it; orbax then writes every process's shards)
        if jax.process_index() == 0:
            self.directory.mkdir(parents=True, exist_ok=True)
            for leftover in self.directory.glob(f"*{ocp.path.step.TMP_DIR_SUFFIX}*"):
                shutil.rmtree(leftover, ignore_errors=True)
        if jax.process_count() > 1:
            multihost_utils.sync_global_devices(f"checkpoint {generation} folder ready")
        existing = self.generations()
        later = [step for step in existing if step > generation]
        if later:
            warnings.warn(
                f"removing checkpoints {later} in {self.directory}: saving generation"
                f" {generation} replaces what an earlier run of this folder wrote after it",
                stacklevel=2,
            )
        printed = io.StringIO()
        try:
            # What orbax's callbacks print while a save fails (tracebacks of closed event
            # loops) is held back; a save that succeeds passes it on
            with _holding_stderr(printed):
                self._save(generation, existing, arrays, manifest)
        except Exception as error:  # orbax and tensorstore raise bare Exception and others
            self._stop_threads()
            for leftover in self.directory.glob(f"{generation}{ocp.path.step.TMP_DIR_SUFFIX}*"):
                shutil.rmtree(leftover, ignore_errors=True)
            text = (f"cannot write the checkpoint of generation {generation} in "
                    f"{self.directory}: {brief(error)}")
            report = f" (orbax's report: {self.log_path})" if self.log_path.is_file() else ""
            failed = CheckpointError(text + report)
            failed.without_report = text  # for a caller that removes the run folder's files
            raise failed from None
        sys.stderr.write(printed.getvalue())
        return self.directory / str(generation)

    def _stop_threads(self) -> None:
        """After a failed save: wait for orbax's threads (up to `STOP_THREADS_S`) and close the
        manager, so that none writes on (re-creating a temporary folder the caller removes) or
        prints its traceback after the caller's one-line error. What they log or print on the
        way is dropped: their failures are the one being reported (the disk may be full, so
        not even orbax.log takes it). The manager cannot save again."""
        previous_hook, previous_stderr = threading.excepthook, sys.stderr
        threading.excepthook = lambda args: None
        sys.stderr = io.StringIO()  # tracebacks of their callbacks, printed as they fail
        try:
            with quiet(None):
                with contextlib.suppress(Exception):
                    self._manager.wait_until_finished()
                with contextlib.suppress(Exception):
                    self._manager.close()
                deadline = time.monotonic() + STOP_THREADS_S
                for thread in _orbax_threads():
                    with contextlib.suppress(Exception):  # orbax's join re-raises its failure
                        thread.join(timeout=max(0.0, deadline - time.monotonic()))
        finally:
            sys.stderr, threading.excepthook = previous_stderr, previous_hook

    def _save(self, generation: int, existing: list[int], arrays: dict, manifest: dict) -> None:
        with quiet(self.log_path):
            for step in [step for step in existing if step >= generation]:
                self._manager.delete(step)
            self._manager.save(
                generation,
                args=ocp.args.Composite(
                    **{
                        _STATE_ITEM: ocp.args.StandardSave(arrays),
                        _METADATA_ITEM: ocp.args.JsonSave(self.metadata),
                        _MANIFEST_ITEM: ocp.args.JsonSave(manifest),
                    }
                ),
                force=True,
            )
            self._manager.wait_until_finished()
            self._manager.check_for_errors()

    def restore(self, template: State, *, generation: int | None = None) -> tuple[int, State]:
        """Restores the newest usable checkpoint (or exactly ``generation``) into ``template``.

        Args:
          template: a state of the expected structure; its leaves may be concrete arrays or
            ``jax.ShapeDtypeStruct`` (typed keys included). jax leaves come back as jax arrays
            with the template's sharding (default device if it has none), numpy leaves as numpy,
            Python scalars as Python scalars.
          generation: restore this generation only, with no fallback; ``None`` takes the newest
            checkpoint that is not corrupted.

        Returns:
          ``(generation, state)``.

        Raises:
          CheckpointError: no checkpoint at all, none usable, the requested one missing or
            corrupted, or the metadata or the arrays' shapes and dtypes differ from this run's.
        """
        if not self.run_dir.is_dir():
            raise CheckpointError(f"no run folder at {self.run_dir}")
        steps = self.generations() if self.directory.is_dir() else []
        if not steps:
            raise CheckpointError(
                f"no checkpoints in {self.run_dir} (no {CHECKPOINTS_FOLDER}/<generation>/ folders)"
            )
        if generation is not None and int(generation) not in steps:
            raise CheckpointError(
                f"no checkpoint for generation {generation} in {self.directory}"
                f" (generations on disk: {steps})"
            )
        candidates = [int(generation)] if generation is not None else steps[::-1]

        named_template = named_leaves(template)
        treedef = jax.tree_util.tree_structure(template)
        skipped = []
        for step in candidates:
            try:
                leaves = self._restore_step(step, named_template)
            except _CorruptCheckpoint as error:
                if generation is not None:
                    raise CheckpointError(
                        f"checkpoint {step} in {self.directory} is unusable: {error}"
                    ) from error
                warnings.warn(
                    f"skipping corrupted checkpoint {step} in {self.directory}: {error}",
                    stacklevel=2,
                )
                skipped.append(step)
                continue
            return step, jax.tree_util.tree_unflatten(treedef, leaves)
        raise CheckpointError(
            f"no usable checkpoint in {self.directory}: generations {skipped} are all corrupted"
        )

    def close(self) -> None:
        """Waits for any pending work of the orbax manager and releases it."""
        with quiet(self.log_path):
            self._manager.close()

    def __enter__(self) -> "Checkpointer":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _restore_step(self, step: int, named_template: dict[str, Any]) -> list[Any]:
        """Reads one checkpoint into the template's leaves (in flattening order)."""
        # Read and check the JSON items
        try:
            with quiet(self.log_path):
                items = self._manager.restore(
                    step,
                    args=ocp.args.Composite(
                        **{
                            _METADATA_ITEM: ocp.args.JsonRestore(),
                            _MANIFEST_ITEM: ocp.args.JsonRestore(),
                        }
                    ),
                )
            saved_metadata, manifest = items[_METADATA_ITEM], items[_MANIFEST_ITEM]
            stored = parse_manifest(manifest)
        except Exception as error:  # orbax and tensorstore raise bare Exception and others
            raise _CorruptCheckpoint(f"cannot read its metadata ({brief(error)})") from error
        if saved_metadata != self.metadata:
            raise CheckpointError(
                f"checkpoint {step} in {self.directory} was saved with other metadata: "
                + describe_differences(saved_metadata, self.metadata)
            )
        problems = template_mismatches(stored, named_template)
        if problems:
            raise CheckpointError(f"checkpoint {step} in {self.directory} does not fit the "
                                  "template state: " + "; ".join(problems))

        # Read the arrays
        abstract = {name: abstract_leaf(leaf) for name, leaf in named_template.items()}
        try:
            with quiet(self.log_path):
                restored = self._manager.restore(
                    step,
                    args=ocp.args.Composite(**{_STATE_ITEM: ocp.args.StandardRestore(abstract)}),
                )[_STATE_ITEM]
            if set(restored) != set(abstract):
                raise _CorruptCheckpoint(f"arrays {sorted(set(abstract) - set(restored))} missing")
        except _CorruptCheckpoint:
            raise
        except Exception as error:  # orbax and tensorstore raise bare Exception and others
            collect_abandoned_reads()
            raise _CorruptCheckpoint(f"cannot read its arrays ({brief(error)})") from error

        # Verify checksums and rebuild the template's leaf types
        leaves = []
        for name, template_leaf in named_template.items():
            if sha256(restored[name]) != stored[name]["sha256"]:
                raise _CorruptCheckpoint(f"array {name!r} does not match its saved sha256")
            leaves.append(from_stored(restored[name], template_leaf, stored[name]))
        return leaves


def save_checkpoint(
    run_dir: str | pathlib.Path,
    generation: int,
    state: Any,
    metadata: Mapping[str, Any],
    *,
    max_to_keep: int | None = 3,
) -> pathlib.Path:
    """Saves one checkpoint synchronously; see :meth:`Checkpointer.save`."""
    with Checkpointer(run_dir, metadata, max_to_keep=max_to_keep) as checkpointer:
        return checkpointer.save(generation, state)


def restore_checkpoint(
    run_dir: str | pathlib.Path,
    template: State,
    metadata: Mapping[str, Any],
    *,
    generation: int | None = None,
) -> tuple[int, State]:
    """Restores ``(generation, state)`` from a run folder; see :meth:`Checkpointer.restore`."""
    with Checkpointer(run_dir, metadata) as checkpointer:
        return checkpointer.restore(template, generation=generation)


# Leaves: naming, conversion to stored arrays and back
