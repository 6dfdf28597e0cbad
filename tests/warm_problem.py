"""A plug-in problem with a warm-up, as the robot problems have: ZDT1 whose `warm_up` runs a
loop inside XLA for PINOJAX_WARM_UP_ITERATIONS iterations (none unless set), in the thread
the runner starts for it. The fault tests stop runs while it is still inside XLA."""

import os

import jax
import jax.numpy as jnp

from zdt_problem import ZDT1


class WarmZDT1(ZDT1):
    def warm_up(self, genes) -> None:
        iterations = int(os.environ.get("PINOJAX_WARM_UP_ITERATIONS", "0"))
        if iterations:
            loop = jax.jit(lambda x: jax.lax.fori_loop(
                0, iterations, lambda i, v: v * 1.000001 + 1e-9, x))
            loop(jnp.float32(genes[0])).block_until_ready()


def make(config) -> WarmZDT1:
    return WarmZDT1(objectives=config.objectives)
