import jax.numpy as jnp
import numpy as np
import pytest

from conftest import build_models, edit_model
from pinojax.engine import morphology
from pinojax.robots import BIPED10, biped10, get


@pytest.fixture(scope="module")
def edit_fn(biped, nominal_mjx):
    """conftest's jitted edit, the model an argument (not a constant baked into the program):
    the program test_physics compiles too, so the run's persistent cache shares it."""
    return lambda lengths: edit_model(nominal_mjx, biped["index"], lengths)


def random_lengths(rng):
    thigh, shank = rng.uniform(0.04, 0.24, size=2)
    return biped10.lengths_from_leg(thigh, shank)


#: What the biped's edit changes and what MuJoCo derives from it, against a compiled MJCF.
EDITED_FIELDS = (
    "body_pos", "body_ipos", "body_mass", "body_inertia", "body_subtreemass",
    "body_invweight0", "dof_invweight0", "geom_size", "geom_pos", "geom_rbound", "geom_aabb",
    "site_pos", "qpos0",
)


@pytest.mark.parametrize("trial", range(4))
def test_edited_model_matches_compiled_mjcf(edit_fn, trial):
    lengths = random_lengths(np.random.default_rng(trial))
    edited = edit_fn(jnp.array(lengths))
    reference = BIPED10.compile(lengths)
    for field in EDITED_FIELDS:
        ours, theirs = np.asarray(getattr(edited, field)), getattr(reference, field)
        scale = np.maximum(np.abs(theirs), 1e-9)
        assert np.max(np.abs(ours - theirs) / scale) <= 1e-6, field
    assert float(edited.stat.meaninertia) == pytest.approx(reference.stat.meaninertia, rel=1e-6)


def test_derived_constants_change_with_lengths(edit_fn):
    short = edit_fn(jnp.array(biped10.lengths_from_leg(0.05, 0.05)))
    long = edit_fn(jnp.array(biped10.lengths_from_leg(0.22, 0.22)))
    assert not np.allclose(short.dof_invweight0, long.dof_invweight0, rtol=1e-3)
    assert not np.allclose(short.body_subtreemass, long.body_subtreemass, rtol=1e-3)


@pytest.mark.slow  # compiles programs of its own (a minute on 2 cores)
def test_batched_models_carry_each_genome(biped, nominal_mjx):
    # Five robots: the batch shape of test_physics's `batches`, whose compiled build this shares
    rng = np.random.default_rng(5)
    lengths = jnp.array([random_lengths(rng) for _ in range(5)])
    models, in_axes = build_models(nominal_mjx, biped["index"], lengths)
    assert models.body_mass.shape == (5, nominal_mjx.nbody)
    assert in_axes.body_mass == 0 and in_axes.geom_friction is None
    for k in range(5):
        ref = BIPED10.compile(tuple(np.asarray(lengths[k])))
        np.testing.assert_allclose(models.body_subtreemass[k], ref.body_subtreemass, rtol=1e-9)


@pytest.mark.parametrize("lengths, words", [
    ((0.514, -0.1, 0.38), "at least"),
    ((0.9, 0.2, 0.2), "must equal 1.074"),
    ((0.5, 0.1), "expected 3 lengths"),
])
def test_bad_lengths_are_one_line_errors(lengths, words):
    with pytest.raises(ValueError) as error:
        BIPED10.compile(lengths)
    assert words in str(error.value) and "\n" not in str(error.value)


def test_unknown_names_list_the_choices():
    with pytest.raises(ValueError, match="choose one of biped10"):
        get("atlas")
    from pinojax.engine.sim_config import SimConfig
    with pytest.raises(ValueError, match="euler, rk4, implicitfast"):
        SimConfig(integrator="implicit")
