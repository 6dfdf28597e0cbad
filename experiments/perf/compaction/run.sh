#!/usr/bin/env bash
# Batch compaction on an evolved population (the final generation of the CPU run of seed 1 at
# population 100, 6 walkers among robots that fall early), with the production falls and
# stalls, on the 2-core CPU, one setting after another.
cd "$(dirname "$0")/../../.."
pop=experiments/results/B-walking/first_walker/pop100_s1
out=experiments/results/perf/cpu-2026-12-17/compaction
for n in 0 1 2; do
  python experiments/perf/benchmark.py --population "$pop" --sizes 100 --episode-s 5 \
    --fall-clearance-m 0.001 --stall-time-s 0.5 --no-native --repeats 2 --compaction "$n" \
    --json "$out/evolved_c$n.json" 2>&1 | tee "$out/evolved_c$n.txt"
done
# Again in the reverse order, three repeats each: the order and the machine's drift.
for n in 1 0; do
  python experiments/perf/benchmark.py --population "$pop" --sizes 100 --episode-s 5 \
    --fall-clearance-m 0.001 --stall-time-s 0.5 --no-native --repeats 3 --compaction "$n" \
    --json "$out/evolved_c${n}_again.json" 2>&1 | tee "$out/evolved_c${n}_again.txt"
done
