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

from pinojax import gait
from pinojax.config import SimConfig
from pinojax.control.base import Controller, Observation
from pinojax.control.pd import pd_torque
from pinojax.robots import Layout
from pinojax.rollout import EpisodeMetrics, trunk_pitch_roll, with_options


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


_count_steps = jax.jit(gait.count_steps, static_argnames="sim")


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
    joint_angles_rad, foot_force_per_weight, alive, com_m (see `native_episode`).
    """
    record, _ = native_episode(mj_model, layout, sim, controller, params, joint_angles_rad,
                               root_velocity_m_s, kp=kp, kd=kd, torque_limit=torque_limit,
                               steps=steps)
    return record


# --------------------------------------------------------------------------------------------
# Episode metrics in NumPy, mirroring `rollout.control_step` (helpers for the C-engine replays)
# --------------------------------------------------------------------------------------------


def native_health(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout,
                  sim: SimConfig) -> tuple[bool, bool]:
    """(fell, diverged) of the state in `data`, by the rules of `rollout._health`.

    Fell: the lowest point of any fall capsule (centre height minus |axis_z| x half-length
    minus radius) is below `sim.fall_clearance_m`. Diverged: a non-finite qpos/qvel or a speed
    above `sim.max_speed`. Like the rollout, it reads the kinematics that `mj_step` left in
    `data` (computed before its last integration).
    """
    geoms = layout.fall_geoms
    axis_z = np.abs(data.geom_xmat[geoms, 8])  # xmat is row-major (9,): element [2, 2]
    lowest = (data.geom_xpos[geoms, 2] - axis_z * model.geom_size[geoms, 1]
              - model.geom_size[geoms, 0])
    fell = bool(np.any(lowest < sim.fall_clearance_m))
    finite = bool(np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)))
    diverged = (not finite) or bool(np.any(np.abs(data.qvel) > sim.max_speed))
    return fell, diverged


def native_metrics_start(data: mujoco.MjData, layout: Layout) -> dict:
    """Metrics at the initial state (after `mj_forward`): as `rollout._start`."""
    com = data.subtree_com[layout.root_body].copy()
    return {"com_start_m": com, "com_end_m": com.copy(), "time_alive_s": 0.0, "fell": False,
            "stalled": False, "diverged": False, "alive": True,
            "stall_anchor_m": com[:2].copy(), "stall_anchor_s": 0.0,
            "com_upright_m": com.copy(), "time_upright_s": 0.0, "upright": True,
            "com_height_min_m": float(com[2]), "step_counter": gait.start_counter(),
            **dict.fromkeys(_EFFORT + _EXTREMES, 0.0)}


#: Accumulated effort of an episode (as `rollout.EpisodeMetrics`): sums of the physics steps.
_EFFORT = ("torque_integral_nms", "energy_j", "angular_velocity_integral_rad")
#: ... and its extremes.
_EXTREMES = ("power_max_w", "foot_lift_max_m", "tilt_max_deg")


def native_foot_heights(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout):
    """Height of each foot's lowest contact sphere above the floor (2,) [m]."""
    bottom = data.geom_xpos[layout.foot_geoms, 2] - model.geom_size[layout.foot_geoms, 0]
    return bottom.min(axis=1)


def native_metrics_update(metrics: dict, model: mujoco.MjModel, data: mujoco.MjData,
                          layout: Layout, sim: SimConfig,
                          effort: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> dict:
    """The metrics after one control step (a new dict): the rules of `rollout.control_step`.

    The stall clock restarts whenever the centre of mass has moved more than
    `sim.stall_distance_m` from its anchor; a robot stalls when it has not for
    `sim.stall_time_s`. Metrics count only while alive and not diverged; a fall wins over a
    stall in the same step. `effort` is the control step's (integral of sum |tau| [N*m*s],
    mechanical energy [J], peak power [W]) over its physics steps.
    """
    fell, diverged = native_health(model, data, layout, sim)
    com = data.subtree_com[layout.root_body].copy()
    time_s = float(data.time)
    moved = np.linalg.norm(com[:2] - metrics["stall_anchor_m"]) > sim.stall_distance_m
    anchor = com[:2].copy() if moved else metrics["stall_anchor_m"]
    anchor_s = time_s if moved else metrics["stall_anchor_s"]
    stalled = time_s - anchor_s >= sim.stall_time_s
    alive = metrics["alive"]
    count = alive and not diverged
    tilt = float(np.degrees(np.arccos(np.clip(data.xmat[layout.upper_body, 8], -1.0, 1.0))))
    upright = metrics["upright"] and bool(gait.is_upright(
        tilt, com[2], metrics["com_start_m"][2], sim))
    counter = metrics["step_counter"]
    feet = native_foot_heights(model, data, layout)
    if count:
        counter = _count_steps(counter, feet, sim)
    angular_speed = float(np.linalg.norm(data.qvel[layout.root_dof + 3:layout.root_dof + 6]))
    torque_integral, energy, power_max = effort
    if count:
        sums = {"torque_integral_nms": metrics["torque_integral_nms"] + torque_integral,
                "energy_j": metrics["energy_j"] + energy,
                "angular_velocity_integral_rad": metrics["angular_velocity_integral_rad"]
                + angular_speed * sim.control_dt_s,
                "power_max_w": max(metrics["power_max_w"], power_max),
                "foot_lift_max_m": max(metrics["foot_lift_max_m"], float(feet.max())),
                "tilt_max_deg": max(metrics["tilt_max_deg"], tilt)}
    else:
        sums = {k: metrics[k] for k in _EFFORT + _EXTREMES}
    return {**sums,
        "com_start_m": metrics["com_start_m"],
        "com_end_m": com if count else metrics["com_end_m"],
        "time_alive_s": time_s if count else metrics["time_alive_s"],
        "fell": metrics["fell"] or (count and fell),
        "stalled": metrics["stalled"] or (count and not fell and stalled),
        "diverged": metrics["diverged"] or (alive and diverged),
        "alive": alive and not fell and not stalled and not diverged,
        "stall_anchor_m": anchor, "stall_anchor_s": anchor_s,
        "upright": upright,
        "com_upright_m": com if count and upright else metrics["com_upright_m"],
        "time_upright_s": time_s if count and upright else metrics["time_upright_s"],
        "com_height_min_m": min(metrics["com_height_min_m"], float(com[2])) if count
        else metrics["com_height_min_m"],
        "step_counter": counter,
    }


def native_summary(metrics: dict, sim: SimConfig) -> dict:
    """JSON-ready episode summary: distance_m (eq. 10), forward_m, time_alive_s, flags, the
    gait measures (steps, speed_m_s, walks) and the com positions."""
    start, end = np.asarray(metrics["com_start_m"]), np.asarray(metrics["com_end_m"])
    summary = {"distance_m": float(np.linalg.norm(end[:2] - start[:2])),
               "forward_m": float(end[0] - start[0]),
               "time_alive_s": float(metrics["time_alive_s"]),
               "fell": bool(metrics["fell"]), "stalled": bool(metrics["stalled"]),
               "diverged": bool(metrics["diverged"]),
               "steps": int(metrics["step_counter"].steps),
               "time_upright_s": float(metrics["time_upright_s"]),
               "com_height_min_m": float(metrics["com_height_min_m"]),
               "com_start_m": start.tolist(), "com_end_m": end.tolist()}
    summary["speed_m_s"] = summary["forward_m"] / max(summary["time_alive_s"], 1e-9)
    summary["walks"] = bool(gait.walks(native_episode_metrics(metrics), sim))
    return summary


def native_episode_metrics(metrics: dict):
    """`rollout.EpisodeMetrics` of the native metrics dict (what `gait.walks` and every
    objective read)."""
    effort = {k: np.asarray(metrics[k]) for k in _EFFORT + _EXTREMES}
    return EpisodeMetrics(
        com_start_m=np.asarray(metrics["com_start_m"]), com_end_m=np.asarray(metrics["com_end_m"]),
        **effort,
        time_alive_s=np.asarray(metrics["time_alive_s"]),
        com_upright_m=np.asarray(metrics["com_upright_m"]),
        time_upright_s=np.asarray(metrics["time_upright_s"]),
        com_height_min_m=np.asarray(metrics["com_height_min_m"]),
        steps=np.asarray(metrics["step_counter"].steps),
        fell=np.asarray(metrics["fell"]), stalled=np.asarray(metrics["stalled"]),
        diverged=np.asarray(metrics["diverged"]))


def native_episode(mj_model: mujoco.MjModel, layout: Layout, sim: SimConfig,
                   controller: Controller, params, joint_angles_rad, root_velocity_m_s, *,
                   kp: float, kd: float, torque_limit: float, steps: int | None = None,
                   until_stopped: bool = False):
    """`native_trajectory` plus the episode metrics: (record of (T, ...) arrays, metrics dict).

    The record holds what `native_trajectory` records and, like `rollout.trajectory`, `alive`
    (T,) and the root body's centre of mass `com_m` (T, 3). The robot is simulated for all
    `steps` (default: the full episode) even after it stops, as a video wants; the metrics
    freeze when it stops. With `until_stopped` the episode ends when the robot stops, as
    `rollout.simulate` does (the metrics are the same, the record shorter).
    """
    model = with_options(mj_model, sim)
    data = initial_state_native(model, layout, joint_angles_rad, root_velocity_m_s,
                                sim.initial_penetration_m)
    weight = model.body_subtreemass[layout.root_body] * -model.opt.gravity[2]
    steps = sim.control_steps if steps is None else steps
    state = controller.init(params)
    metrics = native_metrics_start(data, layout)
    keys = ("time_s", "qpos", "joint_angles_rad", "foot_force_per_weight", "alive", "com_m")
    record = {k: [] for k in keys}
    for _ in range(steps):
        pitch, roll = trunk_pitch_roll(data.xmat[layout.root_body].reshape(3, 3))
        obs = Observation(
            joint_angles_rad=jnp.asarray(data.qpos[layout.joint_qpos]),
            joint_velocities_rad_s=jnp.asarray(data.qvel[layout.joint_dof]),
            foot_force_per_weight=jnp.asarray(data.sensordata[layout.foot_sensor_adr] / weight),
            trunk_pitch_rad=jnp.asarray(pitch), trunk_roll_rad=jnp.asarray(roll),
            time_s=jnp.asarray(data.time))
        state, torque = _policy(controller, params, state, obs, sim.control_dt_s, kp, kd,
                                torque_limit)
        torque = np.asarray(torque)
        data.ctrl[:] = torque
        effort = np.zeros(3)  # torque integral, energy, peak power of this control step
        for _ in range(sim.control_every):
            mujoco.mj_step(model, data)
            power = float(np.sum(np.abs(torque * data.qvel[layout.joint_dof])))
            effort += (np.sum(np.abs(torque)) * sim.timestep_s, power * sim.timestep_s, 0.0)
            effort[2] = max(effort[2], power)
        metrics = native_metrics_update(metrics, model, data, layout, sim, tuple(effort))
        record["time_s"].append(data.time)
        record["qpos"].append(data.qpos.copy())
        record["joint_angles_rad"].append(data.qpos[layout.joint_qpos].copy())
        record["foot_force_per_weight"].append(data.sensordata[layout.foot_sensor_adr] / weight)
        record["alive"].append(metrics["alive"])
        record["com_m"].append(data.subtree_com[layout.root_body].copy())
        if until_stopped and not metrics["alive"]:
            break
    return {k: np.asarray(v) for k, v in record.items()}, metrics
