"""The conditions of an evaluation, applied to a batch of models in one place.

`sample_conditions` of a robot task draws them (`Perturbation`, a leading (N,) axis, one per
episode); `randomize` edits each world's model fields for them (friction, gravity on a slope,
link masses with what MuJoCo derives from them, a rough floor) and returns the models with the
`in_axes` that vmaps over them, the shape of MuJoCo Playground's `domain_randomize`. The fields
it batches are those the edit returns, so each is named once. The push is no model field: the
rollout applies it (`rollout.simulate_population`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from pinojax.engine import floor, morphology, rollout


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Perturbation:
    """The conditions of N episodes (a leading (N,) axis): a push, a floor friction and, where
    `SimConfig.slope_max_deg`, `mass_scale_max` and `rough_max_m` are set, a slope, the links'
    masses and a rough floor."""

    push: rollout.Push            # (N,) pushes
    friction_scale: jax.Array     # (N,) factor on every geom's sliding friction
    slope_rad: jax.Array | None = None  # (N,) floor descending along +x (`floor.slope_gravity`)
    mass_scale: jax.Array | None = None  # (N, nbody) factor on each body's mass and inertia
    floor_elevation: jax.Array | None = None  # (N, nrow * ncol) the rough floor (`floor`)


def world_fields(model, conditions: Perturbation, *, friction: bool = True,
                 grid: floor.Grid | None = None) -> dict[str, jax.Array]:
    """The model fields {dotted name: array} of one world (`conditions` without the (N,) axis)
    that its conditions change: the geoms' sliding friction (where `friction`), gravity on its
    slope, its links' masses and inertias with the constants MuJoCo derives from them (as
    `mj_setConst` does for the C engine's replay) and the rough floor's elevation (`grid`)."""
    dtype = model.opt.timestep.dtype
    fields = {}
    if friction:
        scale = conditions.friction_scale.astype(dtype)
        factor = jnp.stack([scale, jnp.ones_like(scale), jnp.ones_like(scale)])[None, :]
        fields["geom_friction"] = model.geom_friction * factor
    if conditions.slope_rad is not None:
        fields["opt.gravity"] = floor.slope_gravity(jnp, model.opt.gravity,
                                                      conditions.slope_rad.astype(dtype))
    if conditions.mass_scale is not None:
        scale = conditions.mass_scale.astype(dtype)
        fields |= morphology.edited_fields(model, {
            "body_mass": model.body_mass * scale,
            "body_inertia": model.body_inertia * scale[:, None]})
    if conditions.floor_elevation is not None:
        data = model.hfield_data
        fields["hfield_data"] = data.at[grid.adr:grid.adr + grid.size].set(
            conditions.floor_elevation.astype(data.dtype))
    return fields


def randomize(models, in_axes, conditions: Perturbation, *, friction: bool = True,
              grid: floor.Grid | None = None):
    """Models (N,) under their conditions (N,) and the in_axes that vmaps over them.

    `models`, `in_axes` are a batch as `morphology.build_models` returns it, or one model and
    None (nothing batched yet); `world_fields` says what changes (`friction`: whether the
    floor's friction varies; `grid`: the rough floor, where `conditions.floor_elevation`).
    """
    axes = morphology.unbatched_axes(models) if in_axes is None else in_axes
    conditions = dataclasses.replace(conditions, push=None)  # the rollout's, not the model's
    fields = jax.vmap(lambda model, one: world_fields(model, one, friction=friction, grid=grid),
                      in_axes=(axes, 0))(models, conditions)
    return morphology.batched(models, in_axes, fields)
