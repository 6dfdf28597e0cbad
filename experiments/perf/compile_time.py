"""How long the co-evolution's generation step takes to compile, split into tracing and XLA.

It compiles exactly the step `coevolve` runs (`pinojax.runner.compiled_step`), once, in this
process, and reports the wall seconds of tracing + lowering to StableHLO ("trace") and of XLA's
compile ("xla"). Pass XLA flags through the environment to compare them; with `--cache DIR` the
persistent compilation cache is on, so a second call with the same DIR measures a cache hit
(without it the cache is off, whatever $JAX_COMPILATION_CACHE_DIR says):

    python experiments/perf/compile_time.py --pop 100 --json compile.json
    XLA_FLAGS=--xla_gpu_autotune_level=0 python experiments/perf/compile_time.py --pop 100
    python experiments/perf/compile_time.py --pop 100 --cache /tmp/xla   # twice: cold, then warm
    python experiments/perf/compile_time.py --pop 100 --passes

`--passes` splits the XLA seconds further, from XLA's own log of its HLO passes (which it
writes with TF_CPP_VMODULE=hlo_pass_pipeline=1): turning StableHLO into HLO (until the first
pass), the HLO optimisation passes of the generation step (the slowest of them listed), and code
generation after them (LLVM on the CPU; LLVM, ptxas and autotuning on a GPU).
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import datetime
import json
import os
import re
import sys
import tempfile
from pinojax.problems.coevolution import presets as coevolution_presets


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="compile_time.py", description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default", help="run preset (default: default)")
    parser.add_argument("--pop", type=int, default=100, help="population size (default 100)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds vmapped together (default 1)")
    parser.add_argument("--cache", default=None, metavar="DIR",
                        help="turn the persistent compilation cache on, in DIR")
    parser.add_argument("--passes", action="store_true",
                        help="also split the XLA seconds by XLA's log of its HLO passes")
    parser.add_argument("--json", default=None, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    log = _PassLog() if args.passes else None
    try:
        return _measure(parser, args, log)
    finally:
        if log:
            log.release()  # also when the run fails, so that its error reaches stderr


def _measure(parser, args, log) -> int:
    import jax

    from pinojax import jax_setup, problems, runner
    if args.cache:
        jax_setup.enable_compile_cache(args.cache)  # before anything is compiled
    else:  # a cache named by $JAX_COMPILATION_CACHE_DIR would turn a cold compile into a hit
        jax.config.update("jax_enable_compilation_cache", False)
    from pinojax.io.results import versions

    if args.preset not in coevolution_presets.PRESETS:
        parser.error(f"unknown preset {args.preset!r}; one of {', '.join(coevolution_presets.PRESETS)}")
    try:
        config = coevolution_presets.PRESETS[args.preset]
        config = dataclasses.replace(config, seeds=args.seeds, ga=dataclasses.replace(
            config.ga, population_size=args.pop))
    except ValueError as error:
        parser.error(str(error))
    problem = problems.make(config)
    now = datetime.datetime.now()  # XLA's log stamps local time
    called = _time_of_day(now.hour, now.minute, now.second + now.microsecond * 1e-6)
    _, seconds = runner.compiled_step(problem, config.ga, config.seeds)
    passes = None
    if log:
        passes = _pass_summary(log.release(), called + seconds.trace_s, seconds.xla_s)
    result = {"preset": args.preset, "population": args.pop, "seeds": args.seeds,
              "cache": args.cache, "xla_flags": os.environ.get("XLA_FLAGS", ""),
              "device": str(jax.devices()[0].device_kind), "trace_s": seconds.trace_s,
              "xla_s": seconds.xla_s, "total_s": seconds.total_s, "passes": passes,
              "versions": versions()}
    print(f"{result['device']} | {args.seeds} x {args.pop} robots | flags "
          f"{result['xla_flags'] or '-'} | cache {args.cache or '-'} | trace "
          f"{seconds.trace_s:.1f} s | xla {seconds.xla_s:.1f} s | total {seconds.total_s:.1f} s")
    if passes and passes["module"] is None:
        print("xla: XLA logged no HLO passes (a cache hit?)")
    elif passes:
        slowest = ", ".join(f"{name} {t:.2f} s" for name, t in passes["slowest"][:6])
        print(f"xla = to HLO {passes['to_hlo_s']:.1f} s + hlo passes "
              f"{passes['hlo_passes_s']:.1f} s + code generation {passes['codegen_s']:.1f} s "
              f"(module {passes['module']}); slowest passes: {slowest}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


_LOG_LINE = re.compile(r"^[IWEF]\d{4} (\d\d):(\d\d):(\d\d\.\d+)\s+(\d+) [\w.]+:\d+\] (.*)$")


class _PassLog:
    """This process's stderr (where XLA logs), routed into a temporary file from construction
    until `release`, with the log of XLA's HLO passes switched on. Must be made before jaxlib
    is loaded."""

    def __init__(self):
        os.environ["TF_CPP_MIN_LOG_LEVEL"] = "0"
        os.environ["TF_CPP_VMODULE"] = "hlo_pass_pipeline=1"
        sys.stderr.flush()
        self._file = tempfile.TemporaryFile(mode="w+")
        self._saved = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        self._lines = None

    def release(self) -> list[str]:
        """Restore stderr, echo to it every line that is not XLA's log, and return XLA's
        log lines (the same ones on a second call)."""
        if self._lines is None:
            sys.stderr.flush()
            os.dup2(self._saved, 2)
            os.close(self._saved)
            self._file.seek(0)
            lines = self._file.read().splitlines()
            self._file.close()
            for line in lines:
                if not _LOG_LINE.match(line):
                    print(line, file=sys.stderr)
            self._lines = [line for line in lines if _LOG_LINE.match(line)]
        return self._lines


def _time_of_day(hour: int, minute: int, second: float) -> float:
    """Seconds since midnight."""
    return hour * 3600 + minute * 60 + second


def _pass_summary(lines: list[str], xla_start: float, xla_s: float) -> dict:
    """XLA's compile of the module that spent longest in HLO passes, split by its pass log:
    seconds from `xla_start` (time of day, s) to its first pass (StableHLO to HLO), from its
    first to its last pass, and the rest of `xla_s` (code generation); and its passes by total
    time, largest first (pass pipelines, which also log as passes, left out)."""
    current, spans, times, pipelines = {}, {}, collections.defaultdict(collections.Counter), set()
    for line in lines:
        hh, mm, ss, thread, text = _LOG_LINE.match(line).groups()
        t = _time_of_day(int(hh), int(mm), float(ss))
        started = re.match(r"Running HLO pass pipeline on module (\S+): (.*)$", text)
        if started:
            current[thread] = started.group(1)
            pipelines.add(started.group(2).strip())
        module = current.get(thread)
        if module is None:
            continue
        first, _ = spans.get(module, (t, t))
        spans[module] = (first, t)
        timed = re.match(r"HLO pass: (\S+) time: .*?\((\d+) us\)", text)
        if timed:
            times[module][timed.group(1)] += int(timed.group(2)) * 1e-6
    if not spans:
        return {"module": None, "to_hlo_s": None, "hlo_passes_s": None, "codegen_s": None,
                "slowest": []}
    module = max(spans, key=lambda m: (spans[m][1] - spans[m][0]) % 86400)
    first, last = spans[module]
    to_hlo, passes = (first - xla_start) % 86400, (last - first) % 86400  # across midnight
    slowest = [(name, t) for name, t in times[module].most_common() if name not in pipelines]
    return {"module": module, "to_hlo_s": to_hlo, "hlo_passes_s": passes,
            "codegen_s": xla_s - to_hlo - passes,
            "slowest": [(name, round(t, 3)) for name, t in slowest[:20]]}


if __name__ == "__main__":
    sys.exit(main())
