"""The CPU factorizations split below jaxlib's thread-pool fan-out (`pinojax.engine._cpu_linalg`)."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.engine import _cpu_linalg

_cpu_linalg.install()  # as importing pinojax.engine._mjx does

N, BATCH = 16, 300   # a batch of 16 x 16 matrices above the threshold for every routine


def factor_and_solve(a, b):
    """MJX's linear algebra on a batch: Cholesky, its solve, and an inverse (LU)."""
    c = jax.scipy.linalg.cho_factor(a)
    return c[0], jax.scipy.linalg.cho_solve(c, b[..., None])[..., 0], jnp.linalg.inv(a)


def spd_batch(batch):
    """`batch` symmetric positive definite (N, N) matrices and right-hand sides (N,)."""
    x = np.random.default_rng(0).normal(size=(batch, N, N))
    b = np.random.default_rng(1).normal(size=(batch, N))
    return x @ x.transpose(0, 2, 1) + N * np.eye(N), b


def lapack_batches(hlo: str, routine: str) -> list[int]:
    """The batch size of every call to the LAPACK `routine` (e.g. "potrf") in StableHLO text."""
    calls = re.findall(rf"custom_call @lapack_d{routine}_ffi\((.*?)\) .*?: \((tensor<[^>]*>)", hlo)
    return [int(np.prod([int(d) for d in shape[len("tensor<"):].split("x")[:-3]] or [1]))
            for _, shape in calls]


def test_chunk_size_keeps_every_slice_below_the_threshold():
    assert _cpu_linalg.chunk_size(100, 1365) == 100             # the biped's population: one call
    for batch, cost in [(147, 1365), (64, 10922), (1000, 256), (5, 10**6)]:
        chunk = _cpu_linalg.chunk_size(batch, cost)
        assert 1 <= chunk < batch
        assert chunk == 1 or chunk * cost < _cpu_linalg.MIN_WORK_PER_TASK


@pytest.mark.skipif(jax.default_backend() != "cpu", reason="a CPU lowering")
def test_large_batches_are_split_into_calls_below_the_threshold():
    a, b = spd_batch(BATCH)
    hlo = jax.jit(factor_and_solve).lower(a, b).as_text()
    costs = {"potrf": N**3 // 3, "getrf": N**3}
    for routine, cost in costs.items():
        batches = lapack_batches(hlo, routine)
        assert sum(batches) == BATCH and len(batches) > 1, (routine, batches)
        assert all(n * cost < _cpu_linalg.MIN_WORK_PER_TASK for n in batches)
    assert hlo.count("lapack_dtrsm_ffi(") > 2


@pytest.mark.skipif(jax.default_backend() != "cpu", reason="a CPU lowering")
def test_split_calls_give_the_results_of_one_call():
    a, b = spd_batch(BATCH)
    split = jax.jit(factor_and_solve)(a, b)
    # Per matrix, one call of the same routine: what the unsplit batch computes.
    one = [jax.jit(factor_and_solve)(a[i:i + 1], b[i:i + 1]) for i in (0, 137, BATCH - 1)]
    for k, i in enumerate((0, 137, BATCH - 1)):
        for s, o in zip(split, one[k]):
            np.testing.assert_array_equal(np.asarray(s)[i], np.asarray(o)[0])
    small = jax.jit(factor_and_solve).lower(*spd_batch(4)).as_text()
    assert lapack_batches(small, "potrf") == [4]                 # below the threshold: unchanged
