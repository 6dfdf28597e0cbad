"""Batched LAPACK calls on the CPU, split so that jaxlib never fans them out (a deadlock).

jaxlib's released CPU kernels (read in 0.10.2 and 0.11.0: `jaxlib/cpu/lapack_kernels.cc`) run a
batched Cholesky, triangular solve or LU factorization in pieces on XLA's intra-op thread pool
once the batch holds at least `MIN_WORK_PER_TASK` flops, and the calling thread waits for the
pieces without running any of them. When as many such calls run at once as the pool has threads,
every thread waits and the program hangs. MJX's step has two independent Cholesky factorizations
(the mass matrix for the constraint solver, and M + h D for Euler's implicit damping), so on a
2-core machine the hang needs only two batches above the threshold at the same time: 147 biped
robots (16 DOF), or 19 PINO humanoids (32 DOF; measured from 64 on). Later jaxlib sources run
these calls inline, and then the split costs only a few more calls.

`install` replaces the CPU lowering of those primitives by one that splits a batch above the
threshold into static slices below it, each of which jaxlib runs inline on the thread that
called it; independent slices are still free to run in parallel as separate XLA thunks. Every
matrix is factored by the same LAPACK routine as before, so the results are bit-for-bit those of
a single call. Batches below the threshold (the biped's default population of 100) lower exactly
as before. GPUs and other backends are untouched.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax._src.interpreters import mlir
from jax._src.lax import linalg

#: jaxlib's kMinWorkPerTask: a batched call of fewer flops than this runs inline.
MIN_WORK_PER_TASK = 200_000


def cholesky_cost(avals_in, params) -> int:
    """jaxlib's flop estimate of one (n, n) Cholesky factorization: n^3 / 3."""
    n = avals_in[0].shape[-1]
    return n * n * n // 3


def triangular_solve_cost(avals_in, params) -> int:
    """jaxlib's flop estimate of one triangular solve: rows x cols of b times a's side."""
    rows, cols = avals_in[1].shape[-2:]
    return rows * cols * (rows if params["left_side"] else cols)


def lu_cost(avals_in, params) -> int:
    """jaxlib's flop estimate of one (m, n) LU factorization: m n min(m, n)."""
    rows, cols = avals_in[0].shape[-2:]
    return rows * cols * min(rows, cols)


def chunk_size(batch: int, cost: int) -> int:
    """The largest slice of a batch of `batch` matrices that jaxlib runs inline."""
    if batch * cost < MIN_WORK_PER_TASK:
        return batch
    return max(1, (MIN_WORK_PER_TASK - 1) // max(cost, 1))


def _split_rule(primitive, cpu_rule, cost_fn):
    """A CPU lowering of `primitive` that calls `cpu_rule` on slices below the threshold."""

    def rule(ctx, *operands, **params):
        batch_shape = ctx.avals_in[0].shape[:-2]
        batch = math.prod(batch_shape)
        chunk = chunk_size(batch, cost_fn(ctx.avals_in, params))
        if chunk >= batch:
            return cpu_rule(ctx, *operands, **params)

        def split(*xs):
            flat = [x.reshape((batch,) + x.shape[len(batch_shape):]) for x in xs]
            pieces = [primitive.bind(*(x[i:i + chunk] for x in flat), **params)
                      for i in range(0, batch, chunk)]
            if not primitive.multiple_results:
                pieces = [[p] for p in pieces]
            outs = [jnp.concatenate(parts) for parts in zip(*pieces)]
            outs = [o.reshape(batch_shape + o.shape[1:]) for o in outs]
            return outs if primitive.multiple_results else outs[0]

        return mlir.lower_fun(split, multiple_results=primitive.multiple_results)(
            ctx, *operands)

    return rule


_COSTS = ((linalg.cholesky_p, cholesky_cost),
          (linalg.triangular_solve_p, triangular_solve_cost),
          (linalg.lu_p, lu_cost))
_cpu_rules: dict = {}  # jaxlib's own CPU lowerings, captured by the first `install`


def install() -> None:
    """Register the splitting CPU lowerings (idempotent; call before tracing)."""
    for primitive, cost_fn in _COSTS:
        if primitive not in _cpu_rules:
            _cpu_rules[primitive] = mlir._platform_specific_lowerings["cpu"][primitive].rule
        mlir.register_lowering(primitive, _split_rule(primitive, _cpu_rules[primitive], cost_fn),
                               platform="cpu")
