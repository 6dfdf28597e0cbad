#!/usr/bin/env bash
# Diversity kept by islands against the plain GA (experiments/ROBUST.md, "Islands against the
# plain GA"), from the repository root, on the 2-core CPU (2026-12-21): four independent
# populations of 32 (--seeds 4) and the same four as islands with a migration every 10
# generations (--islands 4), 30 generations each from random genomes, the default setting.
# Until the first migration the two runs are the same bits (tests/test_islands.py).
set -eu
D=experiments/results/B-walking/diversity
python experiments/coevolve.py --seeds 4 --pop 32 --generations 30 --no-render --no-progress \
  --out /tmp/diversity/plain > $D/plain.log 2>&1
python experiments/coevolve.py --islands 4 --pop 32 --generations 30 --no-render --no-progress \
  --out /tmp/diversity/islands > $D/islands.log 2>&1
python experiments/analysis/first_walker.py /tmp/diversity/plain=$D/plain.log \
  /tmp/diversity/islands=$D/islands.log --json $D/first_walker.json
for r in plain islands; do cp /tmp/diversity/$r/history.csv $D/${r}_history.csv; done
