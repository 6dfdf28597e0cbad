"""Evolution strategies on the GA's genome, as `pinojax.ga.algorithms` entries.

    openai_es  OpenAI-ES (Salimans et al. 2017): antithetic Gaussian samples around a mean,
               centred-rank fitness shaping, the mean moved by optax's Adam along the
               estimated gradient; sigma fixed (`GAConfig.es_sigma`). `es` is the same.
    pgpe       PGPE (Sehnke et al. 2010): antithetic samples, centred ranks, the mean moved
               by Adam, one sigma per gene adapted by its own gradient (each step at most
               20 % of it).
    snes       separable NES (Schaul et al. 2011): rank weights, the mean moved by the
               natural gradient (SGD at rate 1), one sigma per gene adapted multiplicatively.
    cma_es     CMA-ES (Hansen 2016): weighted recombination, a full covariance matrix and
               cumulative step-size adaptation.

The methods themselves are evosax's (`evosax.algorithms`): pure JAX with explicit state and
init/ask/tell, so a generation of an ES stays one compiled step, vmaps over seeds and
checkpoints like the GA (the strategy's state is a pytree of arrays carried in
`EvolutionState.archive`). What this module adds is the fit to pinojax's loop:

- Genes live in [0, 1]. An ES samples unbounded; the population evaluated is the sample
  clipped to [0, 1], and the strategy is told the unclipped sample it drew (kept in the
  archive as `samples`), so its update is the one its method prescribes.
- The first population of a run is the loop's uniform random one. Its best genome is where
  the strategy starts (its mean); from generation 1 on the population is the strategy's.
- Fitness is maximized by the first objective; evosax minimizes, so it is told the negative.
  A diverged robot (-inf) ranks last. With several objectives the others are recorded, and
  the history's front is the generation's non-dominated designs, but only the first steers.

evosax is an optional dependency (`pip install 'pinojax[es]'`); it is imported when an ES is
first used.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from pinojax.ga.bred import Bred
from pinojax.ga.operators import primary, sanitize_fitness
from pinojax.ga.pareto import first_occurrences, non_dominated_mask

#: The strategies by name (`GAConfig.algorithm`) -> evosax class name.
STRATEGIES = {"es": "Open_ES", "openai_es": "Open_ES", "pgpe": "PGPE", "snes": "SNES",
              "cma_es": "CMA_ES"}
#: Strategies that draw antithetic pairs and so need an even population.
ANTITHETIC = ("es", "openai_es", "pgpe")


def _evosax():
    try:
        import evosax.algorithms
    except ImportError:
        raise ValueError("evolution strategies need evosax: pip install 'pinojax[es]' "
                         "(or pip install evosax)") from None
    return evosax.algorithms


def strategy(name: str, population_size: int, genome_size: int, sigma: float,
             learning_rate: float):
    """The evosax strategy `name` for P genomes of G genes, and its parameters.

    Built anew for every trace: evosax compiles ask and tell with the strategy object as a
    static argument, and one object shared by two programs (two problems of one process) made
    the second program's executable expect the first one's constants."""
    import optax

    algorithms = _evosax()
    solution = jnp.zeros(genome_size)
    cls = getattr(algorithms, STRATEGIES[name])
    if cls is algorithms.Open_ES:
        es = cls(population_size, solution, optimizer=optax.adam(learning_rate),
                 std_schedule=optax.constant_schedule(sigma))
    elif cls is algorithms.PGPE:
        es = cls(population_size, solution, optimizer=optax.adam(learning_rate))
    else:
        es = cls(population_size, solution)
    params = es.default_params
    if hasattr(params, "std_init"):
        params = params.replace(std_init=jnp.asarray(sigma))
    return es, params


def _typed_like(tree, template):
    """`tree` with every leaf cast to the dtype of `template`'s (a loop carry keeps its types)."""
    return jax.tree_util.tree_map(lambda x, t: jnp.asarray(x, t.dtype), tree, template)


def _strongly_typed(tree, dtype):
    """Floating leaves in `dtype`, integer leaves int32, none weakly typed."""
    def cast(x):
        x = jnp.asarray(x)
        kind = dtype if jnp.issubdtype(x.dtype, jnp.floating) else jnp.int32
        return jnp.array(x, kind)
    return jax.tree_util.tree_map(cast, tree)


def init(name: str):
    """`init(P, G, K, dtype, ga) -> archive` of strategy `name`: its state around the centre of
    the gene box (replaced by the first population's best after generation 0) and the samples
    drawn last."""
    def _init(population_size, genome_size, num_objectives, dtype, ga):
        es, params = strategy(name, population_size, genome_size, ga.es_sigma,
                              ga.es_learning_rate)
        state = es.init(jax.random.key(0), jnp.full(genome_size, 0.5, dtype), params)
        return {"es": _strongly_typed(state, dtype),
                "samples": jnp.zeros((population_size, genome_size), dtype)}
    return _init


def step(name: str):
    """`step(key, state, fitness, ga) -> Bred` of strategy `name`: tell the strategy the fitness
    of the samples it drew (at generation 0: start it at the best random genome), then ask it
    for the next population."""

    def _step(key, state, fitness, ga):
        population = state.population
        size, genes = population.shape
        es, params = strategy(name, size, genes, ga.es_sigma, ga.es_learning_rate)
        archive = state.archive
        score = sanitize_fitness(primary(fitness))
        key_tell, key_ask = jax.random.split(key)

        def start(_):
            best = population[jnp.argmax(score)]
            return _typed_like(es.init(key_tell, best, params), archive["es"])

        def update(_):
            told, _metrics = es.tell(key_tell, archive["samples"], -score, archive["es"], params)
            return _typed_like(told, archive["es"])

        es_state = jax.lax.cond(state.generation == 0, start, update, None)
        samples, es_state = es.ask(key_ask, es_state, params)
        samples = samples.astype(population.dtype)
        archive = {"es": _typed_like(es_state, archive["es"]), "samples": samples}
        front = fitness
        if fitness.shape[1] > 1:  # the history's front: the generation's distinct designs
            on_front = non_dominated_mask(fitness) & first_occurrences(population)
            front = jnp.where(on_front[:, None], fitness, -jnp.inf)
        return Bred(fitness, jnp.clip(samples, 0.0, 1.0), archive, front)

    return _step


def mean(archive) -> jax.Array:
    """The strategy's current mean genome (G,) (unclipped)."""
    return archive["es"].mean
