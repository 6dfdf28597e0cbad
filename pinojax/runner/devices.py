"""Where a run's generation goes: the devices and processes it spans, and whether it fits."""

from __future__ import annotations

import jax
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from pinojax import evolve
from pinojax.config import GAConfig, RunConfig


def place(state, sharding):
    """`state` laid out as `sharding` says (a tree of shardings, or None to leave it), also when
    the devices belong to several processes (every process passes the same values)."""
    if sharding is None:
        return state

    def put(x, s):
        if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key):  # typed keys: put their data
            return jax.random.wrap_key_data(jax.device_put(jax.random.key_data(x), s),
                                            impl=jax.random.key_impl(x))
        return jax.device_put(x, s)

    return jax.tree_util.tree_map(put, state, sharding)


def _check_processes(devices: int) -> None:
    """A run of several processes must shard over the devices of all of them."""
    if jax.process_count() > 1 and devices != jax.device_count():
        raise ValueError(f"a run of {jax.process_count()} processes shards the population over "
                         f"all their {jax.device_count()} devices: pass --devices "
                         f"{jax.device_count()}")


def _any_process(flag: bool) -> bool:
    """True on every process if `flag` is true on any (a stop request reaches them all)."""
    if jax.process_count() == 1:
        return flag
    return bool(np.any(multihost_utils.process_allgather(np.array(flag))))


def state_sharding(devices: int, ga: GAConfig):
    """Shardings of the (seeds,)-batched EvolutionState: population axis over `devices`.

    The population axis is the only one split (a 1-D mesh named 'population'); XLA inserts the
    gathers that selection needs; an algorithm's archive is replicated. None for one device.
    """
    if devices == 1:
        return None
    available = jax.devices()
    if devices > len(available):
        raise ValueError(f"{devices} devices asked for, but only {len(available)} "
                         f"{available[0].platform} device(s) are visible")
    mesh = Mesh(np.array(available[:devices]), ("population",))
    split = NamedSharding(mesh, PartitionSpec(None, "population"))
    whole = NamedSharding(mesh, PartitionSpec())
    archive = jax.eval_shape(lambda: evolve.init_state(jax.random.key(0), ga.population_size, 1,
                                                       1, ga).archive)
    return evolve.EvolutionState(population=split, fitness=split, best_genome=whole,
                                 best_fitness=whole, generation=whole, key=whole,
                                 archive=jax.tree_util.tree_map(lambda _: whole, archive))


def available_memory_bytes(device) -> int | None:
    """Memory [bytes] one device can give a program: an accelerator's allocator limit, or on
    the CPU the least of the free memory, the cgroup limit and the address-space limit."""
    stats = device.memory_stats() if device.platform != "cpu" else None
    if stats and stats.get("bytes_limit"):
        return int(stats["bytes_limit"])
    limits = []
    try:
        with open("/proc/meminfo") as f:
            info = dict(line.split(":", 1) for line in f)
        limits.append(int(info["MemAvailable"].split()[0]) * 1024)
    except (OSError, KeyError, ValueError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limits.append(int(f.read()))
    except (OSError, ValueError):  # no cgroup v2 limit ("max")
        pass
    try:
        import resource
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            limits.append(soft)
    except (ImportError, ValueError, OSError):
        pass
    return min(limits) if limits else None


def check_memory(config: RunConfig, problem) -> None:
    """Refuse (one-line ValueError) a run whose generation would not fit in memory, before
    anything is written or compiled: the problem's estimate (`Problem.memory_bytes`) of
    evaluating the seeds x population genomes, split over the devices, against what one
    device has (`available_memory_bytes`)."""
    genomes = config.seeds * config.ga.population_size
    needed = problem.memory_bytes(genomes) / config.devices
    device = jax.devices()[0]
    available = available_memory_bytes(device)
    if available is None or needed <= available:
        return
    fits = max(1, int(config.ga.population_size * available / needed))
    raise ValueError(f"a generation of {genomes:,} genomes needs about {needed / 2**30:,.1f} GiB "
                     f"per {device.platform} device, {available / 2**30:,.1f} GiB are available: "
                     f"use --pop {fits:,} or less, fewer --seeds, or more --devices")

