import sys, dataclasses
import jax, jax.numpy as jnp
from mujoco import mjx
from pinojax.engine import rollout
if sys.argv[1] == "light":
    def initial_data(model, layout, initial, penetration_m=0.0):
        qpos = model.qpos0.at[layout.joint_qpos].set(initial.joint_angles_rad)
        data = mjx.make_data(model).replace(qpos=qpos)
        data = mjx.kinematics(model, data)
        sphere_bottom = (data.geom_xpos[layout.foot_geoms, 2] - model.geom_size[layout.foot_geoms, 0])
        qpos = qpos.at[layout.root_qpos + 2].add(-jnp.min(sphere_bottom) - penetration_m)
        qvel = jnp.zeros(model.nv, qpos.dtype).at[layout.root_dof:layout.root_dof + 2].set(initial.root_velocity_m_s)
        data = mjx.kinematics(model, data.replace(qpos=qpos, qvel=qvel))
        return mjx.com_pos(model, data)
    rollout.initial_data = initial_data
sys.argv = ["compile_time.py", "--pop", "100"]
sys.path.insert(0, "experiments/perf")
import compile_time
compile_time.main(sys.argv[1:])
