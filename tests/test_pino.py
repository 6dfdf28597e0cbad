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


@pytest.fixture(scope="module")
def flight(problem):
    """jit(qpos, qvel, gravity, damping, kp, kd, limit) -> (the rollout's own start qpos,
    EpisodeMetrics, qpos (STEPS, nq)): `STEPS` control steps of 1 ms of the humanoid from the
    given state with the rollout's own step and accumulators, the model's gravity (3,)
    [m/s^2] and joint damping (nv,) replaced, the controller's targets its initial posture
    (eq. 1 with zero amplitudes). One program for every test here: compiling it takes most
    of this file's time."""
    layout, sim, controller = problem.layout, problem.sim, problem.controller
    params = pc.decode(jnp.asarray(pc.encode(pc.hand_designed_params()), jnp.float64))
    params = dataclasses.replace(params, sin_gain_rad_s=jnp.zeros(10),
                                 cos_gain_rad_s=jnp.zeros(10))
    initial = rollout.InitialState(jnp.asarray(problem.posture_rad), jnp.zeros(2))

    @jax.jit
    def run(qpos, qvel, gravity, damping, kp, kd, limit):
        model = problem.model.replace(opt=problem.model.opt.replace(gravity=gravity),
                                      dof_damping=damping)
        carry = rollout._start(model, layout, sim, controller, params, initial)
        start = carry.data.qpos
        carry = dataclasses.replace(carry, data=mjx.forward(model, carry.data.replace(
            qpos=qpos, qvel=qvel)))

        def step(carry, _):
            carry = rollout.control_step(model, layout, sim, controller, params, kp, kd, limit,
                                         carry)
            return carry, carry.data.qpos

        carry, trajectory = jax.lax.scan(step, carry, None, length=STEPS)
        return start, carry.metrics, trajectory

    return run


STEPS = 500



def test_mjx_steps_the_humanoid_like_the_c_engine(problem, flight):
    """0.5 s of the humanoid holding its posture under PD (1 ms steps), float64: qpos within
    1e-6. (At 2 ms steps the two differ by 4e-3 after 0.5 s.)"""
    sim, layout, mj_model = SIM, problem.layout, problem.mj_model
    kp, kd = (np.asarray(g, np.float64) for g in PINO26.spec.pd_gains())
    limit = PINO26.spec.torque_limits_nm()
    posture = problem.posture_rad
    native_model = rollout.with_options(mj_model, sim)
    data = replay.initial_state_native(native_model, layout, posture, np.zeros(2),
                                       sim.initial_penetration_m)
    start_qpos, _, qpos = flight(
        jnp.asarray(data.qpos), jnp.asarray(data.qvel), jnp.asarray(mj_model.opt.gravity),
        jnp.asarray(mj_model.dof_damping), jnp.asarray(kp), jnp.asarray(kd), jnp.asarray(limit))
    np.testing.assert_allclose(np.asarray(start_qpos), data.qpos, atol=1e-12)
    native = []
    for _ in range(STEPS):
        q, v = data.qpos[layout.joint_qpos], data.qvel[layout.joint_dof]
        data.ctrl[:] = np.clip(kp * (posture - q) - kd * v, -limit, limit)
        mujoco.mj_step(native_model, data)
        native.append(data.qpos.copy())
    error = np.abs(np.asarray(qpos) - np.array(native)).max()
    assert error < 1e-6, error
    assert np.abs(np.array(native)[-1] - native[0]).max() > 1e-5  # it did settle, not freeze


def test_eq1_moves_the_ten_walking_joints_and_holds_the_others(problem):
    """A hand-written gait that moves every walking joint, 0.5 s in the C engine with the JAX
    controller: each walking joint moves by more than 0.05 rad; the held joints stay within
    1e-3 rad (their PD holds them against the moving legs and torso: 0.6 mrad at most, a hip
    yaw, measured)."""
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
    assert np.all(moved[held] < 1e-3), dict(zip(np.array(pino.JOINT_NAMES)[held], moved[held]))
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


def _posed(problem, lift_m, quat=(1.0, 0.0, 0.0, 0.0)):
    """qpos of the initial posture, oriented by `quat`, its lowest foot sphere `lift_m` [m]
    above the floor."""
    qpos = problem.mj_model.qpos0.copy()
    qpos[problem.layout.joint_qpos] = problem.posture_rad
    root = problem.layout.root_qpos
    qpos[root + 3:root + 7] = quat
    qpos[root + 2] += lift_m - _lowest_foot_m(problem, qpos).min()
    return qpos


def _lowest_foot_m(problem, qpos):
    data = mujoco.MjData(problem.mj_model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(problem.mj_model, data)
    spheres = problem.layout.foot_geoms.ravel()
    return data.geom_xpos[spheres, 2] - problem.mj_model.geom_size[spheres, 0]


def test_eq2_terms_on_trajectories_known_by_hand(problem, flight):
    """The rollout's eq. 2 accumulators on four constructed flights of the humanoid (0.5 s of
    1 ms steps):
    - hovering 3 cm up without gravity, holding its posture: nothing moves, so the foot lift
      is the soles' height, the time walked the whole 0.5 s, power and energy 0;
    - the same pitched forward by 20 deg: the head's tilt from vertical is 20 deg;
    - a wrist yaw (the forearm turning about its own axis) at 1 rad/s against a saturated
      1e-5 N*m damper, the other torques 0: the power is 1e-5 W, the energy 1e-5 W * 0.5 s,
      both within 0.2 % (the damper slows the joint by 0.25 % over the flight: its inertia is
      about the 0.002 kg*m^2 armature);
    - upside down, in free fall from 2 cm above the fall clearance: the head passes it at
      the first step k with g dt^2 k(k+1)/2 > 2 cm (MuJoCo's semi-implicit Euler), and the
      time walked is (k + 1) dt: the positions a step leaves in `data` (geom_xpos) are those
      its state started from, so a fall is seen one step late; the tilt is 180 deg."""
    mj_model, nv = problem.mj_model, problem.mj_model.nv
    gains = problem.pd_gains
    kp, kd, limit = gains["kp"], gains["kd"], gains["torque_limit"]
    weightless, no_damping = jnp.zeros(3), jnp.zeros(nv)
    damping = jnp.asarray(mj_model.dof_damping)
    zero_qvel = jnp.zeros(nv)
    dt, steps = problem.sim.control_dt_s, STEPS

    hover = _posed(problem, 0.03)
    soles = _lowest_foot_m(problem, hover)
    np.testing.assert_allclose(soles, 0.03, atol=1e-9)  # both feet flat, 3 cm up
    m = flight(jnp.asarray(hover), zero_qvel, weightless, damping, kp, kd, limit)[1]
    assert float(m.foot_lift_max_m) == pytest.approx(0.03, abs=1e-9)
    assert float(m.time_alive_s) == pytest.approx(steps * dt, abs=1e-12)
    assert float(m.power_max_w) == 0.0 and float(m.energy_j) == 0.0
    assert float(m.tilt_max_deg) == pytest.approx(0.0, abs=1e-6)

    angle = np.radians(20.0)
    pitched = _posed(problem, 0.1, (np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0))
    m = flight(jnp.asarray(pitched), zero_qvel, weightless, damping, kp, kd, limit)[1]
    assert float(m.tilt_max_deg) == pytest.approx(20.0, abs=1e-6)

    joint = pino.JOINT_NAMES.index("r_wrist_yaw")
    spin = zero_qvel.at[problem.layout.joint_dof[joint]].set(1.0)
    only = jnp.zeros(26).at[joint].set(1.0)
    m = flight(jnp.asarray(_posed(problem, 0.1)), spin, weightless, no_damping,
               jnp.zeros(26), 100.0 * only, 1e-5 * only)[1]
    assert float(m.power_max_w) == pytest.approx(1e-5, rel=2e-3)
    assert float(m.energy_j) == pytest.approx(1e-5 * 1.0 * steps * dt, rel=2e-3)

    upside_down = _posed(problem, 0.5, (0.0, 1.0, 0.0, 0.0))
    data = mujoco.MjData(mj_model)
    data.qpos[:] = upside_down
    mujoco.mj_kinematics(mj_model, data)
    head = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, "head")
    gap = 0.02
    upside_down[problem.layout.root_qpos + 2] += (
        problem.sim.fall_clearance_m + gap - (data.geom_xpos[head, 2] - mj_model.geom_size[head, 0]))
    g = -float(mj_model.opt.gravity[2])
    k = next(k for k in range(1, steps) if g * dt**2 * k * (k + 1) / 2 > gap)
    m = flight(jnp.asarray(upside_down), zero_qvel, jnp.asarray(mj_model.opt.gravity),
               damping, 0.0 * kp, 0.0 * kd, limit)[1]
    assert bool(m.fell) and float(m.time_alive_s) == pytest.approx((k + 1) * dt, abs=1e-9)
    assert float(m.tilt_max_deg) == pytest.approx(180.0, abs=1e-4)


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
