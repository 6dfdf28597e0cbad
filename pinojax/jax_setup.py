"""JAX set up for a command: the persistent compilation cache, and joining several processes."""

import os
from pathlib import Path

#: Where compiled XLA programs are kept between runs, unless $JAX_COMPILATION_CACHE_DIR says.
DEFAULT_COMPILE_CACHE = Path("~/.cache/pinojax/xla")


def enable_compile_cache(folder: str | None = None) -> None:
    """Turn on JAX's persistent compilation cache, so that a resume or another run of the same
    setting loads the compiled generation step from disk instead of compiling it again.

    The cache lives in `folder`, else $JAX_COMPILATION_CACHE_DIR, else DEFAULT_COMPILE_CACHE.
    """
    import jax

    folder = folder or os.environ.get("JAX_COMPILATION_CACHE_DIR") or str(
        DEFAULT_COMPILE_CACHE.expanduser())
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


def init_distributed(coordinator: str | None = None, num_processes: int | None = None,
                     process_id: int | None = None) -> None:
    """Join a multi-process JAX run (`jax.distributed.initialize`); call before any JAX work.

    Arguments left None are detected from the cluster environment (SLURM, Open MPI). On CPU the
    processes exchange data through gloo.
    """
    import jax

    if num_processes is not None and num_processes < 1:
        raise ValueError(f"--num-processes must be at least 1, got {num_processes}")
    if process_id is not None and num_processes is not None and not 0 <= process_id < num_processes:
        raise ValueError(f"--process-id must be in [0, {num_processes}), got {process_id}")
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    try:
        jax.distributed.initialize(coordinator, num_processes, process_id)
    except (RuntimeError, ValueError) as error:
        message = " ".join(str(error).split())
        raise ValueError(f"cannot join the multi-process run: {message[:300]}") from None
