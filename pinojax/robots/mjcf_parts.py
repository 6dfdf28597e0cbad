"""MJCF pieces every robot here shares: the scene (options, defaults, sky, lit floor), the
corner spheres a foot plate collides through, and the motors and sole sensors."""

from __future__ import annotations

from pinojax.engine import floor


def scene_header(name: str, spec, *, timestep_s: float, integrator: str,
                 rough_floor_m: float = 0.0) -> str:
    """MJCF from `<mujoco>` to the floor geom inside `<worldbody>` (the robot's root body goes
    next), from the robot's `spec` (its armature_kg_m2, joint_damping_nms, floor_friction and
    contact_timeconst_s). Only geoms of contype 2 (the foot spheres) collide, and only with the
    floor: the plane or, with `rough_floor_m` > 0, the rough floor whose bumps reach that high
    (`pinojax.engine.floor`; the plane is then only seen)."""
    armature_kg_m2, joint_damping_nms = spec.armature_kg_m2, spec.joint_damping_nms
    floor_friction, contact_timeconst_s = spec.floor_friction, spec.contact_timeconst_s
    rough_asset = rough_geom = ""
    plane_contact = 'contype="1" conaffinity="2"'
    if rough_floor_m > 0:
        rough_asset, rough_geom = floor.mjcf(rough_floor_m, friction=floor_friction,
                                             timeconst_s=contact_timeconst_s)
        rough_asset, rough_geom = "\n" + rough_asset, "\n" + rough_geom
        plane_contact = 'contype="0" conaffinity="0" rgba="1 1 1 0.3"'
    return f"""<mujoco model="{name}">
<compiler angle="radian" autolimits="true"/>
<option timestep="{timestep_s:.12g}" integrator="{integrator}" cone="pyramidal"/>
<default>
<joint armature="{armature_kg_m2:.12g}" damping="{joint_damping_nms:.12g}" limited="true"/>
<geom contype="0" conaffinity="0" condim="3"/>
</default>
<visual><global offwidth="1280" offheight="720"/></visual>
<asset>
<texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="0.35 0.45 0.6" width="256" height="256"/>
<texture name="grid" type="2d" builtin="checker" rgb1="0.9 0.9 0.9" rgb2="0.75 0.75 0.75" width="300" height="300"/>
<material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>{rough_asset}
</asset>
<worldbody>
<light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
<geom name="floor" type="plane" size="0 0 0.05" material="grid" {plane_contact} friction="{floor_friction:.12g} 0.005 0.0001" solref="{contact_timeconst_s:.12g} 1"/>{rough_geom}"""


def foot_corner_spheres(side: str, *, x_back: float, x_front: float, half_width: float,
                        depth: float, radius: float, friction: float, timeconst_s: float,
                        rgba: str) -> str:
    """The four contact spheres of a foot plate (`<side>_foot_c0..3`: back left, back right,
    front left, front right), their centres `depth` below the ankle-roll body's origin."""
    corners = [(x_back + radius, half_width), (x_back + radius, -half_width),
               (x_front - radius, half_width), (x_front - radius, -half_width)]
    return "\n".join(
        f'<geom name="{side}_foot_c{i}" type="sphere" size="{radius:.12g}" '
        f'pos="{cx:.12g} {cy:.12g} {-depth:.12g}" contype="2" conaffinity="1" '
        f'friction="{friction:.12g} 0.005 0.0001" solref="{timeconst_s:.12g} 1" rgba="{rgba}"/>'
        for i, (cx, cy) in enumerate(corners))


def scene_footer(joint_torque_limits) -> str:
    """MJCF after the robot's root body: a torque motor per joint {name: limit [N*m]} (control
    = joint torque, saturated at the limit) and a touch sensor under each sole."""
    motors = "\n".join(
        f'<motor name="{j}" joint="{j}" gear="1" ctrllimited="true" '
        f'ctrlrange="{-lim:.12g} {lim:.12g}"/>' for j, lim in joint_torque_limits.items())
    return f"""</worldbody>
<actuator>
{motors}
</actuator>
<sensor>
<touch name="l_touch" site="l_sole"/>
<touch name="r_touch" site="r_sole"/>
</sensor>
</mujoco>
"""
