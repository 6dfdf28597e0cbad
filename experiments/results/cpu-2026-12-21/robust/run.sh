#!/usr/bin/env bash
# The link-mass measurements of experiments/ROBUST.md ("Link masses", "Evolution on a set of
# pushes and link masses"), from the repository root, on the 2-core CPU (2026-12-21).
set -eu
R=experiments/results/cpu-2026-12-21/robust
# The committed walkers under four seeded draws of +-10 % link masses (and the pushes), 15 s
python experiments/robustness.py experiments/results/walkers --mass-scale 0.1 --mass-draws 4 \
  --json $R/walkers_15s_masses.json
# 20 generations of 32 from the walker-rich pool, each genome scored over one fixed set of
# three 8-s episodes (pushes up to 0.06 m/s, link masses +-10 %)
python experiments/coevolve.py --pop 32 --generations 20 \
  --initial-population experiments/results/h100-2026-12-15/walkers/population.json \
  --episode-s 8 --push-max-m-s 0.06 --mass-scale-max 0.1 --episodes-per-genome 3 \
  --conditions-seed 0 --no-render --no-progress --out /tmp/robust/run_masses
# The 8 genomes it replayed to choose best/, and the pool's first 8, on the held-out set
python $R/export_candidates.py /tmp/robust/run_masses /tmp/robust/masses_candidates
python $R/export_rows.py experiments/results/h100-2026-12-15/walkers/population.json \
  /tmp/robust/run_masses /tmp/robust/start_rows 8
for d in masses_candidates start_rows; do
  python experiments/robustness.py /tmp/robust/$d --mass-scale 0.1 --mass-draws 4 \
    --json $R/${d}_15s.json
done
