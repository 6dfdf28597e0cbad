#!/usr/bin/env bash
# Compile time of the pop-100 generation step on the 2-core CPU with the persistent cache: cold,
# warm (the stored trace read back), and warm with the stored trace removed (as before it was
# stored), each in a fresh process; the same three steps as `perf_suite.sh OUT cache`.
cd "$(dirname "$0")/../../.."
out=experiments/results/perf/cpu-2026-12-17/stored_trace
rm -rf /tmp/xla_stored
for name in cold warm traced; do
  [ $name = traced ] && rm -rf /tmp/xla_stored/pinojax-programs
  python experiments/perf/compile_time.py --pop 100 --cache /tmp/xla_stored --json "$out/$name.json"
done
