"""Traced generation steps kept on disk, so that a rerun or a resume skips tracing.

With JAX's persistent compilation cache warm, most of what making the generation step runnable
still costs is tracing the Python into a program (7.9 of 10.2 s on an H100, 7.3 of 8.7 s on a
2-core CPU, experiments/PERF.md). `compile_stored` stores the traced program (`jax.export`,
StableHLO) beside the compilation cache, in its folder's `pinojax-programs/`, and reads it back
the next time the same step is asked for. Both paths then compile the stored program, so a run
computes the same bits whether its program was traced now or earlier. The folder is trusted as
the compilation cache is (a stored file is unpickled): keep it the user's own.

A stored program is only reused under a key of everything its trace read:
- the problem's `program_settings()` (an opt-in: a problem whose settings are None, the
  default, is always traced), its type, name, objectives and `fingerprint()`;
- the shapes, dtypes and static settings of the step's inputs (population, seeds, GA sizes);
- the JAX, jaxlib and MuJoCo versions, the platform and device kind, and JAX's configuration;
- the contents of every Python file that may have shaped it: pinojax's own and every module
  loaded from outside the Python installation (the experiment scripts, a user's problem or
  robot). Any change to one of them traces anew.
In an interactive session (no `__main__.__file__`: Jupyter, the REPL) nothing is stored or
reused, since a cell may have defined or changed what the trace calls. Only single-process,
unsharded steps are stored. A file that cannot be read back is ignored and written again.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import pickle
import site
import sys
import sysconfig
import time
from pathlib import Path

import jax
import jaxlib
from jax import export

import pinojax

FOLDER = "pinojax-programs"


def _installed_roots() -> list[Path]:
    """Folders of the Python installation: what lives there is not the user's code."""
    roots = {sys.prefix, sys.base_prefix, sys.exec_prefix, sysconfig.get_paths()["stdlib"],
             *site.getsitepackages()}
    user = site.getusersitepackages()
    if isinstance(user, str):
        roots.add(user)
    return [Path(root).resolve() for root in roots]


def source_digest() -> str | None:
    """sha256 of pinojax's Python files and of every loaded module outside the installation,
    or None in an interactive session."""
    if getattr(sys.modules.get("__main__"), "__file__", None) is None:
        return None
    package = Path(pinojax.__file__).resolve().parent
    files = set(package.rglob("*.py"))
    roots = _installed_roots()
    for module in list(sys.modules.values()):
        name = getattr(module, "__file__", None)
        if not name or not name.endswith(".py"):
            continue
        path = Path(name).resolve()
        if not any(path.is_relative_to(root) for root in roots):
            files.add(path)
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(str(path).encode())
        try:
            digest.update(path.read_bytes())
        except OSError:
            return None
    return digest.hexdigest()


def _distribution_version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def program_key(problem, in_tree, in_avals) -> str | None:
    """The stored program's name for this step, or None if it must be traced."""
    settings = problem.program_settings()
    if settings is None or jax.process_count() > 1:
        return None
    sources = source_digest()
    if sources is None:
        return None
    device = jax.devices()[0]
    parts = {
        "problem": [type(problem).__module__, type(problem).__qualname__, problem.name,
                    list(problem.objectives), problem.fingerprint(), settings],
        "inputs": [str(in_tree), [str(aval) for aval in in_avals]],
        # MuJoCo's only where it is loaded: a problem without it cannot depend on it.
        "versions": [jax.__version__, jaxlib.__version__,
                     getattr(sys.modules.get("mujoco"), "__version__", None),
                     _distribution_version("evosax")],  # the evolution strategies' methods
        "device": [device.platform, device.device_kind, len(jax.devices())],
        "jax_config": sorted((name, repr(value)) for name, value in jax.config.values.items()),
        "sources": sources,
    }
    text = json.dumps(parts, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _path(key: str) -> Path | None:
    folder = jax.config.jax_compilation_cache_dir
    if not folder or not jax.config.jax_enable_compilation_cache:
        return None
    return Path(folder) / FOLDER / f"{key}.bin"


def _abstract(x) -> jax.ShapeDtypeStruct:
    """The shape and dtype of a leaf (an array, a ShapeDtypeStruct or a Python scalar, whose
    weak type is kept so that the program promotes it as a trace would)."""
    if isinstance(x, jax.ShapeDtypeStruct):
        return jax.ShapeDtypeStruct(x.shape, x.dtype, weak_type=x.weak_type)
    aval = jax.typeof(x)
    return jax.ShapeDtypeStruct(aval.shape, aval.dtype, weak_type=aval.weak_type)


class FlatStep:
    """A compiled program of flat leaves, called like the function it was traced from."""

    def __init__(self, compiled, out_tree):
        self.compiled, self.out_tree = compiled, out_tree

    def __call__(self, *args):
        out = self.compiled(*jax.tree_util.tree_leaves(args))
        return jax.tree_util.tree_unflatten(self.out_tree, out)


def compile_stored(function, problem, *args):
    """(`function` compiled for `args`, trace s, XLA s), its program read from the store or
    traced and stored; None where no program may be stored (see the module's docstring), and
    the caller compiles as usual.

    The compiled step is called like `function(*args)`. A program that cannot be exported
    (e.g. a custom call without a compatibility guarantee) is compiled from its trace.
    """
    t0 = time.perf_counter()
    leaves, in_tree = jax.tree_util.tree_flatten(args)
    avals = [_abstract(x) for x in leaves]
    key = program_key(problem, in_tree, avals)
    path = None if key is None else _path(key)
    if path is None:
        return None
    stored = _read(path)
    if stored is None:
        out = {}

        def flat(*flat_args):
            result = function(*jax.tree_util.tree_unflatten(in_tree, flat_args))
            leaves_out, out["tree"] = jax.tree_util.tree_flatten(result)
            return leaves_out

        try:
            exported = export.export(jax.jit(flat))(*avals)
            blob = exported.serialize()
        except Exception:  # what export cannot serialise; an error of the trace itself
            lowered = jax.jit(flat).lower(*avals)  # comes back from here
            t1 = time.perf_counter()
            compiled = lowered.compile()
            return FlatStep(compiled, out["tree"]), t1 - t0, time.perf_counter() - t1
        stored = (exported, out["tree"])
        _write(path, blob, out["tree"])
    exported, out_tree = stored
    t1 = time.perf_counter()
    compiled = jax.jit(exported.call).lower(*exported.in_avals).compile()
    return FlatStep(compiled, out_tree), t1 - t0, time.perf_counter() - t1


def _read(path: Path):
    """(program, output tree) stored at `path`, or None if there is none or it is unreadable."""
    if not path.is_file():
        return None
    try:
        blob, out_tree = pickle.loads(path.read_bytes())
        return export.deserialize(blob), out_tree
    except Exception:  # a broken or foreign file: trace anew and replace it
        return None


def _write(path: Path, blob: bytes, out_tree) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_bytes(pickle.dumps((blob, out_tree)))
        os.replace(partial, path)
    except OSError:
        pass  # a read-only cache: the run goes on, the next one traces again
