"""Re-simulate a genome in native MuJoCo (the C engine) as a cross-check of the MJX rollout.

The controller and the PD law are the same JAX functions the rollout uses, run on the CPU one
control step at a time; the physics is `mujoco.mj_step` on a model compiled from the robot's
MJCF. The episode's rules are the rollout's own (`pinojax.engine.episode`), run in NumPy float64, so
a walker evolved in MJX can be checked to walk in the C engine too.
"""

from __future__ import annotations

import functools

import jax
import mujoco
import numpy as np

from pinojax.engine import episode, floor, gait
from pinojax.control.base import Controller, Observation
from pinojax.control.pd import pd_torque
from pinojax.robots import Layout
from pinojax.engine.floor import slope_gravity
from pinojax.engine.rollout import trunk_pitch_roll, with_options
from pinojax.engine.sim_config import SimConfig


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
def _policy(controller: Controller, params, state, joint_angles_rad, joint_velocities_rad_s,
            foot_force_per_weight, root_xmat, time_s, dt_s: float, kp, kd, limit):
    """One control step of `controller` and the PD law on the C engine's readings (NumPy in,
    one compiled call: converting each reading to a JAX array first cost more than the
    physics)."""
    pitch, roll = trunk_pitch_roll(root_xmat)
    obs = Observation(joint_angles_rad=joint_angles_rad,
                      joint_velocities_rad_s=joint_velocities_rad_s,
                      foot_force_per_weight=foot_force_per_weight, trunk_pitch_rad=pitch,
                      trunk_roll_rad=roll, time_s=time_s)
    state, targets = controller.step(params, state, obs, dt_s)
    torque = pd_torque(targets, obs.joint_angles_rad, obs.joint_velocities_rad_s, kp, kd, limit)
    return state, torque


def native_trajectory(mj_model: mujoco.MjModel, layout: Layout, sim: SimConfig,
                      controller: Controller, params, joint_angles_rad, root_velocity_m_s, *,
                      kp: float, kd: float, torque_limit: float, steps: int | None = None):
    """Step the C engine with the JAX controller; returns dict of (T, ...) NumPy arrays.

    Recorded after each control step, like `rollout.trajectory`: time_s, qpos,
    joint_angles_rad, foot_force_per_weight, alive, com_m (see `native_episode`).
    """
    record, _ = native_episode(mj_model, layout, sim, controller, params, joint_angles_rad,
                               root_velocity_m_s, kp=kp, kd=kd, torque_limit=torque_limit,
                               steps=steps)
    return record


# --------------------------------------------------------------------------------------------
# The episode's rules (`pinojax.engine.episode`) on the C engine's state, in NumPy float64
# --------------------------------------------------------------------------------------------


def native_step_reading(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout,
                        effort=(0.0, 0.0, 0.0)) -> episode.StepReading:
    """What the episode's rules read of `data` after a control step (as `rollout.read_step`),
    in float64; `effort` is the control step's (integral of sum |tau| [N*m*s],
    mechanical energy [J], peak power [W]) over its physics steps. Like the rollout, it reads
    the kinematics that `mj_step` left in `data` (computed before its last integration)."""
    geoms = layout.fall_geoms
    torque_integral, energy, power_max = (np.float64(x) for x in effort)
    axis = data.geom_xmat[geoms][:, [2, 5, 8]]  # xmat row-major: its column 2
    half_length = model.geom_size[geoms, 1]
    under = episode.floor_under_capsules(np, layout.floor, floor.elevation(model, layout.floor),
                                         data.geom_xpos[geoms], axis, half_length)
    return episode.StepReading(
        time_s=np.float64(data.time), com_m=data.subtree_com[layout.root_body].copy(),
        lowest_fall_point_m=episode.lowest_fall_points(
            np, data.geom_xpos[geoms, 2], axis[:, 2], half_length, model.geom_size[geoms, 0],
            under),
        qpos=data.qpos, qvel=data.qvel,
        angular_speed_rad_s=np.linalg.norm(data.qvel[layout.root_dof + 3:layout.root_dof + 6]),
        tilt_deg=episode.tilt_deg(np, data.xmat[layout.upper_body, 8]),
        foot_heights_m=native_foot_heights(model, data, layout),
        torque_integral_nms=torque_integral, energy_j=energy, power_max_w=power_max)


def native_foot_heights(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout):
    """Height of each foot's lowest contact sphere above the floor under it (2,) [m]."""
    return episode.foot_heights(np, layout.floor, floor.elevation(model, layout.floor),
                                data.geom_xpos[layout.foot_geoms],
                                model.geom_size[layout.foot_geoms, 0])


def native_summary(tally: episode.Tally, sim: SimConfig) -> dict:
    """JSON-ready episode summary: distance_m (eq. 10), forward_m, time_alive_s, flags, the
    gait measures (steps, speed_m_s, walks) and the com positions."""
    m = tally.metrics
    start, end = np.asarray(m.com_start_m), np.asarray(m.com_end_m)
    summary = {"distance_m": float(np.linalg.norm(end[:2] - start[:2])),
               "forward_m": float(end[0] - start[0]),
               "time_alive_s": float(m.time_alive_s),
               "fell": bool(m.fell), "stalled": bool(m.stalled),
               "diverged": bool(m.diverged),
               "steps": int(m.steps),
               "time_upright_s": float(m.time_upright_s),
               "com_height_min_m": float(m.com_height_min_m),
               "com_start_m": start.tolist(), "com_end_m": end.tolist()}
    summary["speed_m_s"] = summary["forward_m"] / max(summary["time_alive_s"], 1e-9)
    summary["walks"] = bool(gait.walks(m, sim))
    return summary


def scale_masses(model: mujoco.MjModel, factor) -> None:
    """Scale each body's mass and inertia by `factor` (nbody,) in place, and derive again what
    MuJoCo's compiler derives from them: `mj_setConst` (subtree masses, inverse weights) and
    the mean inertia, trace(M(qpos0)) / nv, which `mj_setConst` leaves as compiled
    (`pinojax.engine.morphology.derived_constants` is the same rule in MJX)."""
    factor = np.asarray(factor, np.float64)
    model.body_mass[:] *= factor
    model.body_inertia[:] *= factor[:, None]
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_crb(model, data)
    mass_matrix = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass_matrix)
    model.stat.meaninertia = np.trace(mass_matrix) / model.nv


def native_episode(mj_model: mujoco.MjModel, layout: Layout, sim: SimConfig,
                   controller: Controller, params, joint_angles_rad, root_velocity_m_s, *,
                   kp: float, kd: float, torque_limit: float, steps: int | None = None,
                   until_stopped: bool = False, push=None, slope_rad: float = 0.0,
                   friction_scale: float = 1.0, mass_scale=None, floor_elevation=None):
    """`native_trajectory` plus the episode's tally: (record of (T, ...) arrays,
    `pinojax.engine.episode.Tally` whose `metrics` are the episode's).

    The record holds what `native_trajectory` records and, like `rollout.trajectory`, `alive`
    (T,) and the root body's centre of mass `com_m` (T, 3). The robot is simulated for all
    `steps` (default: the full episode) even after it stops, as a video wants; the metrics
    freeze when it stops. With `until_stopped` the episode ends when the robot stops, as
    `rollout.simulate` does (the metrics are the same, the record shorter). `push` (a
    `rollout.Push` of one robot, NumPy or JAX) changes the root's horizontal velocity at the
    first control step at or after its time, as in the rollout. `slope_rad` tilts gravity as
    a floor descending along +x by that angle would (`floor.slope_gravity`),
    `friction_scale` scales every geom's sliding friction, and `mass_scale` (nbody,) each
    body's mass and inertia (then `mj_setConst` derives the model's constants again, as
    `pinojax.engine.morphology.derived_constants` does in MJX), and `floor_elevation` (nrow * ncol,)
    sets the rough floor's elevation data (a model with `pinojax.engine.floor`'s heightfield), as the
    evolution's conditions do.
    """
    model = with_options(mj_model, sim)  # a copy: the caller's model is left as it was
    if slope_rad:
        model.opt.gravity[:] = slope_gravity(np, model.opt.gravity.copy(), slope_rad)
    if friction_scale != 1.0:
        model.geom_friction[:, 0] *= friction_scale
    if mass_scale is not None:
        scale_masses(model, mass_scale)
    if floor_elevation is not None:
        if layout.floor is None:
            raise ValueError("a rough floor's elevation was given for a model with a plane "
                             "floor; compile the robot with rough_floor_m > 0")
        grid = layout.floor
        model.hfield_data[grid.adr:grid.adr + grid.size] = np.asarray(floor_elevation)
    data = initial_state_native(model, layout, joint_angles_rad, root_velocity_m_s,
                                sim.initial_penetration_m)
    weight = model.body_subtreemass[layout.root_body] * -model.opt.gravity[2]
    steps = sim.control_steps if steps is None else steps
    state = controller.init(params)
    tally = episode.start(np, data.subtree_com[layout.root_body].copy(), np.float64)
    keys = ("time_s", "qpos", "joint_angles_rad", "foot_force_per_weight", "alive", "com_m")
    record = {k: [] for k in keys}
    push_time_s = np.inf if push is None else float(np.asarray(push.time_s))
    for _ in range(steps):
        if data.time >= push_time_s:  # as `rollout.Episode.step`: before the controller reads
            data.qvel[layout.root_dof:layout.root_dof + 2] += np.asarray(push.velocity_m_s)
            push_time_s = np.inf
        state, torque = _policy(
            controller, params, state, data.qpos[layout.joint_qpos],
            data.qvel[layout.joint_dof], data.sensordata[layout.foot_sensor_adr] / weight,
            data.xmat[layout.root_body].reshape(3, 3), np.float64(data.time),
            sim.control_dt_s, kp, kd, torque_limit)
        torque = np.asarray(torque)
        data.ctrl[:] = torque
        effort = np.zeros(3)  # torque integral, energy, peak power of this control step
        for _ in range(sim.control_every):
            mujoco.mj_step(model, data)
            power = float(np.sum(np.abs(torque * data.qvel[layout.joint_dof])))
            effort += (np.sum(np.abs(torque)) * sim.timestep_s, power * sim.timestep_s, 0.0)
            effort[2] = max(effort[2], power)
        tally = episode.account(np, tally, native_step_reading(model, data, layout, effort), sim)
        record["time_s"].append(data.time)
        record["qpos"].append(data.qpos.copy())
        record["joint_angles_rad"].append(data.qpos[layout.joint_qpos].copy())
        record["foot_force_per_weight"].append(data.sensordata[layout.foot_sensor_adr] / weight)
        record["alive"].append(bool(tally.alive))
        record["com_m"].append(data.subtree_com[layout.root_body].copy())
        if until_stopped and not tally.alive:
            break
    return {k: np.asarray(v) for k, v in record.items()}, tally
