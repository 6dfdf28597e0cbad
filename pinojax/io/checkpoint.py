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
warning and the newest earlier checkpoint is used instead.

Example::

    with Checkpointer("runs/demo", metadata={"population_size": 100}) as checkpointer:
        checkpointer.save(generation, state)
    generation, state = restore_checkpoint("runs/demo", template, {"population_size": 100})
"""

import contextlib
import gc
import hashlib
import json
import logging
import re
import pathlib
import shutil
import sys
import warnings
from collections.abc import Iterator, Mapping
from typing import Any, TypeVar

import jax
import numpy as np
import orbax.checkpoint as ocp
from jax.experimental import multihost_utils


State = TypeVar("State")

CHECKPOINTS_FOLDER = "checkpoints"
"""Name of the folder, inside a run folder, that holds one orbax checkpoint per generation."""

_MANIFEST_FORMAT = 1
_STATE_ITEM, _METADATA_ITEM, _MANIFEST_ITEM = "state", "metadata", "manifest"
_ITEM_NAMES = (_STATE_ITEM, _METADATA_ITEM, _MANIFEST_ITEM)
_SCALAR_TYPES = (bool, int, float, complex)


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
        self.metadata = _normalize_metadata(metadata)
        options = ocp.CheckpointManagerOptions(
            preservation_policy=ocp.checkpoint_managers.LatestN(max_to_keep),
            enable_async_checkpointing=False,
            # Nothing is written until the first save, so that a reader (a notebook looking at
            # a live run) never creates folders or removes the writer's in-progress ones.
            create=False,
            cleanup_tmp_directories=False,
        )
        with _quiet_orbax(self.log_path):
            self._manager = ocp.CheckpointManager(
                self.directory, options=options, item_names=_ITEM_NAMES
            )

    def generations(self) -> list[int]:
        """The generations with a checkpoint folder on disk, oldest first (unverified)."""
        with _quiet_orbax(self.log_path):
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
        for name, leaf in _named_leaves(state).items():
            arrays[name], manifest_leaves[name] = _to_stored(name, leaf)
        manifest = {"format": _MANIFEST_FORMAT, "leaves": manifest_leaves}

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
        try:
            self._save(generation, existing, arrays, manifest)
        except Exception as error:  # orbax and tensorstore raise bare Exception and others
            for leftover in self.directory.glob(f"{generation}{ocp.path.step.TMP_DIR_SUFFIX}*"):
                shutil.rmtree(leftover, ignore_errors=True)
            report = f" (orbax's report: {self.log_path})" if self.log_path.is_file() else ""
            raise CheckpointError(f"cannot write the checkpoint of generation {generation} in "
                                  f"{self.directory}: {_brief(error)}{report}") from None
        return self.directory / str(generation)

    def _save(self, generation: int, existing: list[int], arrays: dict, manifest: dict) -> None:
        with _quiet_orbax(self.log_path):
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

        named_template = _named_leaves(template)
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
        with _quiet_orbax(self.log_path):
            self._manager.close()

    def __enter__(self) -> "Checkpointer":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _restore_step(self, step: int, named_template: dict[str, Any]) -> list[Any]:
        """Reads one checkpoint into the template's leaves (in flattening order)."""
        # Read and check the JSON items
        try:
            with _quiet_orbax(self.log_path):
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
            stored = _parse_manifest(manifest)
        except Exception as error:  # orbax and tensorstore raise bare Exception and others
            raise _CorruptCheckpoint(f"cannot read its metadata ({_brief(error)})") from error
        if saved_metadata != self.metadata:
            raise CheckpointError(
                f"checkpoint {step} in {self.directory} was saved with other metadata: "
                + _describe_differences(saved_metadata, self.metadata)
            )
        _check_fits_template(step, self.directory, stored, named_template)

        # Read the arrays
        abstract = {name: _abstract_leaf(leaf) for name, leaf in named_template.items()}
        try:
            with _quiet_orbax(self.log_path):
                restored = self._manager.restore(
                    step,
                    args=ocp.args.Composite(**{_STATE_ITEM: ocp.args.StandardRestore(abstract)}),
                )[_STATE_ITEM]
            if set(restored) != set(abstract):
                raise _CorruptCheckpoint(f"arrays {sorted(set(abstract) - set(restored))} missing")
        except _CorruptCheckpoint:
            raise
        except Exception as error:  # orbax and tensorstore raise bare Exception and others
            _collect_abandoned_reads()
            raise _CorruptCheckpoint(f"cannot read its arrays ({_brief(error)})") from error

        # Verify checksums and rebuild the template's leaf types
        leaves = []
        for name, template_leaf in named_template.items():
            if _sha256(restored[name]) != stored[name]["sha256"]:
                raise _CorruptCheckpoint(f"array {name!r} does not match its saved sha256")
            leaves.append(_from_stored(restored[name], template_leaf, stored[name]))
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


def _named_leaves(tree: Any) -> dict[str, Any]:
    """The leaves of ``tree`` by path name (``archive.genomes``), in flattening order."""
    named = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        name = jax.tree_util.keystr(path, simple=True, separator=".") or "state"
        if name in named:
            raise ValueError(f"two leaves of the state have the same path name {name!r}")
        named[name] = leaf
    return named


def _is_key(leaf: Any) -> bool:
    return hasattr(leaf, "dtype") and jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key)


def _to_stored(name: str, leaf: Any) -> tuple[Any, dict[str, Any]]:
    """One state leaf -> (array that orbax stores, its manifest entry)."""
    if isinstance(leaf, jax.ShapeDtypeStruct) or not isinstance(
        leaf, (jax.Array, np.ndarray, np.generic, *_SCALAR_TYPES)
    ):
        raise TypeError(
            f"state leaf {name!r} is a {type(leaf).__name__}; only jax/numpy arrays and"
            " scalars can be saved"
        )
    entry = {}
    if _is_key(leaf):
        entry["key_dtype"] = str(leaf.dtype)
        entry["prng_impl"] = str(jax.random.key_impl(leaf))
        array = jax.random.key_data(leaf)
    elif isinstance(leaf, jax.Array):
        array = leaf
    else:
        array = np.asarray(leaf)
    entry.update(shape=list(array.shape), dtype=str(array.dtype), sha256=_sha256(array))
    return array, entry


def _stored_signature(leaf: Any) -> dict[str, Any]:
    """What a template leaf must find in the manifest: stored shape, dtype and key dtype."""
    if _is_key(leaf):
        data = jax.eval_shape(jax.random.key_data, leaf)
        return {"shape": list(data.shape), "dtype": str(data.dtype), "key_dtype": str(leaf.dtype)}
    array = leaf if hasattr(leaf, "dtype") else np.asarray(leaf)
    return {"shape": list(array.shape), "dtype": str(np.dtype(array.dtype)), "key_dtype": None}


def _abstract_leaf(leaf: Any) -> Any:
    """The orbax restore target for one template leaf (numpy targets restore as numpy)."""
    if _is_key(leaf) or isinstance(leaf, (jax.Array, jax.ShapeDtypeStruct)):
        data = jax.eval_shape(jax.random.key_data, leaf) if _is_key(leaf) else leaf
        sharding = getattr(leaf, "sharding", None) or jax.sharding.SingleDeviceSharding(
            jax.local_devices()[0]
        )
        return jax.ShapeDtypeStruct(data.shape, data.dtype, sharding=sharding)
    return np.asarray(leaf)


def _from_stored(array: Any, template_leaf: Any, entry: dict[str, Any]) -> Any:
    """A restored array -> the kind of leaf the template has."""
    if _is_key(template_leaf):
        return jax.random.wrap_key_data(array, impl=entry["prng_impl"])
    if isinstance(template_leaf, (jax.Array, jax.ShapeDtypeStruct)):
        return array
    array = np.asarray(array)
    if isinstance(template_leaf, np.ndarray):
        return array
    if isinstance(template_leaf, np.generic):
        return array[()]
    return type(template_leaf)(array.item())


def _sha256(array: Any) -> str:
    if isinstance(array, jax.Array) and not array.is_fully_addressable:
        array = multihost_utils.process_allgather(array, tiled=True)  # all processes call this
    return hashlib.sha256(np.ascontiguousarray(np.asarray(array)).tobytes()).hexdigest()


# Metadata and manifest checks


def _normalize_metadata(metadata: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata as it reads back from JSON (tuples become lists, keys strings)."""
    if not isinstance(metadata, Mapping):
        raise TypeError(f"metadata must be a dict, got {type(metadata).__name__}")
    try:
        return json.loads(json.dumps(dict(metadata), allow_nan=False))
    except (TypeError, ValueError) as error:
        raise TypeError(f"metadata must be JSON-serializable: {error}") from error


def _parse_manifest(manifest: Any) -> dict[str, dict[str, Any]]:
    """Validates the manifest's layout; any surprise means the checkpoint is corrupted."""
    if not isinstance(manifest, dict) or manifest.get("format") != _MANIFEST_FORMAT:
        raise ValueError("not a manifest of a known format")
    leaves = manifest["leaves"]
    for name, entry in leaves.items():
        if not (
            isinstance(entry["shape"], list)
            and isinstance(entry["dtype"], str)
            and isinstance(entry["sha256"], str)
        ):
            raise ValueError(f"malformed manifest entry for {name!r}")
    return leaves


def _check_fits_template(
    step: int,
    directory: pathlib.Path,
    stored: dict[str, dict[str, Any]],
    named_template: dict[str, Any],
) -> None:
    """Raises CheckpointError unless the stored arrays match the template's names and types."""
    problems = []
    missing = [name for name in named_template if name not in stored]
    extra = [name for name in stored if name not in named_template]
    if missing:
        problems.append(f"missing from the checkpoint: {missing}")
    if extra:
        problems.append(f"not in the template: {extra}")
    for name, leaf in named_template.items():
        if name not in stored:
            continue
        expected = _stored_signature(leaf)
        entry = {"key_dtype": None, **stored[name]}
        if any(entry[field] != expected[field] for field in ("shape", "dtype", "key_dtype")):
            problems.append(
                f"{name} is {_describe_signature(entry)} in the checkpoint but"
                f" {_describe_signature(expected)} in the template"
            )
    if problems:
        raise CheckpointError(
            f"checkpoint {step} in {directory} does not fit the template state: "
            + "; ".join(problems)
        )


def _describe_signature(signature: dict[str, Any]) -> str:
    """``float32[100, 30]``, or ``key<fry> stored as uint32[2]`` for a typed key."""
    stored = f"{signature['dtype']}{signature['shape']}"
    return f"{signature['key_dtype']} stored as {stored}" if signature["key_dtype"] else stored


def _describe_differences(saved: Any, expected: Any) -> str:
    """One line naming each differing entry: ``sim.timestep_s=0.001 (this run: 0.0002)``."""
    saved_flat, expected_flat = _flatten_dict(saved), _flatten_dict(expected)
    missing = object()
    parts = []
    for name in sorted(set(saved_flat) | set(expected_flat)):
        saved_value = saved_flat.get(name, missing)
        expected_value = expected_flat.get(name, missing)
        if saved_value != expected_value:
            show = lambda value: "absent" if value is missing else repr(value)  # noqa: E731
            parts.append(f"{name}={show(saved_value)} (this run: {show(expected_value)})")
    return "; ".join(parts) or "the metadata differs"


def _flatten_dict(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict) and value:
        flat = {}
        for key, item in value.items():
            flat.update(_flatten_dict(item, f"{prefix}{key}."))
        return flat
    return {prefix.rstrip(".") or "metadata": value}


def _brief(error: BaseException) -> str:
    """An exception as one short line (tensorstore messages run over many lines). Where the
    cut drops the operating system's reason (tensorstore puts "No space left on device
    [os_error_code='28']" after long paths), the reason is kept."""
    text = " ".join(str(error).split()).split(" See full TensorStore details")[0]
    brief = f"{type(error).__name__}: {text[:160]}{'...' if len(text) > 160 else ''}"
    reason = (re.search(r"(?:OS error|Errno) \d+\]?:? ?[A-Za-z][^\]\"':]*", text)
              or re.search(r"[A-Za-z][A-Za-z ]*[A-Za-z] \[os_error_code='?\d+'?\]", text))
    if reason and reason.group(0) not in brief:
        brief += f" ({reason.group(0).strip()})"
    return brief


#: Where orbax's own error reports of a run go (its tracebacks), instead of the terminal.
ORBAX_LOG = "orbax.log"


class _DivertToFile(logging.Filter):
    """Drops every record from the terminal, appending those of ERROR and above to a file (its
    writes may fail too, on a full disk: then the records are lost, quietly)."""

    def __init__(self, path: pathlib.Path | None):
        super().__init__()
        self.path = path

    def filter(self, record: logging.LogRecord) -> bool:
        if self.path is not None and record.levelno >= logging.ERROR:
            try:
                with open(self.path, "a") as f:
                    f.write(logging.Formatter("%(asctime)s %(levelname)s %(message)s")
                            .format(record) + "\n")
            except OSError:
                pass
        return False


@contextlib.contextmanager
def _quiet_orbax(log_path: pathlib.Path | None = None) -> Iterator[None]:
    """Keeps orbax's absl logging off the terminal during our calls: INFO and WARNING chatter
    goes, errors (whose causes reach the caller as one-line exceptions) go to `log_path`."""
    logger = logging.getLogger("absl")
    level = logger.level
    logger.setLevel(max(level, logging.ERROR))
    divert = _DivertToFile(log_path)
    logger.addFilter(divert)
    try:
        yield
    finally:
        logger.removeFilter(divert)
        logger.setLevel(level)


def _collect_abandoned_reads() -> None:
    """Collects the array reads orbax abandons when one read fails, without their tracebacks.

    orbax 0.12.13 (``serialization._read_array_index_and_device_put``) turns any BaseException,
    GeneratorExit included, into an Exception, so each sibling read left suspended by a failed
    restore prints "Exception ignored in: <coroutine ...>" whenever it is garbage collected.
    Collect them now and drop exactly those reports.
    """
    previous_hook = sys.unraisablehook

    def hook(unraisable):
        if getattr(unraisable.object, "__qualname__", None) != "_read_array_index_and_device_put":
            previous_hook(unraisable)

    sys.unraisablehook = hook
    try:
        gc.collect()
    finally:
        sys.unraisablehook = previous_hook
