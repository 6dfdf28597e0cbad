"""Checkpoints in a run folder: bit-exact round trip, newest first, refusals, fallbacks."""

import dataclasses
import json
import shutil
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pinojax.io.checkpoint import (
    CheckpointError,
    Checkpointer,
    restore_checkpoint,
    save_checkpoint,
)

POPULATION_SIZE, GENES = 64, 30  # the population dominates the data files
METADATA = {"population_size": POPULATION_SIZE, "genome_length": GENES, "robot": "biped10"}


@pytest.fixture(autouse=True)
def check_key_reuse():
    with jax.debug_key_reuse(True):
        yield


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FakeState:
    """Stands in for the evolution state: arrays of every kind the run keeps."""

    population: jax.Array  # (P, G) float32
    fitness: jax.Array  # (P,) float32, with NaN and -inf
    generation: jax.Array  # int32 scalar
    key: jax.Array  # typed PRNG key
    archive: dict  # numpy arrays and a Python scalar


def make_state(generation: int) -> FakeState:
    key_population, key_run = jax.random.split(jax.random.key(generation))
    fitness = jnp.linspace(-1.0, 1.0, POPULATION_SIZE).at[1].set(jnp.nan).at[2].set(-jnp.inf)
    return FakeState(
        population=jax.random.uniform(key_population, (POPULATION_SIZE, GENES), jnp.float32),
        fitness=fitness,
        generation=jnp.int32(generation),
        key=key_run,
        archive={
            "counts": np.arange(POPULATION_SIZE, dtype=np.int64) * (generation + 1),
            "best_genomes": np.full((2, GENES), 0.1 * generation, dtype=np.float64),
            "best_fitness": 0.5 + generation,
        },
    )


def abstract(state: FakeState) -> FakeState:
    """The state with its jax leaves replaced by ShapeDtypeStruct (numpy leaves kept)."""
    return jax.tree.map(
        lambda leaf: jax.ShapeDtypeStruct(leaf.shape, leaf.dtype)
        if isinstance(leaf, jax.Array)
        else leaf,
        state,
    )


def assert_bit_equal(restored: FakeState, original: FakeState) -> None:
    """Same structure, leaf types, dtypes, shapes and bytes (NaN payloads included)."""
    assert jax.tree.structure(restored) == jax.tree.structure(original)
    for got, want in zip(jax.tree.leaves(restored), jax.tree.leaves(original)):
        assert type(got) is type(want)
        if isinstance(want, jax.Array) and jax.dtypes.issubdtype(want.dtype, jax.dtypes.prng_key):
            assert got.dtype == want.dtype
            got, want = jax.random.key_data(got), jax.random.key_data(want)
        got, want = np.asarray(got), np.asarray(want)
        assert (got.dtype, got.shape) == (want.dtype, want.shape)
        assert got.tobytes() == want.tobytes()


def largest_array_file(run_dir, generation):
    """The biggest data file of a checkpoint's arrays (orbax's OCDBT store), i.e. the population."""
    folder = run_dir / "checkpoints" / str(generation) / "state" / "ocdbt.process_0" / "d"
    return max(folder.iterdir(), key=lambda path: path.stat().st_size)


def save_generations(run_dir, generations, max_to_keep=3):
    with Checkpointer(run_dir, METADATA, max_to_keep=max_to_keep) as checkpointer:
        for generation in generations:
            checkpointer.save(generation, make_state(generation))


def test_round_trip_is_bit_exact_into_abstract_and_concrete_templates(tmp_path):
    state = make_state(3)
    folder = save_checkpoint(tmp_path, 3, state, METADATA)
    assert folder == tmp_path / "checkpoints" / "3"

    generation, restored = restore_checkpoint(tmp_path, abstract(state), METADATA)
    assert generation == 3
    assert_bit_equal(restored, state)
    _, restored_from_concrete = restore_checkpoint(tmp_path, make_state(0), METADATA)
    assert_bit_equal(restored_from_concrete, state)
    # The restored key is a working typed key that draws what the original draws.
    draw = jax.random.normal(restored.key, (3,))
    np.testing.assert_array_equal(draw, jax.random.normal(state.key, (3,)))


def test_restore_picks_the_latest_generation_or_the_one_asked_for(tmp_path):
    save_generations(tmp_path, [1, 2, 5])

    generation, restored = restore_checkpoint(tmp_path, make_state(0), METADATA)
    assert generation == 5
    assert_bit_equal(restored, make_state(5))
    generation, restored = restore_checkpoint(tmp_path, make_state(0), METADATA, generation=2)
    assert generation == 2
    assert_bit_equal(restored, make_state(2))
    with pytest.raises(CheckpointError, match=r"no checkpoint for generation 4 .*\[1, 2, 5\]"):
        restore_checkpoint(tmp_path, make_state(0), METADATA, generation=4)


def test_metadata_mismatch_is_refused_naming_what_differs(tmp_path):
    save_checkpoint(tmp_path, 0, make_state(0), METADATA)
    other = {**METADATA, "population_size": 16, "robot": "pino"}

    with pytest.raises(CheckpointError) as error:
        restore_checkpoint(tmp_path, make_state(0), other)
    message = str(error.value)
    assert "\n" not in message
    assert f"population_size={POPULATION_SIZE} (this run: 16)" in message
    assert "robot='biped10' (this run: 'pino')" in message
    assert "genome_length" not in message


def test_metadata_survives_json_normalization(tmp_path):
    # Tuples come back from JSON as lists: the same fingerprint must still match.
    metadata = {"layout": ("hip", "knee"), "sizes": (3, 4)}
    save_checkpoint(tmp_path, 0, make_state(0), metadata)
    generation, _ = restore_checkpoint(tmp_path, make_state(0), metadata)
    assert generation == 0
    saved = json.loads((tmp_path / "checkpoints" / "0" / "metadata" / "metadata").read_text())
    assert saved == {"layout": ["hip", "knee"], "sizes": [3, 4]}


def test_template_of_other_shapes_or_dtypes_is_refused(tmp_path):
    save_checkpoint(tmp_path, 0, make_state(0), METADATA)
    template = dataclasses.replace(
        make_state(0),
        population=jnp.zeros((POPULATION_SIZE + 1, GENES), jnp.float32),
        generation=jnp.float32(0),
        key=jax.random.key(0, impl="rbg"),
    )

    with pytest.raises(CheckpointError) as error:
        restore_checkpoint(tmp_path, template, METADATA)
    message = str(error.value)
    stored = f"float32[{POPULATION_SIZE}, {GENES}]"
    asked = f"float32[{POPULATION_SIZE + 1}, {GENES}]"
    assert f"population is {stored} in the checkpoint but {asked} in the template" in message
    assert "generation is int32[] in the checkpoint but float32[]" in message
    assert "key is key<fry> stored as uint32[2] in the checkpoint but key<rbg>" in message


@pytest.mark.parametrize(
    "corruption", ["delete_array_file", "truncate_array_file", "flip_a_byte", "garbage_metadata"]
)
def test_corrupted_latest_falls_back_to_the_previous_one(tmp_path, corruption):
    save_generations(tmp_path, [1, 2])
    if corruption == "delete_array_file":
        largest_array_file(tmp_path, 2).unlink()
    elif corruption == "truncate_array_file":
        path = largest_array_file(tmp_path, 2)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif corruption == "flip_a_byte":
        # Orbax reads a flipped byte back without complaint; the sha256 catches it.
        path = largest_array_file(tmp_path, 2)
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))
    else:
        (tmp_path / "checkpoints" / "2" / "manifest" / "metadata").write_text('{"format": ')

    with pytest.warns(UserWarning, match="skipping corrupted checkpoint 2"):
        generation, restored = restore_checkpoint(tmp_path, make_state(0), METADATA)
    assert generation == 1
    assert_bit_equal(restored, make_state(1))
    with pytest.raises(CheckpointError, match="checkpoint 2 .* is unusable"):
        restore_checkpoint(tmp_path, make_state(0), METADATA, generation=2)


def test_saving_after_a_fallback_replaces_the_later_checkpoints(tmp_path):
    save_generations(tmp_path, [1, 2, 3])
    shutil.rmtree(tmp_path / "checkpoints" / "3" / "state")
    with Checkpointer(tmp_path, METADATA) as checkpointer:
        with pytest.warns(UserWarning, match="skipping corrupted checkpoint 3"):
            generation, _ = checkpointer.restore(make_state(0))
        assert generation == 2
        with pytest.warns(UserWarning, match=r"removing checkpoints \[3\]"):
            checkpointer.save(2, make_state(20))
        assert checkpointer.generations() == [1, 2]
        checkpointer.save(3, make_state(30))
        generation, restored = checkpointer.restore(make_state(0))
        assert generation == 3
        assert_bit_equal(restored, make_state(30))
        _, restored = checkpointer.restore(make_state(0), generation=2)
    assert_bit_equal(restored, make_state(20))


def test_an_interrupted_save_is_ignored_then_cleaned_up(tmp_path):
    save_generations(tmp_path, [1])
    leftover = tmp_path / "checkpoints" / "2.orbax-checkpoint-tmp-1765000000"
    leftover.mkdir()
    (leftover / "partial").write_bytes(b"half a checkpoint")

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        generation, _ = restore_checkpoint(tmp_path, make_state(0), METADATA)
    assert generation == 1
    save_generations(tmp_path, [2])
    assert sorted(path.name for path in (tmp_path / "checkpoints").iterdir()) == ["1", "2"]


def test_only_garbage_or_no_checkpoints_raises(tmp_path):
    with pytest.raises(CheckpointError, match="no run folder"):
        restore_checkpoint(tmp_path / "missing", make_state(0), METADATA)
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(CheckpointError, match="no checkpoints in"):
        restore_checkpoint(tmp_path, make_state(0), METADATA)

    (tmp_path / "checkpoints" / "7").mkdir(parents=True)
    (tmp_path / "checkpoints" / "7" / "junk").write_bytes(b"\x00garbage")
    with pytest.warns(UserWarning, match="skipping corrupted checkpoint 7"):
        with pytest.raises(CheckpointError) as error:
            restore_checkpoint(tmp_path, make_state(0), METADATA)
    assert "no usable checkpoint" in str(error.value)
    assert "\n" not in str(error.value)


def test_max_to_keep_keeps_only_the_newest(tmp_path):
    save_generations(tmp_path, range(5), max_to_keep=2)

    folders = sorted(path.name for path in (tmp_path / "checkpoints").iterdir())
    assert folders == ["3", "4"]
    with Checkpointer(tmp_path, METADATA) as checkpointer:
        assert checkpointer.generations() == [3, 4]


def test_leaves_that_cannot_be_saved_are_rejected(tmp_path):
    with pytest.raises(TypeError, match="'name'"):
        save_checkpoint(tmp_path, 0, {"name": "biped10"}, METADATA)
    with pytest.raises(TypeError, match="JSON-serializable"):
        save_checkpoint(tmp_path, 0, make_state(0), {"bad": object()})


def test_a_long_tensorstore_error_keeps_the_operating_systems_reason():
    from pinojax.io.orbax_quiet import brief as _brief

    text = ('RESOURCE_EXHAUSTED: Error writing "x/0" in OCDBT database at local file '
            f'"/tmp/{"d" * 120}/run/checkpoints/0.orbax-checkpoint-tmp/state/ocdbt.process_0/": '
            'Failed to write 516598 bytes to file 14: No space left on device '
            "[os_error_code='28'] [source locations='tensorstore/kvstore/file/file_key_value']")
    brief = _brief(ValueError(text))
    assert len(brief) < 260 and brief.startswith("ValueError: RESOURCE_EXHAUSTED")
    assert brief.endswith("(No space left on device [os_error_code='28'])")
    assert _brief(OSError(28, "No space left on device")) == (
        "OSError: [Errno 28] No space left on device")


def test_history_rows_land_under_their_own_header(tmp_path):
    """A resumed run appends to history.csv only under the header it would write itself: rows of
    other columns (another version of pinojax) are a one-line error and leave the file whole;
    an emptied file gets its header again."""
    from pinojax.io import results

    results.append_history(tmp_path, [{"generation": 0, "seed": 0, "fitness/best": 0.5}])
    before = (tmp_path / results.HISTORY).read_bytes()
    with pytest.raises(ValueError, match="new: episode/turning_rad; gone: none") as error:
        results.append_history(tmp_path, [{"generation": 1, "seed": 0, "fitness/best": 0.6,
                                           "episode/turning_rad": 3.0}])
    assert len(str(error.value).splitlines()) == 1
    assert (tmp_path / results.HISTORY).read_bytes() == before
    results.append_history(tmp_path, [{"generation": 1, "seed": 0, "fitness/best": 0.6}])
    assert [r["generation"] for r in results.read_history(tmp_path)] == [0.0, 1.0]
    assert results.read_history(tmp_path, before_generation=0) == []  # emptied
    results.append_history(tmp_path, [{"generation": 0, "seed": 0, "fitness/best": 0.7}])
    assert results.read_history(tmp_path) == [{"generation": 0.0, "seed": 0.0,
                                               "fitness/best": 0.7}]
