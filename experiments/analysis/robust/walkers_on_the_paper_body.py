"""The committed walkers' controllers on the paper's body, in the C engine (5 s, unpushed)."""
import json
from pathlib import Path
import numpy as np
from pinojax import problems
from pinojax.engine import replay
from pinojax.config import RunConfig
from pinojax.engine.sim_config import SimConfig
sim = SimConfig()
body = problems.make(RunConfig(sim=sim, problem="coevolution_paper_body", objectives=("walk",)))
rows = []
for k in range(8):
    genes = np.asarray(json.loads(Path(f"experiments/results/B-walking/walkers/seed-{k}/genome.json").read_text())["genes"])
    _, tally = body.native_episode(genes, until_stopped=True)
    s = replay.native_summary(tally, sim)
    rows.append({"seed": k, **{x: s[x] for x in ("walks", "time_alive_s", "forward_m", "steps", "fell", "stalled")}})
    print(rows[-1], flush=True)
Path("experiments/results/robust/walkers_15s/walkers_on_the_paper_body.json").write_text(json.dumps(rows, indent=1))
