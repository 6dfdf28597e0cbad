"""Re-simulate a genome in native MuJoCo (the C engine) as a cross-check of the MJX rollout.

The controller and the PD law are the same JAX functions the rollout uses, run on the CPU one
control step at a time; the physics is `mujoco.mj_step` on a model compiled from the robot's
MJCF. The same metrics are accumulated with NumPy, so a walker evolved in MJX can be checked
to walk in the C engine too.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax.config import SimConfig
from pinojax.control.base import Controller, Observation
from pinojax.control.pd import pd_torque
from pinojax.robots import Layout
from pinojax.rollout import with_options


def initial_state_native(mj_model: mujoco.MjModel, layout: Layout, joint_angles_rad,
                         root_velocity_m_s, penetration_m: float = 0.0) -> mujoco.MjData:
    """MjData at the initial posture, lowered until the lowest foot sphere is `penetration_m`
    into the floor (as `rollout.initial_data`)."""
    data = mujoco.MjData(mj_model)
    data.qpos[:] = mj_model.qpos0
    data.qpos[layout.joint_qpos] = np.asarray(joint_angles_rad)
    mujoco.mj_kinematics(mj_model, data)
    bottom = (data.geom_xpos[layout.foot_geoms, 2] - mj_model.geom_size[layout.foot_geoms, 0])
    data.qpos[layout.root_qpos + 2] -= bottom.min() + penetration_m
    data.qvel[:] = 0
    data.qvel[layout.root_dof:layout.root_dof + 2] = np.asarray(root_velocity_m_s)
    mujoco.mj_forward(mj_model, data)
    return data


@functools.partial(jax.jit, static_argnames=("controller", "dt_s"))
def _policy(controller: Controller, params, state, obs: Observation, dt_s: float, kp, kd,
            limit):
    state, targets = controller.step(params, state, obs, dt_s)
    torque = pd_torque(targets, obs.joint_angles_rad, obs.joint_velocities_rad_s, kp, kd, limit)
    return state, torque


def native_trajectory(mj_model: mujoco.MjModel, layout: Layout, sim: SimConfig,
                      controller: Controller, params, joint_angles_rad, root_velocity_m_s, *,
                      kp: float, kd: float, torque_limit: float, steps: int | None = None):
    """Step the C engine with the JAX controller; returns dict of (T, ...) NumPy arrays.

    Recorded after each control step, like `rollout.trajectory`: time_s, qpos,
    joint_angles_rad, foot_force_per_weight.
    """
    model = with_options(mj_model, sim)
    data = initial_state_native(model, layout, joint_angles_rad, root_velocity_m_s,
                                sim.initial_penetration_m)
    weight = model.body_subtreemass[layout.root_body] * -model.opt.gravity[2]
    steps = sim.control_steps if steps is None else steps
    state = controller.init(params)
    record = {"time_s": [], "qpos": [], "joint_angles_rad": [], "foot_force_per_weight": []}
    for _ in range(steps):
        obs = Observation(
            joint_angles_rad=jnp.asarray(data.qpos[layout.joint_qpos]),
            joint_velocities_rad_s=jnp.asarray(data.qvel[layout.joint_dof]),
            foot_force_per_weight=jnp.asarray(data.sensordata[layout.foot_sensor_adr] / weight),
            time_s=jnp.asarray(data.time))
        state, torque = _policy(controller, params, state, obs, sim.control_dt_s, kp, kd,
                                torque_limit)
        data.ctrl[:] = np.asarray(torque)
        for _ in range(sim.control_every):
            mujoco.mj_step(model, data)
        record["time_s"].append(data.time)
        record["qpos"].append(data.qpos.copy())
        record["joint_angles_rad"].append(data.qpos[layout.joint_qpos].copy())
        record["foot_force_per_weight"].append(data.sensordata[layout.foot_sensor_adr] / weight)
    return {k: np.asarray(v) for k, v in record.items()}
