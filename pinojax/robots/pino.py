"""A PINO-like humanoid (experiment A): 26 hinge joints on a free root, about 72 cm and 4.4 kg.

PINO (Yamasaki, Matsui, Miyashita and Kitano, "PINO the humanoid: a basic architecture",
RoboCup 2000) is a small humanoid built from radio-control servos. The paper this project
reproduces gives its joint count (6 per leg, 5 per arm, 2 trunk, 2 head) and, through the
co-evolution model it says is "based on PINO", a leg of 0.28 m (thigh + shank) and a servo
torque of 30 kgf*cm. The rest is not published in a form we have, so `PinoSpec` picks each
number from that scale and says why; the masses are those of a servo humanoid of this size
(a servo of about 50-60 g at every joint, brackets, a torso holding boards and batteries).

Joints (the robot faces +x, y to its left, z up; signs as in `pinojax.robots.biped10`: a
positive pitch swings the part below backwards, a flexed knee is positive):

    per leg  (l, r)  hip_yaw (z), hip_roll (x), hip_pitch (y), knee (y), ankle_pitch (y),
                     ankle_roll (x)
    per arm  (l, r)  shoulder_pitch (y), shoulder_roll (x), shoulder_yaw (z), elbow (y),
                     wrist_yaw (z)
    trunk            waist_yaw (z), waist_pitch (y)
    head             neck_yaw (z), neck_pitch (y)

`JOINT_NAMES` lists all 26 in that order, legs first; `WALKING_JOINTS` are the 10 that the
walking controller moves (every leg joint but the hip yaw), in the biped's order. Every other
joint holds its initial angle under the same PD law.

Collision: as in the biped, only four small spheres at each foot's corners collide, and only
with the floor (MJX's box-plane contact drops the corners of a tilted box); a fall is any
other capsule or the head touching the floor, decided geometrically in the rollout.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pinojax.robots.mjcf_parts import foot_corner_spheres, scene_footer, scene_header

LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_yaw")
JOINT_NAMES = (tuple(f"{s}_{j}" for s in "lr" for j in LEG_JOINTS)
               + tuple(f"{s}_{j}" for s in "lr" for j in ARM_JOINTS)
               + ("waist_yaw", "waist_pitch", "neck_yaw", "neck_pitch"))
#: The joints eq. 1 drives: the biped's ten (hip roll, hip pitch, knee, ankle pitch, ankle
#: roll; left leg, then right).
WALKING_JOINTS = tuple(f"{s}_{j}" for s in "lr" for j in LEG_JOINTS[1:])

#: Joint ranges [rad]: the knee bends one way; the rest as a servo horn allows.
JOINT_RANGE_RAD = tuple((0.0, math.pi / 2) if name.endswith("knee")
                        else (-math.pi / 2, math.pi / 2) for name in JOINT_NAMES)

FALL_GEOMS = ("pelvis", "torso", "head", "l_thigh", "l_shank", "r_thigh", "r_shank",
              "l_upper_arm", "l_forearm", "r_upper_arm", "r_forearm")


@dataclasses.dataclass(frozen=True)
class PinoSpec:
    """The humanoid's parameter table (SI units), each value with where it came from."""

    thigh_m: float = 0.14
    """Hip pitch to knee. The paper's PINO-based leg is 0.28 m; split evenly, as the biped's."""
    shank_m: float = 0.14
    """Knee to ankle pitch."""
    hip_bracket_m: float = 0.02
    """Each of the two servo brackets between the hip yaw, roll and pitch axes."""
    ankle_bracket_m: float = 0.02
    """Between the ankle pitch and roll axes (as the biped's ankle link)."""
    pelvis_width_m: float = 0.10
    """Between the two hip yaw axes (as the biped's; PINO's hips are about a hand apart)."""
    torso_m: float = 0.20
    """Waist to neck: with the legs, feet and head this makes a robot of about 72 cm."""
    shoulder_width_m: float = 0.22
    """Between the shoulder axes."""
    upper_arm_m: float = 0.10
    forearm_m: float = 0.11
    """Elbow to the end of the hand."""
    head_radius_m: float = 0.055
    neck_m: float = 0.03
    """Neck pitch axis above the torso's top."""
    waist_m: float = 0.03
    """Waist axes above the hip yaw axes."""
    leg_radius_m: float = 0.02
    arm_radius_m: float = 0.015
    torso_radius_m: float = 0.06
    # Masses [kg]: a joint servo is ~55 g; the brackets and covers roughly double each link.
    thigh_kg: float = 0.30
    """Two servos (knee and hip pitch halves), their brackets and the thigh cover."""
    shank_kg: float = 0.25
    bracket_kg: float = 0.08
    """Each hip and ankle bracket, with the servo it carries."""
    foot_kg: float = 0.12
    """The sole plate and the ankle roll servo."""
    pelvis_kg: float = 0.45
    """Two hip yaw servos and the waist frame."""
    torso_kg: float = 1.35
    """Trunk servos, the controller boards and the battery pack."""
    head_kg: float = 0.25
    """Head cover, camera and the two neck servos."""
    upper_arm_kg: float = 0.16
    """With the shoulder servos."""
    forearm_kg: float = 0.10
    # Foot plate (a servo humanoid's sole: a little longer than the biped's).
    foot_length_m: float = 0.11
    foot_width_m: float = 0.065
    foot_heel_m: float = 0.035
    """How far the sole reaches behind the ankle axis."""
    foot_thickness_m: float = 0.006
    contact_sphere_radius_m: float = 0.003
    floor_friction: float = 1.5
    contact_timeconst_s: float = 0.005
    """As the biped's (MuJoCo's 0.02 s lets a standing robot sink and tip)."""
    # Servos and PD.
    leg_torque_nm: float = 2.942
    """30 kgf*cm, the paper's servo torque "based on PINO"."""
    upper_torque_nm: float = 1.0
    """About 10 kgf*cm: the smaller servos of the arms and the neck (the waist carries the
    torso, 1.35 kg whose centre is 8 cm above it, and has a leg servo)."""
    armature_kg_m2: float = 0.002
    """Reflected rotor inertia of a small geared servo (as the biped's)."""
    joint_damping_nms: float = 0.01
    kp_nm_per_rad: float = 60.0
    """PD stiffness of the walking joints: a digital servo's, at its full torque 2.8 deg off
    its target. At the biped's 30 (full torque at 5.6 deg) the hip roll of the stance leg,
    which holds the upper body 5 cm to its side (about 2.2 N*m), sags about 4 deg, and 2.5
    times fewer random gaits stay up (11.5 % against 29 %, experiments/PINO.md)."""
    kd_nms_per_rad: float = 0.6
    """kp / 100 s, as the biped's ratio."""
    hold_kp_nm_per_rad: float = 3000.0
    """PD stiffness of the joints that hold their angle: the paper locks every joint but the
    ten walking ones, so these model a locked servo (its full torque at a 1 mrad error). Under
    the hand-designed gait of 5 s the held joints then move 0.63 mrad at most (a hip yaw, from
    the foot impacts), in 0.5 s of a stronger gait 0.55 mrad; at 300 they moved 3.5 and 5.4
    mrad, at 30 the waist sagged 0.39 rad."""
    hold_damping_nms_per_rad: float = 10.0
    """The held joints' damping, in the joint rather than in the PD law: MuJoCo's Euler step
    integrates joint damping implicitly, so it stays stable at any value. As an explicit PD
    term it would not: a held joint can be as light as its 0.002 kg*m^2 armature, where the
    1 ms explicit step needs kp dt^2/I + 2 kd dt/I < 4, i.e. kd < 1.25 at this kp (at 3 the
    arms chattered at their torque limits); at kd 1 the hip yaws moved 1.1 mrad in the 5 s
    gait. The stiffness alone, kp dt^2/I = 1.5, is inside its limit of 2 (heavily damped)."""
    # The initial (and held) posture [rad]: knees bent, feet flat, arms down.
    initial_knee_rad: float = 0.4
    """Room for the gait's knee to stretch and bend about (its lift reaches 0.4 rad); a survey
    of random gaits found no difference from 0.3 (experiments/PINO.md)."""
    initial_elbow_rad: float = -0.3
    """Forearms a little forward (a negative pitch swings them forward)."""

    @property
    def total_mass_kg(self) -> float:
        legs = 2 * (self.thigh_kg + self.shank_kg + 3 * self.bracket_kg + self.foot_kg)
        arms = 2 * (self.upper_arm_kg + self.forearm_kg)
        return legs + arms + self.pelvis_kg + self.torso_kg + self.head_kg

    def torque_limits_nm(self) -> np.ndarray:
        """(26,) torque limit per joint of `JOINT_NAMES`: leg servos for the legs and the
        waist, smaller ones for the arms and the neck."""
        return np.array([self.leg_torque_nm if name[2:] in LEG_JOINTS or "waist" in name
                         else self.upper_torque_nm for name in JOINT_NAMES])

    def pd_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) per joint of `JOINT_NAMES` (26,): the walking joints track eq. 1 with the
        walking gains, the others hold their angle with the stiffer kp and no kd (their
        damping is in the joint: `hold_damping_nms_per_rad`)."""
        walking = np.array([name in WALKING_JOINTS for name in JOINT_NAMES])
        return (np.where(walking, self.kp_nm_per_rad, self.hold_kp_nm_per_rad),
                np.where(walking, self.kd_nms_per_rad, 0.0))

    def initial_posture_rad(self) -> np.ndarray:
        """(26,) initial angles of `JOINT_NAMES`: hips and ankles share the knee bend so that
        the soles stay flat and the hips stay over the ankles."""
        angles = dict.fromkeys(JOINT_NAMES, 0.0)
        for side in "lr":
            angles[f"{side}_hip_pitch"] = -self.initial_knee_rad / 2
            angles[f"{side}_knee"] = self.initial_knee_rad
            angles[f"{side}_ankle_pitch"] = -self.initial_knee_rad / 2
            angles[f"{side}_elbow"] = self.initial_elbow_rad
        return np.array([angles[name] for name in JOINT_NAMES])


DEFAULT_SPEC = PinoSpec()


def _fmt(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def _capsule(name, length, radius, mass, direction=-1, rgba="0.85 0.85 0.8 1"):
    """Inertial and capsule of a link from the body origin along `direction` * z."""
    transverse = mass * (3 * radius**2 + length**2) / 12
    inertia = (transverse, transverse, mass * radius**2 / 2)
    centre = direction * length / 2
    return (f'<inertial pos="0 0 {centre:.12g}" mass="{mass:.12g}" '
            f'diaginertia="{_fmt(inertia)}"/>\n'
            f'<geom name="{name}" type="capsule" size="{radius:.12g} {length / 2:.12g}" '
            f'pos="0 0 {centre:.12g}" rgba="{rgba}"/>')


def _bracket(mass, length):
    """A servo bracket: a small mass, no geom (it never touches anything)."""
    inertia = mass * length**2 / 6
    return (f'<inertial pos="0 0 {-length / 2:.12g}" mass="{mass:.12g}" '
            f'diaginertia="{_fmt((inertia, inertia, inertia))}"/>')


def _joint(name, axis, spec: PinoSpec):
    """A hinge; a held joint carries the hold damping (the default class has the walking
    joints' damping)."""
    lo, hi = dict(zip(JOINT_NAMES, JOINT_RANGE_RAD))[name]
    damping = ("" if name in WALKING_JOINTS
               else f' damping="{spec.hold_damping_nms_per_rad:.12g}"')
    return (f'<joint name="{name}" type="hinge" axis="{axis}" range="{lo:.12g} {hi:.12g}"'
            f'{damping}/>')


def _foot(side, spec: PinoSpec, rgba):
    t, s = spec.foot_thickness_m, spec.contact_sphere_radius_m
    x_back, x_front = -spec.foot_heel_m, spec.foot_length_m - spec.foot_heel_m
    half_w = spec.foot_width_m / 2 - s
    centre_x = (x_back + x_front) / 2
    m = spec.foot_kg
    inertia = (m * (spec.foot_width_m**2 + t**2) / 12, m * (spec.foot_length_m**2 + t**2) / 12,
               m * (spec.foot_length_m**2 + spec.foot_width_m**2) / 12)
    corners = foot_corner_spheres(side, x_back=x_back, x_front=x_front, half_width=half_w,
                                  depth=t, radius=s, friction=spec.floor_friction,
                                  timeconst_s=spec.contact_timeconst_s, rgba=rgba)
    return f"""<body name="{side}_foot" pos="0 0 {-spec.ankle_bracket_m:.12g}">
{_joint(f"{side}_ankle_roll", "1 0 0", spec)}
<inertial pos="{centre_x:.12g} 0 {-t / 2:.12g}" mass="{m:.12g}" diaginertia="{_fmt(inertia)}"/>
<geom name="{side}_foot_plate" type="box" size="{spec.foot_length_m / 2:.12g} {spec.foot_width_m / 2:.12g} {t / 2:.12g}" pos="{centre_x:.12g} 0 {-t / 2:.12g}" rgba="{rgba}"/>
{corners}
<site name="{side}_sole" type="box" group="4" size="{spec.foot_length_m / 2 + 0.01:.12g} {spec.foot_width_m / 2 + 0.01:.12g} 0.02" pos="{centre_x:.12g} 0 {-t:.12g}"/>
</body>"""


def _leg(side, spec: PinoSpec):
    y = spec.pelvis_width_m / 2 * (1 if side == "l" else -1)
    rgba = "0.2 0.45 0.8 1" if side == "l" else "0.8 0.35 0.2 1"
    b, r = spec.hip_bracket_m, spec.leg_radius_m
    return f"""<body name="{side}_hip_yaw" pos="0 {y:.12g} 0">
{_joint(f"{side}_hip_yaw", "0 0 1", spec)}
{_bracket(spec.bracket_kg, b)}
<body name="{side}_hip_roll" pos="0 0 {-b:.12g}">
{_joint(f"{side}_hip_roll", "1 0 0", spec)}
{_bracket(spec.bracket_kg, b)}
<body name="{side}_thigh" pos="0 0 {-b:.12g}">
{_joint(f"{side}_hip_pitch", "0 1 0", spec)}
{_capsule(f"{side}_thigh", spec.thigh_m, r, spec.thigh_kg, rgba=rgba)}
<body name="{side}_shank" pos="0 0 {-spec.thigh_m:.12g}">
{_joint(f"{side}_knee", "0 1 0", spec)}
{_capsule(f"{side}_shank", spec.shank_m, r, spec.shank_kg, rgba=rgba)}
<body name="{side}_ankle" pos="0 0 {-spec.shank_m:.12g}">
{_joint(f"{side}_ankle_pitch", "0 1 0", spec)}
{_bracket(spec.bracket_kg, spec.ankle_bracket_m)}
{_foot(side, spec, rgba)}
</body>
</body>
</body>
</body>
</body>"""


def _arm(side, spec: PinoSpec):
    y = spec.shoulder_width_m / 2 * (1 if side == "l" else -1)
    r = spec.arm_radius_m
    return f"""<body name="{side}_shoulder" pos="0 {y:.12g} {spec.torso_m - 0.02:.12g}">
{_joint(f"{side}_shoulder_pitch", "0 1 0", spec)}
{_joint(f"{side}_shoulder_roll", "1 0 0", spec)}
{_joint(f"{side}_shoulder_yaw", "0 0 1", spec)}
{_capsule(f"{side}_upper_arm", spec.upper_arm_m, r, spec.upper_arm_kg)}
<body name="{side}_forearm" pos="0 0 {-spec.upper_arm_m:.12g}">
{_joint(f"{side}_elbow", "0 1 0", spec)}
{_joint(f"{side}_wrist_yaw", "0 0 1", spec)}
{_capsule(f"{side}_forearm", spec.forearm_m, r, spec.forearm_kg)}
</body>
</body>"""


def standing_height_m(spec: PinoSpec = DEFAULT_SPEC) -> float:
    """Height of the hip yaw axes above the floor with straight legs and the spheres down."""
    return (2 * spec.hip_bracket_m + spec.thigh_m + spec.shank_m + spec.ankle_bracket_m
            + spec.foot_thickness_m + spec.contact_sphere_radius_m)


def height_m(spec: PinoSpec = DEFAULT_SPEC) -> float:
    """Standing height, floor to the top of the head, legs straight [m]."""
    return (standing_height_m(spec) + spec.waist_m + spec.torso_m + spec.neck_m
            + 2 * spec.head_radius_m)


def mjcf(lengths=None, spec: PinoSpec = DEFAULT_SPEC, *, timestep_s: float = 0.001,
         integrator: str = "Euler", rough_floor_m: float = 0.0, name: str = "pino26") -> str:
    """MJCF text of the humanoid (its body is fixed: `lengths` must be None or empty).

    It stands with straight legs, its foot spheres on the floor (`qpos0`); every joint has a
    motor whose control is the joint torque [N*m], limited to its servo's torque. With
    `rough_floor_m` > 0 it stands on the rough floor of `pinojax.engine.floor` instead of the plane.
    """
    if lengths is not None and len(lengths):
        raise ValueError("the PINO humanoid has no evolvable lengths")
    limits = dict(zip(JOINT_NAMES, spec.torque_limits_nm()))
    pelvis_inertia = spec.pelvis_kg * spec.pelvis_width_m**2 / 12
    header = scene_header(name, spec, timestep_s=timestep_s, integrator=integrator,
                          rough_floor_m=rough_floor_m)
    return f"""{header}
<body name="pelvis" pos="0 0 {standing_height_m(spec):.12g}">
<freejoint name="root"/>
<inertial pos="0 0 0.01" mass="{spec.pelvis_kg:.12g}" diaginertia="{_fmt((pelvis_inertia,) * 3)}"/>
<geom name="pelvis" type="capsule" size="{spec.leg_radius_m:.12g} {spec.pelvis_width_m / 2:.12g}" quat="0.7071067811865476 0.7071067811865476 0 0" rgba="0.3 0.3 0.3 1"/>
<body name="waist" pos="0 0 {spec.waist_m:.12g}">
{_joint("waist_yaw", "0 0 1", spec)}
{_joint("waist_pitch", "0 1 0", spec)}
{_capsule("torso", spec.torso_m - 2 * spec.torso_radius_m, spec.torso_radius_m, spec.torso_kg, direction=+1)}
{_arm("l", spec)}
{_arm("r", spec)}
<body name="neck" pos="0 0 {spec.torso_m:.12g}">
{_joint("neck_yaw", "0 0 1", spec)}
{_joint("neck_pitch", "0 1 0", spec)}
<body name="head" pos="0 0 {spec.neck_m + spec.head_radius_m:.12g}">
<inertial pos="0 0 0" mass="{spec.head_kg:.12g}" diaginertia="{_fmt((0.4 * spec.head_kg * spec.head_radius_m**2,) * 3)}"/>
<geom name="head" type="sphere" size="{spec.head_radius_m:.12g}" rgba="0.95 0.95 0.95 1"/>
</body>
</body>
</body>
{_leg("l", spec)}
{_leg("r", spec)}
</body>
{scene_footer(limits)}"""
