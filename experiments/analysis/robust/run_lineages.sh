#!/usr/bin/env bash
# The robust walkers of experiments/ROBUST.md ("Eight lineages on one set"), from the repository
# root, on the 2-core CPU (2026-12-21): each committed flat-ground walker (results/B-walking/walkers,
# seeds 0-7 of the H100 run) goes on evolving in its own seed, scored over one fixed set of
# three 8-s episodes with pushes up to 0.15 m/s and +-10 % link masses (conditions_seed 1).
set -eu
R=experiments/results/robust/lineages
# start_population.json: genes (8, 1, G), seed k's first generation is the copies of
# results/B-walking/walkers/seed-k (written by experiments/analysis/robust/start_population.py)
python experiments/analysis/robust/start_population.py
python experiments/coevolve.py --seeds 8 --pop 20 --generations 10 \
  --initial-population $R/start_population.json \
  --episode-s 8 --push-max-m-s 0.15 --mass-scale-max 0.1 --episodes-per-genome 3 \
  --conditions-seed 1 --checkpoint-every 2 --no-render --no-progress --out /tmp/robust8
# Each seed's robot chosen again for a 15-s episode among up to 4 of its genomes (its best and
# its final population's leaders, by replays alone in MJX and in the C engine), recorded for
# 15 s in MJX and replayed for 15 s in the C engine: seed-<k>/ and summary.md
python experiments/analysis/walkers.py /tmp/robust8 --out $R --episode-s 15 --rechoose 4
mkdir -p $R/run && cp -r /tmp/robust8/config.json /tmp/robust8/history.csv /tmp/robust8/figures \
  /tmp/robust8/best /tmp/robust8/population.json $R/run/  # its seeds/ are the seed-k/ above
# The held-out set (15 s, C engine): pushes of 0.04 m/s at 2.5 s from four directions and four
# draws of +-10 % link masses (seed 1000), pushes of 0.08 m/s, rough floors of 1 and 3 mm
# (seed 2000). The committed flat-ground walkers' figures under the same set are in
# results/robust/held_out/ (walkers_15s_masses.json, walkers_15s_push008.json) and
# results/robust/rough/ (walkers_rough_*.json, the same commands on results/B-walking/walkers).
python experiments/analysis/robustness.py $R --mass-scale 0.1 --mass-draws 4 --json $R/robust_15s.json
python experiments/analysis/robustness.py $R --push-m-s 0.08 --only pushes --json $R/robust_15s_push008.json
for r in 0.001 0.003; do
  python experiments/analysis/robustness.py $R --rough-m $r --rough-draws 4 --only rough \
    --json $R/robust_rough_$r.json
done
# The committed trajectories keep every 10th recorded step (10 ms), as the other exports do
python -c "
from pathlib import Path
from pinojax.io import results
for p in [*Path('$R').glob('seed-*/trajectory.npz'), Path('$R/run/best/trajectory.npz')]:
    results.thin_trajectory(p)"
