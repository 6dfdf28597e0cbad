"""Experiment A's humanoid, controller and fitness: the model in MuJoCo and MJX, the C engine
against MJX, which joints eq. 1 moves, and each term of eq. 2."""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from pinojax import objectives, replay, rollout
from pinojax._mjx import mjx
from pinojax.config import SimConfig
from pinojax.control.pd import pd_torque
from pinojax.problems import pino_controller as pc
from pinojax.robots import PINO26, pino

SIM = SimConfig(episode_s=0.5, stall_time_s=1e3, solver_iterations=4, line_search_iterations=8,
                push_max_m_s=0.0)


@pytest.fixture(scope="module")
def problem():
    return pc.PinoControllerProblem(SIM, ("pino",))


def test_the_humanoid_has_26_hinges_on_a_free_root_in_mujoco_and_mjx(problem):
    m = problem.mj_model
    types = [mujoco.mjtJoint(t) for t in m.jnt_type]
    assert types.count(mujoco.mjtJoint.mjJNT_FREE) == 1 and types[0] == mujoco.mjtJoint.mjJNT_FREE
    assert types.count(mujoco.mjtJoint.mjJNT_HINGE) == 26 == len(pino.JOINT_NAMES) == m.nu
    assert (m.nq, m.nv) == (7 + 26, 6 + 26)
    assert (problem.model.nq, problem.model.nv) == (m.nq, m.nv)
    assert len(pino.WALKING_JOINTS) == 10 and not any("yaw" in n for n in pino.WALKING_JOINTS)
    # a small servo humanoid: about 70 cm and a few kg
    assert 0.65 < pino.height_m() < 0.75 and 3.0 < float(np.sum(m.body_mass)) < 6.0
    assert float(np.sum(m.body_mass)) == pytest.approx(pino.DEFAULT_SPEC.total_mass_kg)


def _standing_step(model, layout, kp, kd, limit, posture):
    def step(data, _):
        torque = pd_torque(posture, data.qpos[layout.joint_qpos], data.qvel[layout.joint_dof],
                           kp, kd, limit)
        data = mjx.step(model, data.replace(ctrl=torque))
        return data, data.qpos
    return step


def test_mjx_steps_the_humanoid_like_the_c_engine(problem):
    """0.5 s of the humanoid holding its posture under PD (1 ms steps), float64: qpos within
    1e-6. (At 2 ms steps the two differ by 4e-3 after 0.5 s.)"""
    sim = SIM
    layout, steps = problem.layout, 500
    kp, kd = (np.asarray(g, np.float64) for g in PINO26.spec.pd_gains())
    limit = PINO26.spec.torque_limits_nm()
    posture = problem.posture_rad
    mj_model = rollout.with_options(problem.mj_model, sim)
    data = replay.initial_state_native(mj_model, layout, posture, np.zeros(2),
                                       sim.initial_penetration_m)
    model = rollout.configure(problem.mj_model, sim)
    step = _standing_step(model, layout, jnp.asarray(kp), jnp.asarray(kd), jnp.asarray(limit),
                          jnp.asarray(posture))

    def episode(initial):  # one program: run op by op, MJX's forward pass takes minutes here
        start = rollout.initial_data(model, layout, initial, sim.initial_penetration_m)
        return start.qpos, jax.lax.scan(step, start, None, length=steps)[1]

    start_qpos, qpos = jax.jit(episode)(rollout.InitialState(jnp.asarray(posture), jnp.zeros(2)))
    np.testing.assert_allclose(np.asarray(start_qpos), data.qpos, atol=1e-12)
    native = []
    for _ in range(steps):
        q, v = data.qpos[layout.joint_qpos], data.qvel[layout.joint_dof]
        data.ctrl[:] = np.clip(kp * (posture - q) - kd * v, -limit, limit)
        mujoco.mj_step(mj_model, data)
        native.append(data.qpos.copy())
    error = np.abs(np.asarray(qpos) - np.array(native)).max()
    assert error < 1e-6, error
    assert np.abs(np.array(native)[-1] - native[0]).max() > 1e-5  # it did settle, not freeze


def test_eq1_moves_the_ten_walking_joints_and_holds_the_others(problem):
    """A hand-written gait that moves every walking joint, 0.5 s in the C engine with the JAX
    controller: each walking joint moves by more than 0.05 rad; the held joints stay within
    0.01 rad (their PD holds them against the moving legs and torso: 0.005 rad at most, the
    waist pitch, measured)."""
    gains = problem.pd_gains
    params = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), pc.hand_designed_params(
        step_hz=1.0, sway_rad=0.08, stride_rad=0.15, knee_rad=0.15))
    record, metrics = replay.native_episode(
        problem.mj_model, problem.layout, SIM, problem.controller, params, problem.posture_rad,
        np.zeros(2), kp=np.asarray(gains["kp"]), kd=np.asarray(gains["kd"]),
        torque_limit=np.asarray(gains["torque_limit"]))
    moved = np.abs(record["joint_angles_rad"] - problem.posture_rad).max(axis=0)
    held = np.setdiff1d(np.arange(len(pino.JOINT_NAMES)), problem.walking_index)
    assert np.all(moved[problem.walking_index] > 0.05), moved[problem.walking_index]
    assert np.all(moved[held] < 0.01), dict(zip(np.array(pino.JOINT_NAMES)[held], moved[held]))
    # the controller's targets of the held joints are exactly their initial angles
    obs = replay.Observation(
        joint_angles_rad=jnp.zeros(26), joint_velocities_rad_s=jnp.zeros(26),
        foot_force_per_weight=jnp.zeros(2), trunk_pitch_rad=jnp.zeros(()),
        trunk_roll_rad=jnp.zeros(()), time_s=jnp.asarray(0.37))
    _, targets = problem.controller.step(params, problem.controller.init(params), obs, 0.001)
    np.testing.assert_array_equal(np.asarray(targets)[held], problem.posture_rad[held])


def test_the_genome_round_trips_and_eq1_integrates_in_closed_form():
    params = pc.hand_designed_params(step_hz=1.25, stride_phase_rad=np.pi)
    back = pc.decode(jnp.asarray(pc.encode(params), jnp.float64))
    for field in dataclasses.fields(params):
        np.testing.assert_allclose(np.asarray(getattr(back, field.name)),
                                   np.asarray(getattr(params, field.name)), atol=1e-12)
    # theta(t) - theta(0) equals the numerical integral of the target velocity
    from pinojax.control import sinusoid
    t = np.linspace(0.0, 2.0, 20001)
    velocity = np.array([np.asarray(sinusoid.target_velocity(params, s)) for s in t[::100]])
    angle = np.asarray(sinusoid.target_angle(params, jnp.zeros(10), 2.0))
    dense = np.asarray(jax.vmap(lambda s: sinusoid.target_velocity(params, s))(jnp.asarray(t)))
    np.testing.assert_allclose(angle, np.trapezoid(dense, t, axis=0), atol=1e-6)
    assert velocity.shape == (201, 10)


def _metrics(**terms):
    zero = jnp.zeros(())
    base = dict(com_start_m=jnp.zeros(3), com_end_m=jnp.zeros(3), torque_integral_nms=zero,
                angular_velocity_integral_rad=zero, foot_lift_max_m=zero, power_max_w=zero,
                energy_j=zero, tilt_max_deg=zero, time_alive_s=zero, com_upright_m=jnp.zeros(3),
                time_upright_s=zero, com_height_min_m=zero, steps=jnp.array(0),
                fell=jnp.array(False), stalled=jnp.array(False), diverged=jnp.array(False))
    base.update({k: jnp.asarray(v) for k, v in terms.items()})
    return rollout.EpisodeMetrics(**base)


@pytest.mark.parametrize("term, value, change", [
    ("foot_lift_max_m", 0.02, -20.0),   # -1000 x 0.02 m
    ("power_max_w", 2.0, -10.0),        # -5 x 2 W
    ("energy_j", 30.0, -3.0),           # -0.1 x 30 J
    ("tilt_max_deg", 10.0, -8.0),       # -0.8 x 10 deg
    ("time_alive_s", 10.0, 50.0),       # +5 x 10 s
])
def test_each_term_of_eq2(term, value, change):
    sim = SimConfig(episode_s=10.0)
    assert float(objectives.pino(_metrics(), sim)) == pytest.approx(800.0)
    assert float(objectives.pino(_metrics(**{term: value}), sim)) == pytest.approx(800 + change)
