"""best/ of a finished run chosen again as runs now choose it: restore its last checkpoint
into a copy of the folder, score the final population (runner.final_screen) and replay the
candidates (results.write_results: alone in MJX, then in the C engine). Used on
/tmp/tfw/pop100_s0 and _s1:

    .venv/bin/python choose_best.py /tmp/tfw/pop100_s0 /tmp/rechoose/s0
"""
import sys, time, shutil
from pathlib import Path
from pinojax import runner, problems
from pinojax.io import results
from pinojax.io.checkpoint import Checkpointer
src, dst = Path(sys.argv[1]), Path(sys.argv[2])
shutil.rmtree(dst, ignore_errors=True); shutil.copytree(src, dst)
config = problems.load_config(dst)
problem = problems.make(config)
template = runner._initial_states(config.seed, config.seeds, config.ga, problem.genome.size, len(problem.objectives))
ck = Checkpointer(dst, config.fingerprint(problem.fingerprint()))
start, state = ck.restore(template); ck.close()
compiled, ct = runner.compiled_step(problem, config.ga, config.seeds, config.devices)
t = time.time(); screen = runner.final_screen(compiled, state, start, config, problem); print("screen", time.time()-t)
t = time.time(); best = results.write_results(dst, problem, state, results.read_history(dst), config, screen=screen); print("write", time.time()-t)
print(open(dst/"best"/"selection.csv").read())
print("walks", best["episode"]["walks"], "fitness", best["fitness"], "evolution", best["evolution_fitness"])
