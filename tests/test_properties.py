"""Property-based tests (hypothesis) of the genome decoder and the GA operators: genes stay in
[0, 1], decoded values stay in their physical ranges, shapes and dtypes are kept."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pinojax.config import GAConfig
from pinojax.ga import blx_alpha, crossover, gaussian_mutation, next_generation, selection
from pinojax.problems.coevolution import LAYOUT, decode
from pinojax.robots import BIPED10

GENES = LAYOUT.size
# No subnormal genes: XLA on CPU flushes them to zero (a gene of 1e-308 comes back 0.0)
unit = st.floats(0.0, 1.0, allow_nan=False, allow_subnormal=False)
genomes = arrays(np.float64, (GENES,), elements=unit)
keys = st.integers(0, 2**31 - 1)
rates = st.floats(0.0, 1.0, allow_nan=False)
# Few examples: every one runs jitted code on CPU, and shapes are fixed so nothing recompiles
CHECKS = settings(max_examples=25, deadline=None)


@CHECKS
@given(genomes)
def test_decoded_values_lie_in_their_ranges(genes):
    for segment, values in zip(LAYOUT.segments, LAYOUT.decode(genes).values()):
        assert values.shape == (segment.size,)
        assert np.all(values >= segment.low - 1e-12) and np.all(values <= segment.high + 1e-12)
    phenotype = decode(jnp.asarray(genes), BIPED10.spec)
    lengths = np.asarray(phenotype.lengths_m)
    assert lengths.shape == (3,) and np.all(lengths > 0)
    assert abs(lengths[0] + 2 * (lengths[1] + lengths[2]) - BIPED10.spec.total_length_m) < 1e-12
    BIPED10.spec.validate_lengths(lengths)  # a body the MJCF generator accepts
    assert np.all(np.isfinite(np.asarray(phenotype.initial.joint_angles_rad)))
    assert phenotype.initial.joint_angles_rad.dtype == jnp.float64


_blx = jax.jit(blx_alpha)
_cross = jax.jit(crossover)
_mutate = jax.jit(gaussian_mutation)


@CHECKS
@given(keys, genomes, genomes, st.floats(0.0, 10.0, allow_nan=False), rates)
def test_crossover_children_are_genomes_in_the_unit_cube(key, a, b, alpha, rate):
    for child in (_blx(jax.random.key(key), a, b, alpha),
                  _cross(jax.random.key(key), a, b, rate, alpha)):
        child = np.asarray(child)
        assert child.shape == a.shape and child.dtype == a.dtype
        assert np.all((child >= 0) & (child <= 1))
    # Without extension a child lies between its parents, gene by gene
    child = np.asarray(_blx(jax.random.key(key), a, b, 0.0))
    assert np.all(child >= np.minimum(a, b) - 1e-12) and np.all(child <= np.maximum(a, b) + 1e-12)


@CHECKS
@given(keys, genomes, rates, st.floats(0.0, 10.0, allow_nan=False))
def test_mutation_keeps_genes_in_the_unit_cube(key, genes, rate, scale):
    child = np.asarray(_mutate(jax.random.key(key), genes, rate, scale))
    assert child.shape == genes.shape and child.dtype == genes.dtype
    assert np.all((child >= 0) & (child <= 1))
    unchanged = np.asarray(_mutate(jax.random.key(key), genes, 0.0, scale))
    np.testing.assert_array_equal(unchanged, genes)


POPULATION = 12


@CHECKS
@given(keys, arrays(np.float64, (POPULATION, GENES), elements=unit),
       arrays(np.float64, (POPULATION, 2), elements=st.floats(-1e6, 1e6) | st.just(-np.inf)),
       st.sampled_from(sorted(selection.SCHEMES)))
def test_next_generation_keeps_shape_dtype_range_and_elites(key, population, fitness, scheme):
    config = GAConfig(population_size=POPULATION, num_elites=2, selection=scheme)
    children = np.asarray(next_generation(jax.random.key(key), jnp.asarray(population),
                                          jnp.asarray(fitness), config,
                                          selection.get(scheme)))
    assert children.shape == population.shape and children.dtype == population.dtype
    assert np.all((children >= 0) & (children <= 1))
    best = np.argmax(np.where(np.isfinite(fitness[:, 0]), fitness[:, 0], -np.inf))
    assert any(np.array_equal(children[k], population[best]) for k in range(2))
