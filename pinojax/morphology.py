"""Per-genome morphology: link lengths -> edited fields of one `mjx.Model`.

The whole population shares one compiled MJCF (the nominal robot). A genome's body differs only
in numbers: body positions, inertial frames, masses, inertias, geom sizes and positions. This
module computes those numbers in JAX, so that `jax.vmap` turns one model into a batch of models
inside the jitted generation step, with no recompilation.

Changing lengths and masses also changes constants that MuJoCo's compiler derives once
(`mj_setConst`) and MJX never recomputes: the subtree masses, the inverse weights of bodies and
dofs at `qpos0` (the constraint solver's regularisation reads them) and the mean inertia (the
solver's tolerance scale). `derived_constants` recomputes them as `engine_setconst.c` does, so an
edited model steps exactly as a freshly compiled MJCF of the same lengths.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from pinojax.robots import biped10

#: Model fields that differ between genomes (all edited or derived here).
EDITED_FIELDS = (
    "body_pos", "body_ipos", "body_mass", "body_inertia", "body_subtreemass",
    "body_invweight0", "dof_invweight0", "geom_size", "geom_pos", "geom_rbound", "geom_aabb",
    "site_pos", "qpos0",
)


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
                  spec: biped10.Biped10Spec = biped10.DEFAULT_SPEC) -> dict[str, jax.Array]:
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


def derived_constants(model: mjx.Model) -> dict[str, jax.Array]:
    """Constants that `mj_setConst` derives from masses and geometry, recomputed in JAX.

    Returns body_subtreemass (nbody,), body_invweight0 (nbody, 2), dof_invweight0 (nv,) and the
    mean inertia (trace of the mass matrix at qpos0 / nv, kg*m^2). Assumes what holds for every
    robot here: one kinematic tree, no body welded to the world but the world itself, and only
    free and hinge joints.
    """
    # Subtree masses: children come after their parents in MuJoCo's body order.
    subtree = model.body_mass
    for b in range(model.nbody - 1, 0, -1):
        subtree = subtree.at[model.body_parentid[b]].add(subtree[b])

    # Mass matrix at qpos0 (com_pos reads the subtree masses).
    model = model.tree_replace({"body_subtreemass": subtree})
    data = mjx.make_data(model)
    data = data.replace(qpos=model.qpos0)
    data = mjx.kinematics(model, data)
    data = mjx.com_pos(model, data)
    data = mjx.crb(model, data)
    mass_matrix = mjx.full_m(model, data)
    mass_inverse = jnp.linalg.inv(mass_matrix)

    # Bodies: average diagonal of J M^-1 J^T for the COM's translation and rotation Jacobians.
    def body_weight(body_id):
        jacp, jacr = mjx.jac(model, data, data.xipos[body_id], body_id)
        trans = jnp.trace(jacp.T @ mass_inverse @ jacp) / 3
        rot = jnp.trace(jacr.T @ mass_inverse @ jacr) / 3
        return jnp.stack([trans, rot])

    body_inv = jnp.concatenate([
        jnp.zeros((1, 2), mass_matrix.dtype),
        jax.vmap(body_weight)(jnp.arange(1, model.nbody)),
    ])

    # Dofs: diagonal of M^-1, averaged over the 3 translations and 3 rotations of a free joint.
    diag = jnp.diag(mass_inverse)
    dof_inv = diag
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            adr = model.jnt_dofadr[j]
            dof_inv = dof_inv.at[adr:adr + 3].set(diag[adr:adr + 3].mean())
            dof_inv = dof_inv.at[adr + 3:adr + 6].set(diag[adr + 3:adr + 6].mean())
    meaninertia = jnp.trace(mass_matrix) / model.nv
    return {"body_subtreemass": subtree, "body_invweight0": body_inv,
            "dof_invweight0": dof_inv, "meaninertia": meaninertia}


def edit_model(model: mjx.Model, index: MorphologyIndex, lengths: jax.Array,
               spec: biped10.Biped10Spec = biped10.DEFAULT_SPEC) -> mjx.Model:
    """The nominal `model` with one genome's lengths (3,) [m] applied, derived constants included."""
    model = model.tree_replace(edit_geometry(model, index, lengths, spec))
    derived = derived_constants(model)
    meaninertia = derived.pop("meaninertia")
    model = model.tree_replace(derived)
    return model.tree_replace({"stat.meaninertia": meaninertia})


def build_models(model: mjx.Model, index: MorphologyIndex, lengths: jax.Array,
                 spec: biped10.Biped10Spec = biped10.DEFAULT_SPEC):
    """A batch of models for lengths (P, 3) [m] and the `in_axes` tree that vmaps over it.

    Only the edited fields carry the population axis; everything else stays shared.
    """
    batched = jax.vmap(lambda one: edit_model(model, index, one, spec))(lengths)
    in_axes = jax.tree_util.tree_map(lambda _: None, model)
    in_axes = in_axes.tree_replace({name: 0 for name in EDITED_FIELDS + ("stat.meaninertia",)})
    shared = model.tree_replace({name: getattr(batched, name) for name in EDITED_FIELDS})
    shared = shared.tree_replace({"stat.meaninertia": batched.stat.meaninertia})
    return shared, in_axes


def compiled_model(lengths, spec: biped10.Biped10Spec = biped10.DEFAULT_SPEC,
                   **mjcf_options) -> mujoco.MjModel:
    """A native MjModel compiled from the MJCF of `lengths` (the oracle for the JAX edits)."""
    return mujoco.MjModel.from_xml_string(biped10.mjcf(lengths, spec, **mjcf_options))
