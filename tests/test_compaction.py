"""Batch compaction of the population rollout (`SimConfig.compaction`): the staged loop gives
the plain loop's result while it runs its late chunks on smaller batches."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.engine import rollout
from pinojax.engine.sim_config import SimConfig
from pinojax import problems


def test_compaction_sizes_quarter_the_batch_per_stage():
    assert SimConfig().compaction_sizes(100) == ()
    assert SimConfig(compaction=2).compaction_sizes(100) == (25, 7)
    assert SimConfig(compaction=3).compaction_sizes(5) == (2, 1)  # never below one robot
    assert "compaction" not in SimConfig(compaction=2).fingerprint()  # resumable either way


@pytest.mark.parametrize("sizes", [(), (4,), (4, 2), (8, 3, 1)])
def test_staged_loop_equals_the_plain_loop_on_smaller_batches(sizes):
    """Sixteen 'robots' that live 1..40 chunks and accumulate a value of their own row and
    batch input: every row ends as in the plain loop, and each stage runs on its batch size."""
    lives = jnp.array([3, 40, 1, 7, 7, 12, 2, 30, 5, 5, 9, 1, 22, 4, 16, 11])
    gains = jnp.arange(16.0) + 0.5
    traced_sizes = []

    def running(carry):
        return carry["t"] < carry["life"]

    def body(batch, carry):
        traced_sizes.append(batch.shape[0])  # at trace time: one entry per stage
        go = running(carry)
        return {"t": jnp.where(go, carry["t"] + 1, carry["t"]), "life": carry["life"],
                "sum": jnp.where(go, carry["sum"] + batch * carry["t"], carry["sum"])}

    start = {"t": jnp.zeros(16, jnp.int32), "life": lives, "sum": jnp.zeros(16)}
    plain = jax.jit(lambda c: rollout.staged_while(running, body, gains, c, ()))(start)
    traced_sizes.clear()
    staged = jax.jit(lambda c: rollout.staged_while(running, body, gains, c, sizes))(start)
    assert traced_sizes == [16, *sizes]
    for name in plain:
        np.testing.assert_array_equal(np.asarray(staged[name]), np.asarray(plain[name]))
    np.testing.assert_array_equal(np.asarray(plain["t"]), np.asarray(lives))


@pytest.fixture
def simulated_zdt():
    """ZDT1 registered as a task whose settings are the simulation's (a cheap stand-in for a
    robot task's command line)."""
    from pinojax.config import RunConfig

    problems.register("zdt_simulated", "zdt_problem:make", presets=lambda name: {
        "default": RunConfig(problem=name, objectives=("f1",), sim=SimConfig())})
    yield "zdt_simulated"
    problems._REGISTRY.pop("zdt_simulated", None)
    problems._PRESETS.pop("zdt_simulated", None)


@pytest.mark.slow  # compiles programs of its own (a minute on 2 cores)
def test_a_resumed_run_may_change_the_compaction(tmp_path, capsys, simulated_zdt):
    from pinojax import cli

    flags = ["--problem", simulated_zdt, "--pop", "8", "--no-progress", "--no-compile-cache"]
    folder = tmp_path / "run"
    assert cli.coevolve_main([*flags, "--generations", "2", "--out", str(folder)]) == 0
    plugin = ["--problem", simulated_zdt]
    args = cli.parse_coevolve(["--resume", str(folder), *plugin, "--generations", "3",
                               "--compaction", "1"])
    assert cli._resumed_config(args).sim.compaction == 1
    # A resumable flag at its default value counts when it is given (also as --flag=value): a
    # run of 2 generations goes on to the default 300.
    argv = ["--resume", str(folder), *plugin, "--generations", "300", "--compaction=0"]
    resumed = cli._resumed_config(cli.parse_coevolve(argv), argv)
    assert (resumed.generations, resumed.sim.compaction) == (300, 0)
    assert cli._resumed_config(cli.parse_coevolve(["--resume", str(folder), *plugin])
                               ).generations == 2
    assert cli.coevolve_main(["--resume", str(folder), *plugin, "--generations", "3",
                              "--compaction", "1", "--no-progress", "--no-compile-cache"]) == 0
    # config.json says what the run does now (it is what the next resume starts from).
    saved = problems.load_config(folder)
    assert (saved.generations, saved.sim.compaction) == (3, 1)
    with pytest.raises(SystemExit):
        cli.coevolve_main(["--resume", str(folder), *plugin, "--generations", "4",
                           "--episode-s", "2", "--no-progress"])
    err = capsys.readouterr().err
    assert "--episode-s cannot be changed when resuming (only --generations, --devices, " \
           "--compaction)" in err, err
