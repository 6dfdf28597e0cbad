"""Per-genome morphology: edited fields of one `mjx.Model`, and what MuJoCo derives from them.

The whole population shares one compiled MJCF (the nominal robot). A genome's body differs only
in numbers: body positions, inertial frames, masses, inertias, geom sizes and positions. The
robot computes those numbers in JAX (`Robot.edit_geometry`, e.g. `robots.biped10_edit`); this
module applies them, so that `jax.vmap` turns one model into a batch of models inside the jitted
generation step, with no recompilation.

Changing lengths and masses also changes constants that MuJoCo's compiler derives once
(`mj_setConst`) and MJX never recomputes: the subtree masses, the inverse weights of bodies and
dofs at `qpos0` (the constraint solver's regularisation reads them) and the mean inertia (the
solver's tolerance scale). `derived_constants` recomputes them as `engine_setconst.c` does, so an
edited model steps exactly as a freshly compiled MJCF of the same lengths.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
import mujoco
from pinojax.engine._mjx import mjx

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


def edited_fields(model: mjx.Model, fields: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """`fields` (one genome's edit, a robot's `edit_geometry`) and the constants MuJoCo derives
    from them, recomputed (`derived_constants`): {dotted model field: array}."""
    derived = derived_constants(model.tree_replace(fields))
    derived["stat.meaninertia"] = derived.pop("meaninertia")
    return {**fields, **derived}


def edit_model(model: mjx.Model, fields: dict[str, jax.Array]) -> mjx.Model:
    """`model` with one genome's edited `fields` applied and the constants MuJoCo derives from
    them recomputed."""
    return model.tree_replace(edited_fields(model, fields))


def unbatched_axes(model: mjx.Model) -> mjx.Model:
    """The in_axes of one model shared by every world: None at every field."""
    return jax.tree_util.tree_map(lambda _: None, model)


def batched(models: mjx.Model, in_axes, fields: dict[str, jax.Array]):
    """`models` with `fields` {dotted name: (N, ...) array} set, and their in_axes: 0 at those
    fields, the rest as `in_axes` says (None: nothing batched yet). The one in_axes builder of
    the morphology and the conditions (`pinojax.engine.conditions.randomize`)."""
    axes = unbatched_axes(models) if in_axes is None else in_axes
    return models.tree_replace(fields), axes.tree_replace({name: 0 for name in fields})


def build_models(model: mjx.Model, edit: Callable[[jax.Array], dict], params: jax.Array):
    """A batch of models, one per row of `params` (P, ...), and the `in_axes` tree that vmaps
    over it; `edit(row) -> fields` is the robot's edit of one genome (its link lengths).

    Only the edited fields (the robot's and what MuJoCo derives from them) carry the population
    axis; everything else stays shared.
    """
    fields = jax.vmap(lambda one: edited_fields(model, edit(one)))(params)
    return batched(model, None, fields)
