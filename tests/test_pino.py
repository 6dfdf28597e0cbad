"""Experiment A's humanoid, controller and fitness: the model in MuJoCo and MJX, the C engine
against MJX, which joints eq. 1 moves, and each term of eq. 2."""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from pinojax.engine import replay, rollout
from pinojax.problems import objectives
from pinojax.engine._mjx import mjx
from pinojax.problems import pino_controller as pc
from pinojax.robots import PINO26, pino
from pinojax.engine.sim_config import SimConfig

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
    params = pc.decode_paper(jnp.asarray(pc.encode_paper(pc.hand_designed_params()),
                                         jnp.float64))
    params = dataclasses.replace(params, sin_gain_rad_s=jnp.zeros(10),
                                 cos_gain_rad_s=jnp.zeros(10))
    initial = rollout.InitialState(jnp.asarray(problem.posture_rad), jnp.zeros(2))

    @jax.jit
    def run(qpos, qvel, gravity, damping, kp, kd, limit):
        model = problem.model.replace(opt=problem.model.opt.replace(gravity=gravity),
                                      dof_damping=damping)
        spec = rollout.Episode(layout, sim, controller, kp, kd, limit)
        carry = spec.start(model, params, initial)
        start = carry.data.qpos
        carry = dataclasses.replace(carry, data=mjx.forward(model, carry.data.replace(
            qpos=qpos, qvel=qvel)))

        def step(carry, _):
            carry = spec.step(model, params, carry)
            return carry, carry.data.qpos

        carry, trajectory = jax.lax.scan(step, carry, None, length=STEPS)
        return start, carry.metrics, trajectory

    return run


STEPS = 500


@pytest.mark.slow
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
    start_qpos, metrics, qpos = flight(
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

    # The C engine's replay accumulates eq. 2's terms by the rollout's rules
    params = pc.decode_paper(jnp.zeros(pc.PAPER_LAYOUT.size, jnp.float64) + 0.5)
    _, replayed = replay.native_episode(mj_model, layout, sim, problem.controller, params,
                                        posture, np.zeros(2), kp=kp, kd=kd,
                                        torque_limit=limit, steps=STEPS)
    for name in ("torque_integral_nms", "energy_j", "power_max_w", "tilt_max_deg",
                 "foot_lift_max_m", "angular_velocity_integral_rad"):
        mjx_value = float(getattr(metrics, name))
        assert float(getattr(replayed.metrics, name)) == pytest.approx(mjx_value, rel=1e-5,
                                                                     abs=1e-9), name
    assert float(metrics.energy_j) > 1e-4 and float(metrics.torque_integral_nms) > 0.1


def test_eq1_moves_the_ten_walking_joints_and_holds_the_others():
    """A hand-written gait that moves every walking joint, 0.5 s in the C engine with the JAX
    controller of the paper's gait (applied at once): each walking joint moves by more than
    0.05 rad; the held joints stay within 1e-3 rad (their PD holds them against the moving
    legs and torso)."""
    problem = pc.problem_for(SIM, ("pino",), "paper")
    gains = problem.pd_gains
    params = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), pc.hand_designed_params(
        step_hz=1.0, sway_rad=0.08, stride_rad=0.15, lift_rad=0.15))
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
    from pinojax.control import sinusoid

    params = pc.hand_designed_params(step_hz=1.25, lift_rad=0.1, stride_phase_rad=np.pi)
    back = pc.decode_paper(jnp.asarray(pc.encode_paper(params), jnp.float64))
    times = jnp.linspace(0.0, 2.0, 41)
    angles = jax.vmap(lambda t: sinusoid.oscillation(params, t))(times)
    np.testing.assert_allclose(jax.vmap(lambda t: sinusoid.oscillation(back, t))(times), angles,
                               atol=1e-12)
    assert float(back.frequency_rad_s) == pytest.approx(2 * np.pi * 1.25)
    # theta(t) - theta(0) equals the numerical integral of the target velocity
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


@pytest.mark.slow  # compiles the humanoid's episode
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


# -- the symmetric gait, the target law and pino_walk --------------------------------------------


def _index(name):
    return pino.WALKING_JOINTS.index(name)


def test_the_symmetric_gait_mirrors_the_left_leg_half_a_period_later_with_flat_soles():
    """Five random symmetric genomes (float64), at 50 times: every joint's eq. 1 oscillation
    (angle and velocity) is its weighted sum of the sway, swing and lift; the right hip pitch
    and knee move as the left ones half a period later, both hip rolls together; the ankles
    cancel hip pitch + knee and the hip roll, so the soles stay parallel to the pelvis; and
    the genes round-trip."""
    from pinojax.control import sinusoid

    with jax.enable_x64(True):
        genomes = jax.random.uniform(jax.random.key(3), (5, pc.SYMMETRIC_LAYOUT.size),
                                     jnp.float64)
        for genes in genomes:
            coordinates, joints = pc.symmetric_coordinates(genes), pc.decode_symmetric(genes)
            period = 2 * np.pi / float(coordinates.frequency_rad_s)
            t = jnp.linspace(0.0, 2.0, 50)
            swing = jax.vmap(lambda s: sinusoid.oscillation(coordinates, s))(t)     # (50, 3)
            angle = jax.vmap(lambda s: sinusoid.oscillation(joints, s))(t)          # (50, 10)
            later = jax.vmap(lambda s: sinusoid.oscillation(joints, s))(t + period / 2)
            np.testing.assert_allclose(angle, swing @ pc.COORDINATE_WEIGHTS.T, atol=1e-12)
            velocity = jax.vmap(lambda s: sinusoid.target_velocity(joints, s))(t)
            np.testing.assert_allclose(
                velocity, jax.vmap(lambda s: sinusoid.target_velocity(coordinates, s))(t)
                @ pc.COORDINATE_WEIGHTS.T, atol=1e-10)
            for joint in ("hip_pitch", "knee"):
                np.testing.assert_allclose(angle[:, _index(f"r_{joint}")],
                                           later[:, _index(f"l_{joint}")], atol=1e-12)
            for side in "lr":
                np.testing.assert_allclose(angle[:, _index(f"{side}_hip_roll")],
                                           angle[:, _index("l_hip_roll")], atol=1e-12)
                np.testing.assert_allclose(
                    angle[:, _index(f"{side}_ankle_pitch")],
                    -(angle[:, _index(f"{side}_hip_pitch")] + angle[:, _index(f"{side}_knee")]),
                    atol=1e-12)
                np.testing.assert_allclose(angle[:, _index(f"{side}_ankle_roll")],
                                           -angle[:, _index(f"{side}_hip_roll")], atol=1e-12)
            assert np.ptp(np.asarray(angle)) > 0.01  # they do move
            np.testing.assert_allclose(pc.encode_symmetric(coordinates), genes, atol=1e-12)


def test_the_target_is_faded_in_from_the_posture_and_centred_on_it():
    """The symmetric gait's controller: the target at t = 0 is the posture exactly, at half
    the fade-in the posture plus half the oscillation, after it the whole oscillation (each
    clipped to the joint's range); the paper's gait integrates eq. 1 from the posture at once."""
    from pinojax.control import sinusoid

    genes = jnp.full(pc.SYMMETRIC_LAYOUT.size, 0.8)
    params = pc.decode_symmetric(genes)
    posture = PINO26.spec.initial_posture_rad()
    walking = np.array([pino.JOINT_NAMES.index(n) for n in pino.WALKING_JOINTS])
    low, high = (np.array([pino.JOINT_RANGE_RAD[j][k] for j in walking]) for k in (0, 1))

    def target(controller, t):
        obs = replay.Observation(
            joint_angles_rad=jnp.zeros(26), joint_velocities_rad_s=jnp.zeros(26),
            foot_force_per_weight=jnp.zeros(2), trunk_pitch_rad=jnp.zeros(()),
            trunk_roll_rad=jnp.zeros(()), time_s=jnp.asarray(t))
        return np.asarray(controller.step(params, controller.init(params), obs, 1e-3)[1])

    fade = pc.FADE_IN_S
    symmetric = pc.PinoControllerProblem(SIM, ("pino_walk",), "symmetric").controller
    np.testing.assert_allclose(target(symmetric, 0.0), posture, atol=1e-6)
    for t, share in ((fade / 2, 0.5), (fade + 0.7, 1.0)):
        expected = np.clip(posture[walking] + share * np.asarray(
            sinusoid.oscillation(params, t)), low, high)
        np.testing.assert_allclose(target(symmetric, t)[walking], expected, atol=1e-5)
    paper = sinusoid.make(posture, walking)
    t = 0.3
    np.testing.assert_allclose(
        target(paper, t)[walking],
        posture[walking] + np.asarray(sinusoid.oscillation(params, t) - sinusoid.oscillation(
            params, 0.0)), atol=1e-5)


TEN_S = pc.SIM


@pytest.mark.parametrize("changes, walked", [
    (dict(time_upright_s=10.0), 0.0),                                   # stands still
    (dict(time_upright_s=10.0, com_upright_m=[-0.5, 0, 0], steps=20), 0.0),  # walks back
    (dict(time_upright_s=10.0, com_upright_m=[2.0, 0, 0]), 0.0),        # slides, no step
    (dict(time_upright_s=10.0, com_upright_m=[3.0, 0, 0], steps=40), 10.0),  # past the pace
    (dict(time_upright_s=10.0, com_upright_m=[0.75, 0, 0], steps=40), 5.0),  # half the pace
    (dict(time_upright_s=10.0, com_upright_m=[3.0, 0, 0], steps=3), 3.0),    # three steps
    (dict(time_upright_s=4.0, com_upright_m=[3.0, 0, 0], steps=40), 4.0),    # falls at 4 s
])
def test_time_walked_credits_walking_not_standing(changes, walked):
    """Eq. 2's time as `pino_walk` reads it, on constructed episodes of 10 s (pace 0.15 m/s,
    a second per step at most)."""
    assert TEN_S.walk_pace_m_s == 0.15 and TEN_S.walk_step_credit_s == 1.0
    m = _metrics(time_alive_s=10.0, **changes)
    assert float(objectives.time_walked_s(m, TEN_S)) == pytest.approx(walked, abs=1e-6)


def test_each_term_of_pino_walk():
    """800 - 1000 x lift - 5 x (peak power x timestep) - 0.1 x energy - 0.8 x tilt + 5 x time
    walked, on a constructed walk of 10 s; under eq. 2 as first read (`pino`) the same robot
    pays 5 x 20 W for its peak power, and one that stands still earns the time alive."""
    walk = _metrics(foot_lift_max_m=0.01, power_max_w=20.0, energy_j=30.0, tilt_max_deg=5.0,
                    time_alive_s=10.0, time_upright_s=10.0, com_upright_m=[1.5, 0, 0], steps=40)
    assert float(objectives.pino_walk(walk, TEN_S)) == pytest.approx(
        800 - 10 - 5 * 20 * 0.001 - 3 - 4 + 50, abs=1e-4)
    assert float(objectives.pino(walk, TEN_S)) == pytest.approx(800 - 10 - 100 - 3 - 4 + 50)
    stand = _metrics(time_alive_s=10.0, time_upright_s=10.0)
    assert float(objectives.pino(stand, TEN_S)) == pytest.approx(850.0)
    assert float(objectives.pino_walk(stand, TEN_S)) == pytest.approx(800.0)


def test_the_slow_genome_limits_the_frequency_and_nothing_else():
    """pino_controller_slow's genome is the symmetric one with w/2 pi in 1.75-2.5 Hz: the same
    gene decodes to the same gait below 2.5 Hz, and the 3-Hz hand march does not fit it (its
    encoding clips to 2.5 Hz; the comparison simulates it with the full genome instead)."""
    full, slow = pc.SYMMETRIC_LAYOUT, pc.SLOW_LAYOUT
    assert [s.name for s in full.segments] == [s.name for s in slow.segments]
    assert [(s.low, s.high) for s in slow.segments if s.name != "frequency_hz"] == [
        (s.low, s.high) for s in full.segments if s.name != "frequency_hz"]
    gait = pc.hand_designed_gait(step_hz=2.0)
    for layout in (full, slow):
        genes = pc.encode_symmetric(gait, layout)
        assert float(pc.symmetric_coordinates(jnp.asarray(genes), layout).frequency_rad_s) == (
            pytest.approx(2 * np.pi * 2.0, rel=1e-5))
    march = pc.encode_symmetric(pc.hand_designed_gait(), slow)
    assert float(pc.symmetric_coordinates(jnp.asarray(march), slow).frequency_rad_s) == (
        pytest.approx(2 * np.pi * 2.5, rel=1e-5))


def test_pino_steady_is_pino_walk_less_two_points_per_radian_turned():
    """pino_steady takes eq. 13's integral of the upper body's turning as one more penalty:
    a walker that turns 5 rad pays 10 points, one that stands still and turns 0.2 rad 0.4, so
    the walker still wins."""
    walk = _metrics(foot_lift_max_m=0.01, power_max_w=20.0, energy_j=30.0, tilt_max_deg=5.0,
                    time_alive_s=10.0, time_upright_s=10.0, com_upright_m=[1.5, 0, 0], steps=40,
                    angular_velocity_integral_rad=5.0)
    stand = _metrics(time_alive_s=2.5, time_upright_s=2.5, angular_velocity_integral_rad=0.2)
    assert float(objectives.pino_steady(walk, TEN_S)) == pytest.approx(
        float(objectives.pino_walk(walk, TEN_S)) - 10.0, abs=1e-4)
    assert float(objectives.pino_steady(stand, TEN_S)) == pytest.approx(800.0 - 0.4, abs=1e-4)
    assert objectives.pino_steady(walk, TEN_S) > objectives.pino_steady(stand, TEN_S)


def test_the_walking_measure_on_constructed_trajectories():
    """10 s of foot heights at a 10-ms control step: the feet lift 8 mm in turn, twice a
    second each, while the centre of mass moves forward at 0.06 m/s: 40 alternating steps and
    a walk under experiment A's rule (0.05 m/s); lifts of 4 mm (below the 5-mm clearance)
    count no step; at 0.03 m/s it steps but is too slow to be a walk."""
    from pinojax.engine import gait

    sim = dataclasses.replace(TEN_S, timestep_s=0.01)
    t = np.arange(1, 1001) * 0.01
    phase = np.sin(2 * np.pi * 2.0 * t)

    def episode(lift_m, speed_m_s):
        heights = np.stack([np.maximum(phase, 0), np.maximum(-phase, 0)], -1) * lift_m
        counter, count = gait.start_counter(), jax.jit(gait.count_steps, static_argnames="sim")
        for h in heights:
            counter = count(counter, jnp.asarray(h), sim=sim)
        forward = speed_m_s * 10.0
        m = _metrics(time_alive_s=10.0, time_upright_s=10.0, com_end_m=[forward, 0, 0],
                     com_upright_m=[forward, 0, 0], steps=counter.steps)
        return int(counter.steps), bool(gait.walks(m, sim))

    assert episode(0.008, 0.06) == (40, True)
    assert episode(0.004, 0.06) == (0, False)
    assert episode(0.008, 0.03) == (40, False)


def test_experiment_a_owns_its_ten_second_episode_on_both_command_lines(tmp_path):
    """`coevolve --problem pino_controller` and experiments/pino_controller.py (any preset)
    run the problem's own setting: 10-s episodes, pino_walk, table 1's GA; the biped keeps its
    5 s; a flag still changes the problem's default."""
    import importlib.util
    import pathlib

    from pinojax import cli

    for preset in ("paper", "default", "quick"):
        config = cli.parse_coevolve(["--problem", "pino_controller", "--preset", preset]).config
        assert config.sim.episode_s == 10.0 and config.objectives == ("pino_walk",)
        assert (config.ga.crossover_rate, config.ga.mutation_rate) == (0.9, 0.02)
    assert cli.parse_coevolve(["--problem", "pino_controller"]).config.ga.population_size == 100
    assert cli.parse_coevolve([]).config.sim.episode_s == 5.0
    assert cli.parse_coevolve(["--problem", "pino_controller", "--episode-s", "4"]
                              ).config.sim.episode_s == 4.0
    path = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "pino_controller.py"
    spec = importlib.util.spec_from_file_location("pino_experiment", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    for preset in ("quick", "paper"):
        flags, run_dir = script.run_flags(["--preset", preset, "--out", str(tmp_path / "a")])
        config = cli.parse_coevolve(flags).config
        assert config.problem == "pino_controller" and config.sim.episode_s == 10.0
        assert run_dir == tmp_path / "a"
    for problem in ("pino_controller_paper", "pino_controller_slow"):
        flags, _ = script.run_flags(["--problem", problem])
        assert cli.parse_coevolve(flags).config.sim.episode_s == 10.0
    with pytest.raises(script.UsageError, match="unknown preset"):
        script.run_flags(["--preset", "fast"])


def test_pino_smooth_discounts_each_walked_second_by_the_turning_rate():
    """pino_smooth = pino_walk - 5 x t_walk x min(rate / 1 rad/s, 1): a 10-s walker turning
    6 rad (0.6 rad/s) keeps 2 of each walked second's 5 points, one turning 4 rad keeps 3, so
    it wins by 10; one turning 12 rad (above 1 rad/s) keeps none; a robot that stands still
    pays nothing, and every one of these walkers still beats it."""
    def walker(turned_rad):
        return _metrics(foot_lift_max_m=0.01, power_max_w=20.0, energy_j=30.0,
                        tilt_max_deg=5.0, time_alive_s=10.0, time_upright_s=10.0,
                        com_upright_m=[1.5, 0, 0], steps=40,
                        angular_velocity_integral_rad=turned_rad)

    base = float(objectives.pino_walk(walker(6.0), TEN_S))
    assert float(objectives.turning_rate_rad_s(walker(6.0), TEN_S)) == pytest.approx(0.6)
    assert float(objectives.pino_smooth(walker(6.0), TEN_S)) == pytest.approx(base - 30.0,
                                                                               abs=1e-4)
    assert float(objectives.pino_smooth(walker(4.0), TEN_S)) == pytest.approx(base - 20.0,
                                                                               abs=1e-4)
    assert float(objectives.pino_smooth(walker(12.0), TEN_S)) == pytest.approx(base - 50.0,
                                                                                abs=1e-4)
    stand = _metrics(time_alive_s=2.5, time_upright_s=2.5, angular_velocity_integral_rad=0.2)
    assert float(objectives.pino_smooth(stand, TEN_S)) == pytest.approx(
        float(objectives.pino_walk(stand, TEN_S)), abs=1e-6)
    assert objectives.pino_smooth(walker(6.0), TEN_S) > objectives.pino_smooth(stand, TEN_S)
