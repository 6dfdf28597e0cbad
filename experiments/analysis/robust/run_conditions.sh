#!/usr/bin/env bash
# The link-mass measurements of experiments/ROBUST.md ("Link masses", "Evolution on a set of
# pushes and link masses"), from the repository root, on the 2-core CPU (2026-12-21).
set -eu
R=experiments/results/robust/held_out
# The committed walkers under four seeded draws of +-10 % link masses (and the pushes), 15 s
python experiments/analysis/robustness.py experiments/results/B-walking/walkers --mass-scale 0.1 --mass-draws 4 \
  --json $R/walkers_15s_masses.json
# 20 generations of 32 from the walker-rich pool, each genome scored over one fixed set of
# three 8-s episodes (pushes up to 0.06 m/s, link masses +-10 %)
python experiments/coevolve.py --pop 32 --generations 20 \
  --initial-population experiments/results/B-walking/h100_run/population.json \
  --episode-s 8 --push-max-m-s 0.06 --mass-scale-max 0.1 --episodes-per-genome 3 \
  --conditions-seed 0 --no-render --no-progress --out /tmp/robust/run_masses
# The 8 genomes it replayed to choose best/, and the pool's first 8, on the held-out set
python experiments/analysis/robust/export_candidates.py /tmp/robust/run_masses /tmp/robust/masses_candidates
python experiments/analysis/robust/export_rows.py experiments/results/B-walking/h100_run/population.json \
  /tmp/robust/run_masses /tmp/robust/start_rows 8
for d in masses_candidates start_rows; do
  python experiments/analysis/robustness.py /tmp/robust/$d --mass-scale 0.1 --mass-draws 4 \
    --json $R/${d}_15s.json
done
# A harder set once the first is at its cap: 15 generations more from that run's final
# population, four 8-s episodes with pushes up to 0.15 m/s (conditions_seed 1)
python experiments/coevolve.py --pop 32 --generations 15 \
  --initial-population $R/run_masses/population.json --episode-s 8 --push-max-m-s 0.15 \
  --mass-scale-max 0.1 --episodes-per-genome 4 --conditions-seed 1 --no-render --no-progress \
  --out /tmp/robust/run_harder
python experiments/analysis/robust/export_candidates.py /tmp/robust/run_harder /tmp/robust/harder_candidates
# The held-out pushes at twice the size (0.08 m/s at 2.5 s, four directions, 15 s)
for d in experiments/results/B-walking/walkers /tmp/robust/masses_candidates /tmp/robust/harder_candidates; do
  python experiments/analysis/robustness.py $d --push-m-s 0.08 --json $R/$(basename $d)_15s_push008.json
done
# The sets evolved on: their pushes (size, time, direction) and the range of their mass factors
python experiments/analysis/robust/conditions.py
python experiments/analysis/robustness.py /tmp/robust/harder_candidates --mass-scale 0.1 --mass-draws 4 \
  --json $R/harder_candidates_15s.json
