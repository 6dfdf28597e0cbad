#!/usr/bin/env bash
# The committed flat-ground walkers on held-out rough floors (experiments/ROBUST.md, "A rough
# floor"), from the repository root, on the 2-core CPU (2026-12-21): 15 s in the C engine,
# unpushed on the plane and on four floors (seed 2000) whose bumps reach exactly R.
set -eu
H=experiments/results/robust/rough
for r in 0.001 0.003 0.005 0.01; do
  python experiments/analysis/robustness.py experiments/results/B-walking/walkers --rough-m $r --rough-draws 4 \
    --only rough --json $H/walkers_rough_$r.json
done
