import json, time
from pathlib import Path
import mujoco
from pinojax.engine.sim_config import SimConfig
from pinojax.problems.coevolution import replay_genome
w = Path("experiments/results/B-walking/walkers/seed-0")
genes = json.loads((w / "genome.json").read_text())["genes"]
model = mujoco.MjModel.from_xml_path(str(w / "robot.xml"))
replay_genome(genes, SimConfig(), mj_model=model, steps=10)  # compile the controller step
times = []
for repeat in range(3):
    model = mujoco.MjModel.from_xml_path(str(w / "robot.xml"))
    t = time.perf_counter()
    replay_genome(genes, SimConfig(), mj_model=model, tolerance=1e-10 + repeat * 1e-12)  # no memo
    times.append(time.perf_counter() - t)
print("5000 control steps:", " ".join(f"{x:.2f}" for x in times), "s")
