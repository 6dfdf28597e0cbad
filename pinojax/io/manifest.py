"""What a checkpoint stores of each leaf of the state, and the checks it is read back under.

The state pytree is stored flattened, one named array per leaf (the leaf's path, e.g.
``archive.genomes``), so the files need none of our classes to be read; a typed PRNG key is
stored as its ``key_data`` with its implementation's name. Beside the arrays a checkpoint keeps a
manifest: per array its shape, dtype, key type and sha256. Orbax checks neither contents nor
types on restore; the manifest is what lets a run tell a checkpoint that was cut short or
damaged on disk (the sha256 differs: skip it, fall back to an earlier one) from one that belongs
to another run (the shapes or types differ: a one-line error), before a single array is used.
"""

import hashlib
import json
from collections.abc import Mapping
from typing import Any

import jax
import numpy as np
from jax.experimental import multihost_utils

#: The manifest's layout version.
FORMAT = 1
SCALAR_TYPES = (bool, int, float, complex)


def named_leaves(tree: Any) -> dict[str, Any]:
    """The leaves of ``tree`` by path name (``archive.genomes``), in flattening order."""
    named = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        name = jax.tree_util.keystr(path, simple=True, separator=".") or "state"
        if name in named:
            raise ValueError(f"two leaves of the state have the same path name {name!r}")
        named[name] = leaf
    return named


def is_key(leaf: Any) -> bool:
    return hasattr(leaf, "dtype") and jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key)


def to_stored(name: str, leaf: Any) -> tuple[Any, dict[str, Any]]:
    """One state leaf -> (array that orbax stores, its manifest entry)."""
    if isinstance(leaf, jax.ShapeDtypeStruct) or not isinstance(
        leaf, (jax.Array, np.ndarray, np.generic, *SCALAR_TYPES)
    ):
        raise TypeError(
            f"state leaf {name!r} is a {type(leaf).__name__}; only jax/numpy arrays and"
            " scalars can be saved"
        )
    entry = {}
    if is_key(leaf):
        entry["key_dtype"] = str(leaf.dtype)
        entry["prng_impl"] = str(jax.random.key_impl(leaf))
        array = jax.random.key_data(leaf)
    elif isinstance(leaf, jax.Array):
        array = leaf
    else:
        array = np.asarray(leaf)
    entry.update(shape=list(array.shape), dtype=str(array.dtype), sha256=sha256(array))
    return array, entry


def stored_signature(leaf: Any) -> dict[str, Any]:
    """What a template leaf must find in the manifest: stored shape, dtype and key dtype."""
    if is_key(leaf):
        data = jax.eval_shape(jax.random.key_data, leaf)
        return {"shape": list(data.shape), "dtype": str(data.dtype), "key_dtype": str(leaf.dtype)}
    array = leaf if hasattr(leaf, "dtype") else np.asarray(leaf)
    return {"shape": list(array.shape), "dtype": str(np.dtype(array.dtype)), "key_dtype": None}


def abstract_leaf(leaf: Any) -> Any:
    """The orbax restore target for one template leaf (numpy targets restore as numpy)."""
    if is_key(leaf) or isinstance(leaf, (jax.Array, jax.ShapeDtypeStruct)):
        data = jax.eval_shape(jax.random.key_data, leaf) if is_key(leaf) else leaf
        sharding = getattr(leaf, "sharding", None) or jax.sharding.SingleDeviceSharding(
            jax.local_devices()[0]
        )
        return jax.ShapeDtypeStruct(data.shape, data.dtype, sharding=sharding)
    return np.asarray(leaf)


def from_stored(array: Any, template_leaf: Any, entry: dict[str, Any]) -> Any:
    """A restored array -> the kind of leaf the template has."""
    if is_key(template_leaf):
        return jax.random.wrap_key_data(array, impl=entry["prng_impl"])
    if isinstance(template_leaf, (jax.Array, jax.ShapeDtypeStruct)):
        return array
    array = np.asarray(array)
    if isinstance(template_leaf, np.ndarray):
        return array
    if isinstance(template_leaf, np.generic):
        return array[()]
    return type(template_leaf)(array.item())


def sha256(array: Any) -> str:
    if isinstance(array, jax.Array) and not array.is_fully_addressable:
        array = multihost_utils.process_allgather(array, tiled=True)  # all processes call this
    return hashlib.sha256(np.ascontiguousarray(np.asarray(array)).tobytes()).hexdigest()


# -- metadata and manifest checks ---------------------------------------------------------------

def normalize_metadata(metadata: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata as it reads back from JSON (tuples become lists, keys strings)."""
    if not isinstance(metadata, Mapping):
        raise TypeError(f"metadata must be a dict, got {type(metadata).__name__}")
    try:
        return json.loads(json.dumps(dict(metadata), allow_nan=False))
    except (TypeError, ValueError) as error:
        raise TypeError(f"metadata must be JSON-serializable: {error}") from error


def parse_manifest(manifest: Any) -> dict[str, dict[str, Any]]:
    """Validates the manifest's layout; any surprise means the checkpoint is corrupted."""
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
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


def template_mismatches(stored: dict[str, dict[str, Any]],
                        named_template: dict[str, Any]) -> list[str]:
    """What keeps the stored arrays (manifest entries by name) from filling the template's
    leaves: missing and extra names, and each leaf whose shape, dtype or key type differs.
    Empty when they fit."""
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
        expected = stored_signature(leaf)
        entry = {"key_dtype": None, **stored[name]}
        if any(entry[field] != expected[field] for field in ("shape", "dtype", "key_dtype")):
            problems.append(
                f"{name} is {describe_signature(entry)} in the checkpoint but"
                f" {describe_signature(expected)} in the template"
            )
    return problems


def describe_signature(signature: dict[str, Any]) -> str:
    """``float32[100, 30]``, or ``key<fry> stored as uint32[2]`` for a typed key."""
    stored = f"{signature['dtype']}{signature['shape']}"
    return f"{signature['key_dtype']} stored as {stored}" if signature["key_dtype"] else stored


def describe_differences(saved: Any, expected: Any) -> str:
    """One line naming each differing entry: ``sim.timestep_s=0.001 (this run: 0.0002)``."""
    saved_flat, expected_flat = flatten_dict(saved), flatten_dict(expected)
    missing = object()
    parts = []
    for name in sorted(set(saved_flat) | set(expected_flat)):
        saved_value = saved_flat.get(name, missing)
        expected_value = expected_flat.get(name, missing)
        if saved_value != expected_value:
            show = lambda value: "absent" if value is missing else repr(value)  # noqa: E731
            parts.append(f"{name}={show(saved_value)} (this run: {show(expected_value)})")
    return "; ".join(parts) or "the metadata differs"


def flatten_dict(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict) and value:
        flat = {}
        for key, item in value.items():
            flat.update(flatten_dict(item, f"{prefix}{key}."))
        return flat
    return {prefix.rstrip(".") or "metadata": value}
