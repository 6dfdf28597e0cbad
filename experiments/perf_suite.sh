#!/usr/bin/env bash
# The GPU measurements behind experiments/PERF.md, in one command:
#   bash experiments/perf_suite.sh OUT_DIR PART... (the parts are listed below)
# bench     the benchmark at the default setting (with the C engine on all host cores) and at
#           the former default of 4 solver iterations / 8 line search;
# big       the benchmark at 32768 robots, with the C engine;
# triton    the benchmark with XLA's Triton GEMM flag (no C engine);
# compile   compile time of the pop-100 generation step: LLVM modules compiled in parallel on
#           all host cores, autotuning off, Triton GEMM off, default flags (each in a fresh
#           process, no cache);
# determinism  three 40-generation pop-100 runs: without and twice with
#           --xla_gpu_deterministic_ops, sharing one persistent compilation cache per flag
#           setting (so the second deterministic run also measures a cache hit);
# coevolve  a paper-scale co-evolution (population 100, 300 generations, default setting),
#           stopped by SIGTERM once this script has run $STOP_AT seconds (default 500; it
#           checkpoints; resume with RESUME=path/to/run.tgz), packed into OUT_DIR/coevolve.tgz;
#           its history.csv is copied to OUT_DIR. After the SIGTERM the run writes its
#           checkpoint and results (up to 120 s more: best/ replays its candidates),
#           so give the whole call STOP_AT + 150 s;
# seeds     the same for `coevolve --seeds 32` (32 x 100 robots), packed into seeds32.tgz.
# walkers   the walking check: `coevolve --pop 100 --seeds 8`, the default setting and objective
#           (walk), packed into walkers.tgz (RESUME as for coevolve);
# eq10      the same run under the paper's eq. 10 (`--objective distance`), into eq10.tgz
#           (resume with RESUME_EQ10).
# map       MAP-Elites over the body (`--algorithm map_elites`, 10 x 10 cells, population 64)
#           as `coevolve` runs, into map.tgz (RESUME as for coevolve; experiments/BODIES.md);
# detcost   the benchmark at population 100 without and with --xla_gpu_deterministic_ops
#           (no C engine): what the flag costs;
# batch     experiments/perf/batch_sensitivity.py: the committed walkers scored alone, in batches of
#           8, 100 and 1000 and as recorded, float32, without and with the deterministic flag;
# together  five runs at once, sharing the GPU, each until $STOP_AT seconds: the GA at
#           population 100 for 300 generations (`ga`), and experiment C's calculations 1
#           (walk_distance, efficiency) and 2 (walk_distance, stability: movability that
#           credits walking, experiments/multiobjective.py's default) with VEGA and with NSGA-II
#           (`c1_vega`, `c1_nsga2`, `c2_vega`, `c2_nsga2`; population 100, --seeds 2). Each run
#           continues from /tmp/<name>_run when a warm machine still has it, else from
#           $RESUME_DIR/<name>.tgz when given; each is packed into OUT_DIR/<name>.tgz. With
#           them, experiment A at table 1 (`pino`, experiments/pino_controller.py --preset
#           paper --seeds 4; the comparison with the hand-designed gait after it stops), into
#           pino.tgz.
# fronts    experiment C's four runs of `together` at once, population $FRONT_POP (default 64)
#           for $GENERATIONS generations (default 300), --seeds 2 each (MULTIOBJECTIVE.md's
#           pop64 fronts: FRONT_POP=64 GENERATIONS=60).
# pino      experiment A alone, as in `together` (the GPU to itself).
# levers    batch compaction: the benchmark at 1000 and 3200 robots with falls and stalls on
#           (an evolved population of 100 with a few walkers, repeated; 5 s episodes), without
#           and with --compaction 2 (no C engine), then at population 100 with the C engine
#           (the speed goal's baseline);
# islands   until $STOP_AT, three runs at once for the time to the first walker: --pop 100,
#           --seeds 8 and --islands 8, packed into pop100.tgz, seeds8.tgz, islands8.tgz.
# profile   experiments/perf/profile_step.py at population 100 and 16384: kernels per physics step
#           and kernel time by stage (profile_100.json with its trace, profile_16384.json);
# native    the benchmark at population 100 and 1000 with the C engine on all host cores (the
#           speed goal's baseline);
# huge      the benchmark at 16384 and 32768 robots (no C engine: its rate is flat in the
#           population, `native` measures it);
# flags     the benchmark at population 100 under XLA flags that might cut per-step latency:
#           while loops captured in CUDA graphs, and XLA's automatic loop unrolling; then with
#           MuJoCo's sensor stage back on (--sensor-stage: what computing the touch forces from
#           the contact forces saves);
# cache     compile time of the pop-100 generation step with a persistent compilation cache,
#           cold (split into XLA's stages: compile_time.py --passes), then warm (its stored
#           trace read back), then warm without the stored trace (three processes);
# firstwalker  `coevolve --pop 100 --seeds 32` until $STOP_AT, packed into seeds32w.tgz (its
#           history says when the first walker appeared).
# warpparts stash the parts of a GPU-only warp-lang install carried in .warp/ (warp.tar.xz.*:
#           the wheel's files without its CPU compiler, xz-compressed and split, since the wheel
#           is larger than one call may carry) in /tmp/warp_parts, where they wait on a warm
#           machine for the next call;
# warp      once every part is there (warp.tar.xz.sha256 lists them), install warp-lang into
#           /tmp/site and run experiments/perf/warp_step.py at 100, 1000 and 16384 robots: MJX's JAX
#           and Warp implementations and the C engine on the same steps (warp_step.json).
set -u
out=${1:?usage: perf_suite.sh OUT_DIR PART... (see the top of this file)}
shift
mkdir -p "$out"
py=${PYTHON:-python3}
export PYTHONUNBUFFERED=1
# A warm machine keeps compiled programs between calls (a resume then skips the compile).
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/pinojax_xla}

nvidia-smi --query-gpu=name,memory.total,clocks.max.sm,driver_version --format=csv 2>/dev/null
echo "host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"

bench() {  # name, then benchmark.py flags
  local name=$1; shift
  echo "== benchmark: $name $*"
  timeout 360 $py experiments/perf/benchmark.py --episode-s 1.0 --repeats 2 \
    --json "$out/bench_$name.json" "$@"
}

timed_run() {  # name, then coevolve flags of a new run: 300 generations until $STOP_AT
  local name=$1 run=/tmp/$1_run; shift
  local args=("$@" --out "$run")
  rm -rf "$run"
  if [ -n "${RESUME:-}" ]; then
    mkdir -p "$run" && tar xzf "$RESUME" -C "$run"
    args=(--resume "$run")
  fi
  local limit=$(( ${STOP_AT:-500} - SECONDS ))
  echo "== coevolve ${args[*]} --generations 300 for at most $limit s"
  timeout -s TERM -k 120 "$limit" $py experiments/coevolve.py "${args[@]}" \
    --generations 300 --no-render --no-progress
  tail -n 3 "$run/history.csv"
  cp "$run/history.csv" "$out/${name}_history.csv"
  tar czf "$out/$name.tgz" -C "$run" .
}

together_run() {  # name, then coevolve flags of a new run (300 generations until $STOP_AT)
  local name=$1 run=/tmp/$1_run; shift
  local args=("$@" --out "$run")
  if [ -f "$run/config.json" ]; then
    args=(--resume "$run")
  elif [ -n "${RESUME_DIR:-}" ] && [ -f "$RESUME_DIR/$name.tgz" ]; then
    mkdir -p "$run" && tar xzf "$RESUME_DIR/$name.tgz" -C "$run"
    args=(--resume "$run")
  fi
  local limit=$(( ${STOP_AT:-500} - SECONDS ))
  echo "== $name: coevolve ${args[*]} --generations ${GENERATIONS:-300} for at most $limit s"
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.12 timeout -s TERM -k 120 "$limit" $py experiments/coevolve.py \
    "${args[@]}" --generations "${GENERATIONS:-300}" --no-progress > "$out/$name.log" 2>&1
  echo "== $name: exit $? after $SECONDS s; $(tail -n 1 "$run/history.csv" | cut -c1-60)"
  tar czf "$out/$name.tgz" --exclude=videos -C "$run" .
}

pino_run() {  # experiment A at table 1 (population 100, 300 generations, 10 s) until $STOP_AT
  local run=/tmp/pino_run args
  if [ -f "$run/config.json" ]; then args=(--resume "$run")
  elif [ -n "${RESUME_DIR:-}" ] && [ -f "$RESUME_DIR/pino.tgz" ]; then
    mkdir -p "$run" && tar xzf "$RESUME_DIR/pino.tgz" -C "$run"; args=(--resume "$run")
  else args=(--preset paper --seeds 4 --compaction 1 --out "$run"); fi
  local limit=$(( ${STOP_AT:-500} - SECONDS ))
  echo "== pino: pino_controller.py ${args[*]} for at most $limit s"
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.12 timeout -s TERM -k 120 "$limit" $py \
    experiments/pino_controller.py "${args[@]}" --no-render --no-progress > "$out/pino.log" 2>&1
  echo "== pino: exit $? after $SECONDS s; $(tail -n 1 "$run/history.csv" | cut -c1-60)"
  [ -f "$run/comparison.csv" ] || timeout 120 $py experiments/pino_controller.py \
    --compare-only "$run" >> "$out/pino.log" 2>&1
  tar czf "$out/pino.tgz" --exclude=videos -C "$run" .
}

for part in "$@"; do
  case $part in
    bench)
      bench default --sizes 100,1000,4096,16384
      bench it4 --sizes 100,16384 --solver-iterations 4 --ls-iterations 8
      ;;
    big)
      bench big --sizes 32768
      ;;
    triton)
      XLA_FLAGS=--xla_gpu_triton_gemm_any=true bench triton --sizes 100,16384 --no-native
      ;;
    compile)
      parallel="--xla_gpu_enable_llvm_module_compilation_parallelism=true"
      parallel+=" --xla_gpu_force_compilation_parallelism=$(nproc)"
      # The default flags last: `cache` (its cold run) measures them too.
      for flags in "$parallel" --xla_gpu_autotune_level=0 --xla_gpu_enable_triton_gemm=false ""; do
        name=${flags:-default}; name=${name#--xla_gpu_}; name=${name%%=*}
        echo "== compile time: ${flags:-default flags}"
        XLA_FLAGS=$flags timeout 240 $py experiments/perf/compile_time.py --pop 100 \
          --json "$out/compile_$name.json"
      done
      ;;
    determinism)
      for name in plain det1 det2; do
        flags=; [ "$name" = plain ] || flags=--xla_gpu_deterministic_ops=true
        echo "== coevolve --pop 100 --generations 40 ${flags:-(default flags)}"
        rm -rf "/tmp/det_$name"
        XLA_FLAGS=$flags JAX_COMPILATION_CACHE_DIR=/tmp/xla_cache_${flags:+det} \
          timeout 240 $py experiments/coevolve.py --pop 100 --generations 40 \
          --out "/tmp/det_$name" --no-render --no-progress
        cp "/tmp/det_$name/history.csv" "$out/det_${name}_history.csv"
      done
      ;;
    coevolve) timed_run coevolve --pop 100 ;;
    seeds) timed_run seeds32 --pop 100 --seeds 32 ;;
    walkers) timed_run walkers --pop 100 --seeds 8 ;;
    eq10) RESUME=${RESUME_EQ10:-} timed_run eq10 --pop 100 --seeds 8 --objective distance ;;
    map) timed_run map --pop 64 --algorithm map_elites ;;
    detcost)
      bench plain --sizes 100 --no-native
      XLA_FLAGS=--xla_gpu_deterministic_ops=true bench deterministic --sizes 100 --no-native
      ;;
    batch)
      timeout 300 $py experiments/perf/batch_sensitivity.py --batch-sizes 1 8 100 1000 \
        --json "$out/batch_float32.json"
      XLA_FLAGS=--xla_gpu_deterministic_ops=true timeout 300 $py \
        experiments/perf/batch_sensitivity.py --batch-sizes 1 8 100 1000 \
        --json "$out/batch_float32_deterministic.json"
      ;;
    together)
      together_run ga --pop 100 --no-render &
      together_run c1_vega --no-render --pop 100 --seeds 2 --objectives walk_distance,efficiency \
        --algorithm vega &
      together_run c1_nsga2 --no-render --pop 100 --seeds 2 --objectives walk_distance,efficiency \
        --algorithm nsga2 &
      together_run c2_vega --no-render --pop 100 --seeds 2 --objectives walk_distance,stability \
        --algorithm vega &
      together_run c2_nsga2 --no-render --pop 100 --seeds 2 --objectives walk_distance,stability \
        --algorithm nsga2 &
      pino_run &
      wait
      ;;
    fronts)
      for calc in "c1 efficiency" "c2 stability"; do
        read -r name objective <<< "$calc"
        for algorithm in vega nsga2; do
          together_run "${name}_$algorithm" --no-render --pop "${FRONT_POP:-64}" --seeds 2 \
            --objectives "walk_distance,$objective" --algorithm $algorithm &
        done
      done
      wait
      ;;
    pino) pino_run ;;
    levers)
      falls=(--episode-s 5.0 --fall-clearance-m 0.001 --stall-time-s 0.5 --no-native
             --population experiments/results/B-walking/first_walker/pop100_s1)
      bench evolved_c0 --sizes 1000,3200 "${falls[@]}" --compaction 0
      bench evolved_c2 --sizes 1000,3200 "${falls[@]}" --compaction 2
      bench native100 --sizes 100
      ;;
    islands)
      together_run pop100 --no-render --pop 100 &
      together_run seeds8 --no-render --pop 100 --seeds 8 &
      together_run islands8 --no-render --pop 100 --islands 8 &
      wait
      $py experiments/analysis/first_walker.py /tmp/pop100_run="$out/pop100.log" \
        /tmp/seeds8_run="$out/seeds8.log" /tmp/islands8_run="$out/islands8.log"
      ;;
    profile)
      echo "== profile: population 100"
      timeout 300 $py experiments/perf/profile_step.py --pop 100 --episode-s 0.2 \
        --json "$out/profile_100.json" --trace-dir "$out/trace_100"
      echo "== profile: population 16384"
      timeout 300 $py experiments/perf/profile_step.py --pop 16384 --episode-s 0.2 \
        --json "$out/profile_16384.json"
      ;;
    native) bench native --sizes 100,1000 ;;
    huge) bench huge --sizes 16384,32768 --no-native ;;
    flags)
      XLA_FLAGS="--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL --xla_gpu_graph_min_graph_size=1" \
        bench cmdbuf_while --sizes 100 --no-native
      XLA_FLAGS=--xla_gpu_enable_while_loop_unrolling=WHILE_LOOP_UNROLLING_AUTO_UNROLL \
        bench unroll_auto --sizes 100 --no-native
      bench sensor_stage --sizes 100 --no-native --sensor-stage
      ;;
    cache)
      rm -rf /tmp/xla_cold
      for name in cold warm traced; do
        echo "== compile time: persistent cache, $name"
        passes=; [ $name = cold ] && passes=--passes  # where the cold compile's seconds go
        # traced: the XLA cache warm, the stored trace removed (what a warm compile cost before
        # pinojax.program_cache)
        [ $name = traced ] && rm -rf /tmp/xla_cold/pinojax-programs
        timeout 240 $py experiments/perf/compile_time.py --pop 100 --cache /tmp/xla_cold $passes \
          --json "$out/compile_cache_$name.json"
      done
      ;;
    firstwalker) timed_run seeds32w --pop 100 --seeds 32 ;;
    warpparts)
      mkdir -p /tmp/warp_parts && cp .warp/warp.tar.xz.* /tmp/warp_parts/ 2>/dev/null
      ls -la /tmp/warp_parts
      ;;
    warp)
      if (cd /tmp/warp_parts 2>/dev/null && sha256sum -c --quiet warp.tar.xz.sha256); then
        cat /tmp/warp_parts/warp.tar.xz.[0-9]* | xz -d | tar x -C /tmp/site
        timeout 420 $py experiments/perf/warp_step.py --sizes 100,1000,16384 --steps 1000 \
          --json "$out/warp_step.json"
      else
        echo "warp: not every part of warp-lang is on this machine; skipped"
      fi
      ;;
    *) echo "unknown part $part" >&2; exit 2 ;;
  esac
done
