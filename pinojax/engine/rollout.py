"""One genome's episode in MJX, and the metrics the experiments score it on.

An episode is a `lax.while_loop` over chunks of control steps (each chunk a `lax.scan`): the
loop ends when the robot has stopped (fallen, stalled, diverged) or the episode is over. For a
population (`simulate_population`) the loop runs until every robot has stopped, so a batch whose
robots all fall in the first second costs about a second of simulation, not the whole episode.

A robot that has stopped keeps its metrics from the moment it stopped ("alive mask"). A robot
whose state turns non-finite or explodes is flagged `diverged`, keeps its last finite metrics,
and is scored worst by the objectives: quarantined, never a crash.

Besides the paper's accumulators the metrics hold the gait (`pinojax.engine.gait`: alternating steps,
the last upright instant, the lowest centre of mass). An optional `Push` per robot changes its
horizontal velocity once, at a given time, as evolution's test of robustness.
"""

from __future__ import annotations

import copy
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import mujoco
from pinojax.engine._mjx import mjx  # before any mujoco.mjx module: it hides MJX's Warp notices
from mujoco.mjx._src import support as mjx_support

from pinojax.engine import episode, floor
from pinojax.engine.sim_config import SimConfig
from pinojax.control.base import Controller, Observation
from pinojax.control.pd import pd_torque
from pinojax.engine.episode import EpisodeMetrics  # re-exported: rollout.EpisodeMetrics
from pinojax.robots import Layout

_MJX_INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
                    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
                    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class InitialState:
    """The genome's initial posture and velocity (fig. 6 of the paper)."""

    joint_angles_rad: jax.Array      # (J,)
    root_velocity_m_s: jax.Array     # (2,) forward (x) and lateral (y) velocity


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Push:
    """A shove of the robot at one instant: the root's horizontal velocity changes by
    `velocity_m_s` at the first control step at or after `time_s` (an impulse of the robot's
    mass times that change). Evolution pushes every robot once per evaluation, so that a gait
    which only survives its own unperturbed episode does not win."""

    time_s: jax.Array        # () [s]; inf: never
    velocity_m_s: jax.Array  # (2,) change of the forward and lateral velocity [m/s]


def no_push(dtype=jnp.float32) -> Push:
    return Push(time_s=jnp.array(jnp.inf, dtype), velocity_m_s=jnp.zeros(2, dtype))


def random_pushes(key: jax.Array, count: int, sim: SimConfig, dtype,
                  fixed_size: bool = False) -> Push:
    """`count` pushes (a leading (count,) axis) as `sim` says: each at a uniform time between
    `push_earliest_fraction` and `push_latest_fraction` of the episode, in a uniform horizontal
    direction, of size up to `push_max_m_s` (uniform over the disc of that radius), or exactly
    `push_max_m_s` with `fixed_size`."""
    key_time, key_angle, key_size = jax.random.split(key, 3)
    episode_s = sim.episode_length_s
    time_s = episode_s * jax.random.uniform(
        key_time, (count,), dtype, sim.push_earliest_fraction, sim.push_latest_fraction)
    angle = jax.random.uniform(key_angle, (count,), dtype, 0.0, 2 * jnp.pi)
    size = sim.push_max_m_s * (jnp.ones((count,), dtype) if fixed_size else
                               jnp.sqrt(jax.random.uniform(key_size, (count,), dtype)))
    velocity = size[:, None] * jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=-1)
    return Push(time_s=time_s, velocity_m_s=velocity)


def with_options(mj_model: mujoco.MjModel, sim: SimConfig) -> mujoco.MjModel:
    """A copy of `mj_model` with the timestep, integrator and solver settings of `sim`."""
    mj_model = copy.deepcopy(mj_model)
    mj_model.opt.timestep = sim.timestep_s
    mj_model.opt.integrator = _MJX_INTEGRATORS[sim.integrator]
    mj_model.opt.iterations = sim.solver_iterations
    mj_model.opt.ls_iterations = sim.line_search_iterations
    return mj_model


def configure(mj_model: mujoco.MjModel, sim: SimConfig, *,
              sensor_stage: bool = False) -> mjx.Model:
    """The MJX model of `mj_model` under the settings of `sim`, on this process's first device
    (MJX's default, `jax.devices()[0]`, belongs to process 0 in a multi-process run).

    MuJoCo's sensor stage is switched off unless `sensor_stage`: the only sensors are the soles'
    touch sensors, and `foot_forces_n` computes their values from the step's contact forces
    when the controller asks, without the sensor stage's ray tests (about a tenth of a step on
    the CPU)."""
    mj_model = with_options(mj_model, sim)
    if not sensor_stage:
        mj_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    return mjx.put_model(mj_model, device=jax.local_devices()[0])


def robot_bytes(model: mjx.Model) -> int:
    """Bytes of one robot's simulation state (`mjx.Data`) and of its model: the footprint a
    problem's memory estimate (`Problem.memory_bytes`) scales by the population."""
    def size(tree):
        return sum(x.size * x.dtype.itemsize for x in jax.tree_util.tree_leaves(tree)
                   if hasattr(x, "dtype"))

    return size(jax.eval_shape(lambda: mjx.make_data(model))) + size(model)


def evaluate_padded(evaluate, genes):
    """`evaluate(genes)` of genomes (F, G) (host side) in one batch padded to a power of two,
    at least 8, so that batches of similar size share a compile; the metrics of the F genomes
    as NumPy arrays."""
    genes = np.asarray(genes)
    count = len(genes)
    padded = np.resize(genes, (max(8, 1 << (count - 1).bit_length()), genes.shape[1]))
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[:count],
                                  evaluate(jnp.asarray(padded)))


def initial_data(model: mjx.Model, layout: Layout, initial: InitialState,
                 penetration_m: float = 0.0) -> mjx.Data:
    """MJX data at the genome's initial posture, lowered until the lowest foot sphere is
    `penetration_m` into the floor."""
    qpos = model.qpos0.at[layout.joint_qpos].set(initial.joint_angles_rad)
    data = mjx.make_data(model).replace(qpos=qpos)
    data = mjx.kinematics(model, data)
    sphere_bottom = (data.geom_xpos[layout.foot_geoms, 2]
                     - model.geom_size[layout.foot_geoms, 0])
    qpos = qpos.at[layout.root_qpos + 2].add(-jnp.min(sphere_bottom) - penetration_m)
    qvel = jnp.zeros(model.nv, qpos.dtype).at[layout.root_dof:layout.root_dof + 2].set(
        initial.root_velocity_m_s)
    return mjx.forward(model, data.replace(qpos=qpos, qvel=qvel))


def trunk_pitch_roll(xmat):
    """(pitch, roll) [rad] of a body from its rotation matrix (..., 3, 3): the lean of its z
    axis towards +x (forward) and towards -y (the robot's right)."""
    z_axis = xmat[..., :, 2]
    return (jnp.arctan2(z_axis[..., 0], z_axis[..., 2]),
            jnp.arctan2(-z_axis[..., 1], z_axis[..., 2]))


def foot_forces_n(model: mjx.Model, data: mjx.Data, layout: Layout) -> jax.Array:
    """Normal contact force on each foot's spheres (2,) [N] after a step.

    This is what the touch sensor under each sole reads (its zone covers every sphere of the
    foot), computed from the constraint forces as MJX's sensor stage computes it: the normal
    force of every active contact, summed over the contacts of the foot's geoms. It reads MJX's
    internals (`Data._impl.contact`, `support.contact_force_dim`) as its sensor stage does."""
    contact = data._impl.contact
    forces, ids = zip(*(mjx_support.contact_force_dim(model, data, dim)
                        for dim in sorted(set(np.asarray(contact.dim).tolist()))))
    ids = np.concatenate(ids)
    normal = jnp.concatenate([f[:, 0] for f in forces])
    foot_of_geom = np.full(model.ngeom, -1)
    for k, geoms in enumerate(layout.foot_geoms):
        foot_of_geom[geoms] = k
    foot = jnp.asarray(foot_of_geom)[contact.geom[ids]]                  # (contacts, 2)
    on_foot = jnp.stack([jnp.any(foot == k, axis=-1) for k in range(len(layout.foot_geoms))])
    return jnp.dot(on_foot, normal)


def observe(model: mjx.Model, data: mjx.Data, layout: Layout) -> Observation:
    """What the controller sees in `data`."""
    weight = model.body_subtreemass[layout.root_body] * -model.opt.gravity[2]
    pitch, roll = trunk_pitch_roll(data.xmat[layout.root_body])
    return Observation(
        joint_angles_rad=data.qpos[layout.joint_qpos],
        joint_velocities_rad_s=data.qvel[layout.joint_dof],
        foot_force_per_weight=foot_forces_n(model, data, layout) / weight,
        trunk_pitch_rad=pitch, trunk_roll_rad=roll,
        time_s=data.time)


def foot_heights(model: mjx.Model, data: mjx.Data, layout: Layout) -> jax.Array:
    """Height of each foot's lowest contact sphere above the floor under it (2,) [m]."""
    return episode.foot_heights(jnp, layout.floor, floor.elevation(model, layout.floor),
                                data.geom_xpos[layout.foot_geoms],
                                model.geom_size[layout.foot_geoms, 0])


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class _Carry:
    data: mjx.Data
    controller_state: object
    tally: episode.Tally        # the metrics so far, and what decides when the episode ends
    push: Push
    pushed: jax.Array           # bool: the push has been applied
    chunk: jax.Array

    @property
    def metrics(self) -> EpisodeMetrics:
        return self.tally.metrics

    @property
    def alive(self) -> jax.Array:
        return self.tally.alive


def read_step(model: mjx.Model, data: mjx.Data, layout: Layout, torque_integral, energy,
              power_max) -> episode.StepReading:
    """What the episode's rules (`pinojax.engine.episode.account`) read of `data` after a control
    step whose effort was `torque_integral` [N*m*s], `energy` [J] and `power_max` [W]."""
    geoms = layout.fall_geoms
    axis, half_length = data.geom_xmat[geoms, :, 2], model.geom_size[geoms, 1]
    under = episode.floor_under_capsules(jnp, layout.floor, floor.elevation(model, layout.floor),
                                         data.geom_xpos[geoms], axis, half_length)
    return episode.StepReading(
        time_s=data.time, com_m=data.subtree_com[layout.root_body],
        lowest_fall_point_m=episode.lowest_fall_points(
            jnp, data.geom_xpos[geoms, 2], axis[:, 2], half_length, model.geom_size[geoms, 0],
            under),
        qpos=data.qpos, qvel=data.qvel,
        angular_speed_rad_s=jnp.linalg.norm(data.qvel[layout.root_dof + 3:layout.root_dof + 6]),
        tilt_deg=episode.tilt_deg(jnp, data.xmat[layout.upper_body, 2, 2]),
        foot_heights_m=foot_heights(model, data, layout),
        torque_integral_nms=torque_integral, energy_j=energy, power_max_w=power_max)


@dataclasses.dataclass(frozen=True, eq=False)
class Episode:
    """What is the same in every episode of a robot task: the bodies, joints and geoms the
    rules read (`layout`), the setting (`sim`), the controller, and its servos' PD gains (kp
    [N*m/rad], kd [N*m*s/rad], torque_limit [N*m]: one for all joints or one per joint).

    Its `step(model, params, carry) -> carry` is one control step of one robot, in MJX's own
    shape (`mjx.step(model, data) -> data`): the model and the controller's parameters vary by
    genome, everything here is fixed when the program is traced.
    """

    layout: Layout
    sim: SimConfig
    controller: Controller
    kp: object
    kd: object
    torque_limit: object

    def start(self, model: mjx.Model, params, initial: InitialState,
              push: Push | None = None) -> _Carry:
        """The carry of an episode at t = 0 (unpushed unless `push` is given)."""
        data = initial_data(model, self.layout, initial, self.sim.initial_penetration_m)
        com = data.subtree_com[self.layout.root_body]
        return _Carry(data=data, controller_state=self.controller.init(params),
                      tally=episode.start(jnp, com, data.qpos.dtype),
                      push=no_push(data.qpos.dtype) if push is None else push,
                      pushed=jnp.array(False), chunk=jnp.array(0, jnp.int32))

    def step(self, model: mjx.Model, params, carry: _Carry) -> _Carry:
        """One controller update and `sim.control_every` physics steps, metrics included."""
        layout, sim = self.layout, self.sim
        # The named scopes label this step's kernels in a profile
        # (experiments/perf/profile_step.py).
        data = carry.data
        with jax.named_scope("push"):
            due = ~carry.pushed & (data.time >= carry.push.time_s)
            root = slice(layout.root_dof, layout.root_dof + 2)
            data = data.replace(qvel=data.qvel.at[root].add(
                jnp.where(due, carry.push.velocity_m_s, 0.0).astype(data.qvel.dtype)))
        with jax.named_scope("controller"):
            obs = observe(model, data, layout)
            controller_state, targets = self.controller.step(params, carry.controller_state,
                                                             obs, sim.control_dt_s)
        with jax.named_scope("pd"):
            torque = pd_torque(targets, obs.joint_angles_rad, obs.joint_velocities_rad_s,
                               self.kp, self.kd, self.torque_limit)
            data = data.replace(ctrl=torque)

        def physics_step(_, state):
            data, torque_integral, energy, power_max = state
            data = mjx.step(model, data)
            power = jnp.sum(jnp.abs(torque * data.qvel[layout.joint_dof]))
            return (data, torque_integral + jnp.sum(jnp.abs(torque)) * sim.timestep_s,
                    energy + power * sim.timestep_s, jnp.maximum(power_max, power))

        zero = jnp.zeros((), data.qpos.dtype)
        data, torque_integral, energy, power_max = jax.lax.fori_loop(
            0, sim.control_every, physics_step, (data, zero, zero, zero))
        with jax.named_scope("metrics"):
            reading = read_step(model, data, layout, torque_integral, energy, power_max)
            return _Carry(data=data, controller_state=controller_state,
                          tally=episode.account(jnp, carry.tally, reading, sim),
                          push=carry.push, pushed=carry.pushed | due, chunk=carry.chunk)

    def chunk(self, model: mjx.Model, params, carry: _Carry) -> _Carry:
        """`sim.control_steps_per_chunk` control steps of one robot."""
        carry = jax.lax.fori_loop(0, self.sim.control_steps_per_chunk,
                                  lambda _, c: self.step(model, params, c), carry)
        return dataclasses.replace(carry, chunk=carry.chunk + 1)

    def running(self, carry: _Carry) -> jax.Array:
        """Whether the episode goes on: the robot is alive and the last chunk is not done."""
        return carry.alive & (carry.chunk < self.sim.num_chunks)


def simulate(spec: Episode, model: mjx.Model, params, initial: InitialState,
             push: Push | None = None) -> EpisodeMetrics:
    """Roll out one genome's episode (pushed as `push` says, if given) and return its metrics
    (for a population, use `simulate_population`)."""
    with jax.named_scope("rollout"):
        carry = jax.lax.while_loop(spec.running,
                                   lambda c: spec.chunk(model, params, c),
                                   spec.start(model, params, initial, push))
    return carry.metrics


def simulate_population(spec: Episode, models: mjx.Model, model_axes, params,
                        initial: InitialState, push: Push | None = None) -> EpisodeMetrics:
    """Roll out a population's episodes together and return their metrics (P, ...).

    `models` and `model_axes` are what `morphology.build_models` returns (only the edited fields
    carry the population axis); `params`, `initial` and `push` (optional: none) have a leading
    (P,) axis. Chunks run
    while any robot is running; a robot that has stopped is frozen. That is what
    `jax.vmap(simulate)` computes, to the bit, but with the loop written at the population level
    tracing batches its body once rather than iterating to a fixpoint of batched carries,
    which makes compiling the generation step several seconds faster.
    """
    def chunk(batch, carry):
        models, params = batch
        new = jax.vmap(spec.chunk, in_axes=(model_axes, 0, 0))(models, params, carry)
        running = spec.running(carry)
        return jax.tree_util.tree_map(
            lambda n, o: jnp.where(running.reshape(running.shape + (1,) * (n.ndim - 1)), n, o),
            new, carry)

    start = jax.vmap(spec.start, in_axes=(model_axes, 0, 0, 0 if push is not None else None))(
        models, params, initial, push)
    sizes = spec.sim.compaction_sizes(start.alive.shape[0])
    with jax.named_scope("rollout"):
        carry = staged_while(spec.running, chunk, (models, params), start, sizes,
                             batch_axes=(model_axes, 0))
    return carry.metrics


def _take(tree, axes, index):
    """The rows `index` of every leaf of `tree` batched on axis 0 (`axes` says which: a prefix
    tree of 0 and None, or one of them for all)."""
    def take(axis, subtree):
        if axis is None:
            return subtree
        return jax.tree_util.tree_map(lambda x: x[index], subtree)
    return jax.tree_util.tree_map(take, axes, tree, is_leaf=lambda x: x is None)


def staged_while(running, body, batch, carry, sizes: tuple[int, ...], *, batch_axes=0):
    """`while any(running(carry)): carry = body(batch, carry)` over a batch (leading axis N of
    `carry`; of `batch` where `batch_axes` says), with compaction: once at most `sizes[0]`
    rows are running, the loop goes on with those rows alone, gathered into a batch of that
    size (the stopped rows that fill it up stay stopped), then at `sizes[1]`, and so on; each
    smaller batch's result is scattered back into its rows. `body` must leave a row that is
    not running unchanged, and must compute each row from its own row alone; then the result
    is the uncompacted loop's, up to rounding that depends on the batch size.
    """
    if not sizes:
        return jax.lax.while_loop(lambda c: jnp.any(running(c)), lambda c: body(batch, c),
                                  carry)
    size = sizes[0]
    carry = jax.lax.while_loop(lambda c: jnp.sum(running(c)) > size,
                               lambda c: body(batch, c), carry)
    # The running rows first (at most `size` of them), then stopped ones to fill the batch.
    index = jnp.argsort(~running(carry), stable=True)[:size]
    rows = staged_while(running, body, _take(batch, batch_axes, index), _take(carry, 0, index),
                        sizes[1:], batch_axes=batch_axes)
    return jax.tree_util.tree_map(lambda x, r: x.at[index].set(r), carry, rows)


def trajectory(spec: Episode, model: mjx.Model, params, initial: InitialState,
               steps: int | None = None):
    """The full episode of one genome recorded after every control step, for plots and videos.

    Returns (record, metrics): record is a dict of arrays with a leading (T,) axis (time_s,
    qpos, joint_angles_rad, foot_force_per_weight, alive); metrics are those `simulate` returns.
    The robot keeps being simulated after it stops, so a video shows the fall.
    """
    steps = spec.sim.control_steps if steps is None else steps
    layout = spec.layout

    def body(carry, _):
        carry = spec.step(model, params, carry)
        obs = observe(model, carry.data, layout)
        return carry, {"time_s": carry.data.time, "qpos": carry.data.qpos,
                       "joint_angles_rad": obs.joint_angles_rad,
                       "foot_force_per_weight": obs.foot_force_per_weight,
                       "com_m": carry.data.subtree_com[layout.root_body],
                       "alive": carry.alive}

    carry, record = jax.lax.scan(body, spec.start(model, params, initial), None, length=steps)
    return record, carry.metrics
