"""The co-evolution robot of the paper: a 3D biped of 10 links and two foot plates.

Links (all capsules, their mass spread uniformly along their length):

    pelvis          horizontal, carries the two hip joints            upper-body density
    upper_body      vertical, welded to the pelvis, EVOLVED length    upper-body density
    per leg:
      hip           short offset link between hip roll and hip pitch  leg density
      thigh         EVOLVED length ("upper limb")                     leg density
      shank         EVOLVED length ("lower limb")                     leg density
      ankle         short offset link between ankle pitch and roll    leg density
      foot          a flat plate; four small corner spheres collide with the floor

Joints, numbered as in the paper (left leg 1-5, right leg 6-10):
    1/6 hip roll (x), 2/7 hip pitch (y), 3/8 knee (y), 4/9 ankle pitch (y), 5/10 ankle roll (x).
Sign convention: the robot faces +x, y points to its left, z up. A positive pitch angle swings
the part below the joint backwards, so a flexed knee is positive (0..pi/2) and a leg swung
forward has a negative hip pitch. The foot plate stays parallel to the ground when
ankle_pitch = -(hip_pitch + knee) and ankle_roll = -hip_roll.

The paper fixes the line densities (0.314 kg/m for legs, 4.557 kg/m for the upper body), the
torque limit (30 kgf*cm = 2.942 N*m) and the joint ranges; it leaves the rest open. The values
chosen here (link radii, offset links, foot plate, armature, PD gains) are in `Biped10Spec`,
each with its reason.

Collision: only the eight foot-corner spheres collide, and only with the floor. Whether any
other part touches the ground (the paper's fall test) is decided geometrically in the rollout
from the capsules' end points, which is exact for capsules over a plane and costs no contacts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pinojax.robots.mjcf_parts import foot_corner_spheres, scene_footer, scene_header

#: Names of the three evolved lengths, in the order used everywhere (genome, morphology).
LENGTH_NAMES = ("upper_body", "thigh", "shank")

#: Joint names in the paper's numbering (index 0 is joint 1).
JOINT_NAMES = (
    "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll",
)

#: Bodies that make up each evolved length's link (geom and inertia both edited).
LINK_BODIES = {
    "upper_body": ("upper_body",),
    "thigh": ("l_thigh", "r_thigh"),
    "shank": ("l_shank", "r_shank"),
}

#: Bodies whose position depends on an evolved length: (body, length it hangs below).
CHILD_OFFSETS = {
    "l_shank": "thigh", "r_shank": "thigh",
    "l_ankle": "shank", "r_ankle": "shank",
}


@dataclasses.dataclass(frozen=True)
class Biped10Spec:
    """Fixed physical parameters of the biped (SI units)."""

    total_length_m: float = 1.074
    """upper_body + 2*(thigh + shank), held constant (the paper's best robot sums to this)."""
    nominal_lengths_m: tuple[float, float, float] = (0.514, 0.14, 0.14)
    """Upper body, thigh, shank of the nominal robot: the paper's 0.28 m leg, split evenly."""
    min_length_m: float = 0.03
    """Shortest allowed evolved link; below this the leg links become numerically stiff."""
    leg_density_kg_per_m: float = 0.314
    upper_density_kg_per_m: float = 4.557
    pelvis_width_m: float = 0.10
    """Distance between the two hip joints (not in the paper; a PINO-like hip spacing)."""
    hip_link_m: float = 0.02
    """Offset link between the hip roll and hip pitch axes (a servo bracket)."""
    ankle_link_m: float = 0.02
    """Offset link between the ankle pitch and ankle roll axes."""
    leg_radius_m: float = 0.01
    upper_radius_m: float = 0.02
    foot_length_m: float = 0.10
    foot_width_m: float = 0.06
    foot_thickness_m: float = 0.005
    foot_heel_m: float = 0.03
    """How far the plate reaches behind the ankle axis; the rest reaches forward."""
    foot_mass_kg: float = 0.05
    contact_sphere_radius_m: float = 0.003
    """Corner spheres that do the colliding: MJX's box-plane contact drops tilted-box corners."""
    floor_friction: float = 1.5
    """High friction, so that the feet do not slip (the paper's setting)."""
    contact_timeconst_s: float = 0.005
    """Time constant of the spring-damper foot contact. MuJoCo's default 0.02 s is so soft that
    the standing robot (centre of mass 0.5 m above a 10 cm foot) slowly tips over its heel;
    0.005 s holds it (measured: 2 s of standing, tilt back to < 0.1 deg). Needs a timestep
    of at most 2.5 ms."""
    torque_limit_nm: float = 2.942
    armature_kg_m2: float = 0.002
    """Reflected rotor inertia of a small geared servo; without it the 1e-7 kg*m^2 offset links
    make the model unstable at a 1 ms explicit step."""
    joint_damping_nms: float = 0.01
    kp_nm_per_rad: float = 30.0
    """PD stiffness (fixed, not evolved, as in the paper)."""
    kd_nms_per_rad: float = 0.3
    """PD damping."""

    def validate_lengths(self, lengths) -> None:
        """Raises ValueError (one line) unless `lengths` is a feasible (upper_body, thigh, shank)."""
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape != (3,):
            raise ValueError(f"expected 3 lengths {LENGTH_NAMES}, got shape {lengths.shape}")
        if not np.all(np.isfinite(lengths)) or np.any(lengths < self.min_length_m):
            raise ValueError(
                f"link lengths must be at least {self.min_length_m} m, got {lengths.tolist()}")
        total = lengths[0] + 2 * (lengths[1] + lengths[2])
        if abs(total - self.total_length_m) > 1e-6:
            raise ValueError(
                f"upper_body + 2*(thigh + shank) must equal {self.total_length_m} m, got {total:.6f} m")


DEFAULT_SPEC = Biped10Spec()

JOINT_RANGE_RAD = tuple((0.0, math.pi / 2) if "knee" in name else (-math.pi / 2, math.pi / 2)
                        for name in JOINT_NAMES)


def lengths_from_leg(thigh_m: float, shank_m: float, spec: Biped10Spec = DEFAULT_SPEC):
    """Upper-body length that keeps the total constant for the given leg links, in metres."""
    return (spec.total_length_m - 2 * (thigh_m + shank_m), thigh_m, shank_m)


def rod_inertia(mass_kg, length_m, radius_m):
    """Principal inertia (Ixx, Iyy, Izz) of a solid cylinder about its centre, axis along z."""
    transverse = mass_kg * (3 * radius_m**2 + length_m**2) / 12
    return transverse, transverse, mass_kg * radius_m**2 / 2


def _fmt(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def _link(name: str, length: float, radius: float, density: float, direction: int,
          rgba: str, axis_rotation: str = "") -> str:
    """Inertial and capsule geom of a straight link from the body origin along +-z (or y)."""
    mass = density * length
    inertia = rod_inertia(mass, length, radius)
    centre = direction * length / 2
    if axis_rotation == "y":  # the pelvis lies along y: swap the roles of y and z
        quat = "0.7071067811865476 0.7071067811865476 0 0"
        inertia = (inertia[0], inertia[2], inertia[1])
        return (f'<inertial pos="0 0 0" mass="{mass:.12g}" diaginertia="{_fmt(inertia)}"/>\n'
                f'<geom name="{name}" type="capsule" size="{radius:.12g} {length / 2:.12g}" '
                f'quat="{quat}" rgba="{rgba}"/>')
    return (f'<inertial pos="0 0 {centre:.12g}" mass="{mass:.12g}" diaginertia="{_fmt(inertia)}"/>\n'
            f'<geom name="{name}" type="capsule" size="{radius:.12g} {length / 2:.12g}" '
            f'pos="0 0 {centre:.12g}" rgba="{rgba}"/>')


def _leg(side: str, lengths, spec: Biped10Spec) -> str:
    _, thigh, shank = lengths
    y = spec.pelvis_width_m / 2 * (1 if side == "l" else -1)
    r, rho = spec.leg_radius_m, spec.leg_density_kg_per_m
    leg_rgba, foot_rgba = ("0.2 0.45 0.8 1", "0.15 0.3 0.6 1") if side == "l" else (
        "0.8 0.35 0.2 1", "0.6 0.25 0.15 1")
    rng = dict(zip(JOINT_NAMES, JOINT_RANGE_RAD))

    def joint(name: str, axis: str) -> str:
        lo, hi = rng[f"{side}_{name}"]
        return (f'<joint name="{side}_{name}" type="hinge" axis="{axis}" '
                f'range="{lo:.12g} {hi:.12g}"/>')

    # Foot plate: box for looks and mass, corner spheres for contact.
    t, s = spec.foot_thickness_m, spec.contact_sphere_radius_m
    x_back, x_front = -spec.foot_heel_m, spec.foot_length_m - spec.foot_heel_m
    half_w = spec.foot_width_m / 2 - s
    plate_z = -t / 2
    centre_x = (x_back + x_front) / 2
    foot_inertia = (
        spec.foot_mass_kg * (spec.foot_width_m**2 + t**2) / 12,
        spec.foot_mass_kg * (spec.foot_length_m**2 + t**2) / 12,
        spec.foot_mass_kg * (spec.foot_length_m**2 + spec.foot_width_m**2) / 12,
    )
    corners = foot_corner_spheres(side, x_back=x_back, x_front=x_front, half_width=half_w,
                                  depth=t, radius=s, friction=spec.floor_friction,
                                  timeconst_s=spec.contact_timeconst_s, rgba=foot_rgba)
    foot = f"""
<body name="{side}_foot" pos="0 0 {-spec.ankle_link_m:.12g}">
{joint("ankle_roll", "1 0 0")}
<inertial pos="{centre_x:.12g} 0 {plate_z:.12g}" mass="{spec.foot_mass_kg:.12g}" diaginertia="{_fmt(foot_inertia)}"/>
<geom name="{side}_foot_plate" type="box" size="{spec.foot_length_m / 2:.12g} {spec.foot_width_m / 2:.12g} {t / 2:.12g}" pos="{centre_x:.12g} 0 {plate_z:.12g}" rgba="{foot_rgba}"/>
{corners}
<site name="{side}_sole" type="box" group="4" size="{spec.foot_length_m / 2 + 0.01:.12g} {spec.foot_width_m / 2 + 0.01:.12g} 0.02" pos="{centre_x:.12g} 0 {-t:.12g}"/>
</body>"""
    return f"""
<body name="{side}_hip" pos="0 {y:.12g} 0">
{joint("hip_roll", "1 0 0")}
{_link(f"{side}_hip", spec.hip_link_m, r, rho, -1, leg_rgba)}
<body name="{side}_thigh" pos="0 0 {-spec.hip_link_m:.12g}">
{joint("hip_pitch", "0 1 0")}
{_link(f"{side}_thigh", thigh, r, rho, -1, leg_rgba)}
<body name="{side}_shank" pos="0 0 {-thigh:.12g}">
{joint("knee", "0 1 0")}
{_link(f"{side}_shank", shank, r, rho, -1, leg_rgba)}
<body name="{side}_ankle" pos="0 0 {-shank:.12g}">
{joint("ankle_pitch", "0 1 0")}
{_link(f"{side}_ankle", spec.ankle_link_m, r, rho, -1, leg_rgba)}
{foot}
</body>
</body>
</body>
</body>"""


def standing_height_m(lengths, spec: Biped10Spec = DEFAULT_SPEC) -> float:
    """Height of the pelvis above the floor when the legs are straight and the spheres touch."""
    _, thigh, shank = lengths
    return (spec.hip_link_m + thigh + shank + spec.ankle_link_m + spec.foot_thickness_m
            + spec.contact_sphere_radius_m)


def mjcf(lengths=None, spec: Biped10Spec = DEFAULT_SPEC, *, timestep_s: float = 0.001,
         integrator: str = "Euler", rough_floor_m: float = 0.0, name: str = "biped10") -> str:
    """MJCF text of the biped with the given (upper_body, thigh, shank) lengths in metres.

    The robot stands with straight legs and its foot spheres touching the floor; this is the
    model's `qpos0`. Actuators are plain motors whose control is the joint torque in N*m,
    limited to the torque limit: the PD law runs in the controller, not in MuJoCo. With
    `rough_floor_m` > 0 the floor it collides with is the rough floor of `pinojax.engine.floor`
    (flat until an episode sets its elevation) instead of the plane.
    """
    lengths = spec.nominal_lengths_m if lengths is None else tuple(float(v) for v in lengths)
    spec.validate_lengths(lengths)
    upper = lengths[0]
    lim = spec.torque_limit_nm
    limits = dict.fromkeys(JOINT_NAMES, lim)
    rho_u, r_u = spec.upper_density_kg_per_m, spec.upper_radius_m
    header = scene_header(name, spec, timestep_s=timestep_s, integrator=integrator,
                          rough_floor_m=rough_floor_m)
    return f"""{header}
<body name="pelvis" pos="0 0 {standing_height_m(lengths, spec):.12g}">
<freejoint name="root"/>
{_link("pelvis", spec.pelvis_width_m, r_u, rho_u, 0, "0.3 0.3 0.3 1", axis_rotation="y")}
<body name="upper_body" pos="0 0 0">
{_link("upper_body", upper, r_u, rho_u, +1, "0.85 0.85 0.8 1")}
<site name="head" pos="0 0 {upper:.12g}" size="0.01"/>
</body>
{_leg("l", lengths, spec)}
{_leg("r", lengths, spec)}
</body>
{scene_footer(limits)}"""
