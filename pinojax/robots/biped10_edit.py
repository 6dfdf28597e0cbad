"""The biped's morphology edit: (upper body, thigh, shank) lengths -> fields of its `mjx.Model`.

`MorphologyIndex` finds, once, the bodies, geoms and site a length change moves;
`edit_geometry` computes their new numbers in JAX (what `biped10.mjcf` would write for those
lengths). `pinojax.engine.morphology.edit_model` applies them and recomputes the derived constants.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
from pinojax.engine._mjx import mjx

from pinojax.robots import biped10


@dataclasses.dataclass(frozen=True)
class MorphologyIndex:
    """Static indices into the nominal model of everything a length edit touches."""

    link_bodies: tuple[tuple[int, ...], ...]   # per length: bodies of that link
    link_geoms: tuple[tuple[int, ...], ...]    # per length: capsule geoms of that link
    link_direction: tuple[tuple[float, ...], ...]  # +1 link grows up (upper body), -1 down
    child_bodies: tuple[tuple[int, ...], ...]  # per length: bodies hung at the link's end
    head_site: int
    root_body: int

    @staticmethod
    def from_model(mj_model: mujoco.MjModel) -> "MorphologyIndex":
        def body(name):
            return mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name)

        def geom(name):
            return mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, name)

        link_bodies, link_geoms, link_dir, children = [], [], [], []
        for name in biped10.LENGTH_NAMES:
            names = biped10.LINK_BODIES[name]
            link_bodies.append(tuple(body(n) for n in names))
            link_geoms.append(tuple(geom(n) for n in names))
            link_dir.append(tuple(1.0 if name == "upper_body" else -1.0 for _ in names))
            children.append(tuple(body(c) for c, parent in biped10.CHILD_OFFSETS.items()
                                  if parent == name))
        return MorphologyIndex(
            link_bodies=tuple(link_bodies), link_geoms=tuple(link_geoms),
            link_direction=tuple(link_dir), child_bodies=tuple(children),
            head_site=mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, "head"),
            root_body=body("pelvis"),
        )


def edit_geometry(model: mjx.Model, index: MorphologyIndex, lengths: jax.Array,
                  spec: biped10.Biped10Spec) -> dict[str, jax.Array]:
    """Geometric and inertial fields for one genome's lengths (3,) [m], as a dict of arrays.

    Masses are line density x length; inertias are those of a solid cylinder about its centre
    (`biped10.rod_inertia`), the same formulas the MJCF generator writes into `<inertial>`.
    """
    fields = {name: getattr(model, name) for name in (
        "body_pos", "body_ipos", "body_mass", "body_inertia", "geom_size", "geom_pos",
        "geom_rbound", "geom_aabb", "site_pos", "qpos0")}
    densities = (spec.upper_density_kg_per_m, spec.leg_density_kg_per_m, spec.leg_density_kg_per_m)
    radii = (spec.upper_radius_m, spec.leg_radius_m, spec.leg_radius_m)
    for k in range(3):
        length, rho, radius = lengths[k], densities[k], radii[k]
        mass = rho * length
        inertia = jnp.stack(biped10.rod_inertia(mass, length, radius))
        for b, g, direction in zip(index.link_bodies[k], index.link_geoms[k],
                                   index.link_direction[k]):
            centre = jnp.stack([0.0, 0.0, direction * length / 2])
            fields["body_ipos"] = fields["body_ipos"].at[b].set(centre)
            fields["body_mass"] = fields["body_mass"].at[b].set(mass)
            fields["body_inertia"] = fields["body_inertia"].at[b].set(inertia)
            fields["geom_pos"] = fields["geom_pos"].at[g].set(centre)
            fields["geom_size"] = fields["geom_size"].at[g, 1].set(length / 2)
            fields["geom_rbound"] = fields["geom_rbound"].at[g].set(radius + length / 2)
            fields["geom_aabb"] = fields["geom_aabb"].at[g, 5].set(radius + length / 2)
        for child in index.child_bodies[k]:
            fields["body_pos"] = fields["body_pos"].at[child, 2].set(-length)
    fields["site_pos"] = fields["site_pos"].at[index.head_site, 2].set(lengths[0])
    height = biped10.standing_height_m((lengths[0], lengths[1], lengths[2]), spec)
    fields["body_pos"] = fields["body_pos"].at[index.root_body, 2].set(height)
    fields["qpos0"] = fields["qpos0"].at[2].set(height)
    return fields
