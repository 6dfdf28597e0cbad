"""The conditions of the two fixed sets evolved on (conditions_seed 0 and 1): each push's size,
time and direction, and the range of each episode's link-mass factors."""
import dataclasses, sys
import jax, numpy as np
from pinojax.problems import coevolution
from pinojax.engine.sim_config import SimConfig
for seed, push, k in ((0, 0.06, 3), (1, 0.15, 4)):
    sim = SimConfig(episode_s=8.0, push_max_m_s=push, mass_scale_max=0.1, episodes_per_genome=k, conditions_seed=seed)
    c = coevolution.problem_for(sim).sample_conditions(jax.random.key(0), 1)
    v = np.asarray(c.push.velocity_m_s)[0]; t = np.asarray(c.push.time_s)[0]; m = np.asarray(c.mass_scale)[0]
    print(f"seed {seed}: push m/s", np.round(np.linalg.norm(v, axis=1), 3).tolist(), "at s", np.round(t, 2).tolist(),
          "direction deg", np.round(np.degrees(np.arctan2(v[:, 1], v[:, 0]))).tolist(), "mass range", [(round(float(r[1:].min()), 3), round(float(r[1:].max()), 3)) for r in m])
