"""The population sharded over several (host) devices gives the single-device results."""

import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import jax, numpy as np
    from pinojax import runner
    from pinojax.config import SimConfig

    assert len(jax.devices()) == 4, jax.devices()
    config = runner.RunConfig(ga=runner.GAConfig(population_size=8, generations=3),
                              sim=SimConfig(timestep_s=0.002, episode_s=0.3,
                                            solver_iterations=4, line_search_iterations=8),
                              seeds=2)
    problem = runner.problem_for(config.sim)
    results = {}
    for devices in (1, 4):
        step, _ = runner.compiled_step(config.sim, "biped10", "distance", 8, 2, 2,
                                       problem.genome.size, devices)
        state = runner.initial_state(config, problem)
        sharding = runner.state_sharding(devices)
        if sharding is not None:
            state = jax.device_put(state, sharding)
        history = []
        for _ in range(config.ga.generations):
            state, metrics = step(state, config.ga.params())
            history.append(np.asarray(metrics["fitness/mean"]))
        if devices == 4:
            assert len(state.population.sharding.device_set) == 4, state.population.sharding
        results[devices] = (np.asarray(state.population), np.array(history))
    np.testing.assert_allclose(results[1][1], results[4][1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(results[1][0], results[4][0], rtol=1e-5, atol=1e-6)
    print("SHARDED-EQUAL", np.abs(results[1][0] - results[4][0]).max())
""")


def test_sharded_run_equals_single_device():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4",
               JAX_PLATFORMS="cpu")
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "SHARDED-EQUAL" in done.stdout
