"""The stored generation step (`pinojax.program_cache`): a stored program gives the traced one's
bits, and its key changes with whatever could change the trace.

The programs here are ZDT1's (`zdt_problem.py`), which compile in a second or two.
"""

import dataclasses
import sys

import jax
import numpy as np
import pytest

from pinojax import evolve, program_cache, runner
from pinojax.config import GAConfig
from zdt_problem import ZDT1


class StoredZDT1(ZDT1):
    """ZDT1 with the opt-in that lets its traced step be stored."""

    def __init__(self, genes=8, scale=1.0):
        super().__init__(genes)
        self.scale = scale

    def program_settings(self):
        return {"scale": self.scale}


GA = GAConfig(population_size=8, num_elites=2)


@pytest.fixture
def store(tmp_path, monkeypatch):
    """A fresh cache folder, and a script's session (the store is off in interactive ones)."""
    folder = tmp_path / program_cache.FOLDER
    monkeypatch.setattr(program_cache, "_path", lambda key: folder / f"{key}.bin")
    monkeypatch.setattr(sys.modules["__main__"], "__file__", __file__, raising=False)
    return folder


def _step_args(problem, seeds=1):
    state = runner._initial_states(0, seeds, GA, problem.genome.size, len(problem.objectives))
    return state, jax.eval_shape(lambda: state)


def _stored(problem, avals):
    function = lambda s, g: evolve.seeds_generation_step(s, g, problem=problem)  # noqa: E731
    return program_cache.compile_stored(function, problem, avals, GA)


@pytest.mark.slow  # compiles programs of its own (a minute on 2 cores)
def test_a_stored_step_is_read_back_and_computes_the_traced_bits(store):
    problem = StoredZDT1()
    state, avals = _step_args(problem)
    first, _, _ = _stored(problem, avals)
    (path,) = store.iterdir()
    written = path.stat().st_mtime_ns
    second, _, _ = _stored(problem, avals)
    assert path.stat().st_mtime_ns == written  # read, not written again
    plain = jax.jit(lambda s, g: evolve.seeds_generation_step(s, g, problem=problem))
    expected = plain(state, GA)
    for step in (first, second):
        got = step(state, GA)
        assert jax.tree_util.tree_structure(got) == jax.tree_util.tree_structure(expected)
        for a, b in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(expected)):
            if jax.dtypes.issubdtype(a.dtype, jax.dtypes.prng_key):
                a, b = jax.random.key_data(a), jax.random.key_data(b)
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_the_key_changes_with_the_settings_the_shapes_and_the_sources(store, tmp_path,
                                                                      monkeypatch):
    problem = StoredZDT1()
    _, avals = _step_args(problem)
    leaves, tree = jax.tree_util.tree_flatten((avals, GA))
    shapes = [program_cache._abstract(x) for x in leaves]
    key = program_cache.program_key(problem, tree, shapes)
    assert key == program_cache.program_key(StoredZDT1(), tree, shapes)
    assert key != program_cache.program_key(StoredZDT1(scale=2.0), tree, shapes)
    other = jax.tree_util.tree_flatten((avals, dataclasses.replace(GA, population_size=16)))[1]
    assert key != program_cache.program_key(problem, other, shapes)
    assert key != program_cache.program_key(problem, tree, shapes[:-1])
    # A module loaded from outside the installation counts with its contents.
    module = tmp_path / "user_module_for_the_key.py"
    module.write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    __import__("user_module_for_the_key")
    try:
        with_module = program_cache.program_key(problem, tree, shapes)
        module.write_text("X = 2\n")
        assert program_cache.program_key(problem, tree, shapes) != with_module
    finally:
        del sys.modules["user_module_for_the_key"]


def test_nothing_is_stored_without_the_opt_in_or_in_an_interactive_session(store,
                                                                           monkeypatch):
    _, avals = _step_args(ZDT1())
    assert _stored(ZDT1(), avals) is None
    monkeypatch.delattr(sys.modules["__main__"], "__file__")
    assert _stored(StoredZDT1(), avals) is None
    assert not store.exists()


def test_a_broken_stored_file_is_traced_again_and_replaced(store):
    problem = StoredZDT1()
    state, avals = _step_args(problem)
    _stored(problem, avals)
    (path,) = store.iterdir()
    path.write_bytes(b"not a program")
    step, _, _ = _stored(problem, avals)
    assert path.read_bytes() != b"not a program"
    new_state, _ = step(state, GA)
    assert new_state.population.shape == state.population.shape


def test_a_step_that_cannot_be_exported_is_compiled_from_its_trace(store, monkeypatch):
    def refuse(*args, **kwargs):
        raise ValueError("Cannot serialize code with custom calls")

    monkeypatch.setattr(program_cache.export, "export", refuse)
    problem = StoredZDT1()
    state, avals = _step_args(problem)
    step, _, _ = _stored(problem, avals)
    assert not store.exists()
    new_state, metrics = step(state, GA)
    assert new_state.population.shape == state.population.shape
    assert np.all(np.isfinite(np.asarray(metrics["fitness/best"])))
