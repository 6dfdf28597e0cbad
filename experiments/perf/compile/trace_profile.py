import cProfile, pstats, time, dataclasses, functools, io
import jax
from pinojax import problems, runner, evolve
from pinojax.problems.coevolution import presets as coevolution_presets
config = coevolution_presets.PRESETS["default"]
config = dataclasses.replace(config, ga=dataclasses.replace(config.ga, population_size=100))
problem = problems.make(config)
ga = config.ga
step = jax.jit(functools.partial(evolve.seeds_generation_step, problem=problem))
state = jax.eval_shape(lambda: runner._initial_states(0, 1, ga, problem.genome.size, len(problem.objectives)))
pr = cProfile.Profile()
t0 = time.perf_counter()
pr.enable()
traced = step.trace(state, ga)
t1 = time.perf_counter()
lowered = traced.lower()
pr.disable()
t2 = time.perf_counter()
print(f"trace {t1-t0:.2f} s, lower {t2-t1:.2f} s")
s = io.StringIO()
ps = pstats.Stats(pr, stream=s).sort_stats("cumulative")
ps.print_stats(70)
print(s.getvalue())
ps2 = pstats.Stats(pr, stream=s).sort_stats("tottime"); s.truncate(0); s.seek(0); ps2.print_stats(30); print(s.getvalue())
