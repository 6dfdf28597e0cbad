#!/usr/bin/env bash
# The GPU measurements behind experiments/PERF.md, in one command:
#   bash experiments/perf_suite.sh OUT_DIR [bench|triton|coevolve|seeds]...
# bench     the benchmark at the default setting (with the C engine on all host cores) and at
#           the former default of 4 solver iterations / 8 line search;
# triton    the benchmark with XLA's Triton GEMM flag (no C engine);
# coevolve  a paper-scale co-evolution (population 100, 300 generations, default setting),
#           stopped by SIGTERM once this script has run $STOP_AT seconds (default 540; it
#           checkpoints; resume with RESUME=path/to/run.tgz), packed into OUT_DIR/coevolve.tgz;
# seeds     a slice of `coevolve --seeds 32` (5 generations), timed per generation.
set -u
out=${1:?usage: perf_suite.sh OUT_DIR [bench|triton|coevolve|seeds]...}
shift
mkdir -p "$out"
py=${PYTHON:-python3}
export PYTHONUNBUFFERED=1

nvidia-smi --query-gpu=name,memory.total,clocks.max.sm,driver_version --format=csv 2>/dev/null
echo "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"

bench() {  # name, then benchmark.py flags
  local name=$1; shift
  echo "== benchmark: $name $*"
  timeout 360 $py experiments/benchmark.py --episode-s 1.0 --repeats 2 \
    --json "$out/bench_$name.json" "$@"
}

for part in "$@"; do
  case $part in
    bench)
      bench default --sizes 100,1000,4096,16384
      bench it4 --sizes 100,16384 --solver-iterations 4 --ls-iterations 8
      ;;
    triton)
      XLA_FLAGS=--xla_gpu_triton_gemm_any=true bench triton --sizes 100,16384 --no-native
      ;;
    coevolve)
      run=/tmp/coevolve_run
      if [ -n "${RESUME:-}" ]; then
        rm -rf "$run" && mkdir -p "$run" && tar xzf "$RESUME" -C "$run"
        args=(--resume "$run")
      else
        rm -rf "$run"
        args=(--pop 100 --out "$run")
      fi
      limit=$(( ${STOP_AT:-540} - SECONDS ))
      echo "== coevolve ${args[*]} --generations 300 for at most $limit s"
      timeout -s TERM -k 60 "$limit" $py experiments/coevolve.py "${args[@]}" \
        --generations 300 --no-render --no-progress
      tail -n 3 "$run/history.csv"
      tar czf "$out/coevolve.tgz" -C "$run" .
      ;;
    seeds)
      echo "== coevolve --seeds 32 (5 generations)"
      timeout -s TERM -k 60 240 $py experiments/coevolve.py --pop 100 --seeds 32 \
        --generations 5 --out /tmp/seeds32 --no-render --no-progress
      cp /tmp/seeds32/history.csv "$out/seeds32_history.csv"
      ;;
    *) echo "unknown part $part" >&2; exit 2 ;;
  esac
done
