"""Robots: an MJCF generator, a parameter table, a joint map and a morphology edit, by name.

A robot knows nothing of evolution. `get(name)` returns its `Robot` description; `Layout`
holds the static indices into its compiled model that the rollout needs. The robot owns its
morphology edit (which fields its lengths move); `pinojax.engine.morphology` applies any robot's edit.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Any, Callable

import mujoco
import numpy as np

from pinojax.engine import floor
from pinojax.robots import biped10, biped10_edit, pino


@dataclasses.dataclass(frozen=True)
class Robot:
    """A robot family: its MJCF as a function of its evolvable lengths, and its fixed parts."""

    name: str
    mjcf: Callable[..., str]
    spec: object
    length_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    joint_range_rad: tuple[tuple[float, float], ...]
    fall_geoms: tuple[str, ...]
    """Geoms (capsules) that end the episode when they touch the floor."""
    foot_geoms: tuple[tuple[str, ...], ...]
    """Per foot, the spheres that touch the floor."""
    foot_sensors: tuple[str, ...]
    """Per foot, a touch sensor [N]."""
    upper_body: str
    root_body: str
    morphology_index: Callable[[mujoco.MjModel], Any]
    """nominal model -> the static indices its morphology edit needs."""
    edit_geometry: Callable[..., dict]
    """(mjx model, index, lengths [m], spec) -> {model field: edited array} of one genome."""

    def edit_fields(self, model, index, lengths) -> dict:
        """The fields of `model` that this robot's `lengths` [m] change (one genome)."""
        return self.edit_geometry(model, index, lengths, self.spec)

    def compile(self, lengths=None, **mjcf_options) -> mujoco.MjModel:
        """Native model of this robot with the given lengths [m] (nominal if None)."""
        return mujoco.MjModel.from_xml_string(self.mjcf(lengths, self.spec, **mjcf_options))

    def digest(self) -> str:
        """SHA-256 (hex) of the nominal MJCF, which the parameter table and the MJCF generator
        make: a run's checkpoints carry it, so one of another body under the same name is
        refused on resume. (A change of the morphology edit alone is not seen.)"""
        return hashlib.sha256(self.mjcf(None, self.spec).encode()).hexdigest()

    def fingerprint(self) -> dict:
        """What identifies this robot in a problem's fingerprint: its name and `digest`."""
        return {"robot": self.name, "robot_mjcf_sha256": self.digest()}


BIPED10 = Robot(
    name="biped10",
    mjcf=biped10.mjcf,
    spec=biped10.DEFAULT_SPEC,
    length_names=biped10.LENGTH_NAMES,
    joint_names=biped10.JOINT_NAMES,
    joint_range_rad=biped10.JOINT_RANGE_RAD,
    fall_geoms=("pelvis", "upper_body", "l_hip", "l_thigh", "l_shank", "r_hip", "r_thigh",
                "r_shank"),
    foot_geoms=tuple(tuple(f"{side}_foot_c{i}" for i in range(4)) for side in "lr"),
    foot_sensors=("l_touch", "r_touch"),
    upper_body="upper_body",
    root_body="pelvis",
    morphology_index=biped10_edit.MorphologyIndex.from_model,
    edit_geometry=biped10_edit.edit_geometry,
)

PINO26 = Robot(
    name="pino26",
    mjcf=pino.mjcf,
    spec=pino.DEFAULT_SPEC,
    length_names=(),
    joint_names=pino.JOINT_NAMES,
    joint_range_rad=pino.JOINT_RANGE_RAD,
    fall_geoms=pino.FALL_GEOMS,
    foot_geoms=tuple(tuple(f"{side}_foot_c{i}" for i in range(4)) for side in "lr"),
    foot_sensors=("l_touch", "r_touch"),
    upper_body="head",  # its tilt is eq. 2's neck angle
    root_body="pelvis",
    morphology_index=lambda mj_model: None,
    edit_geometry=lambda model, index, lengths, spec: {},  # a fixed body
)

REGISTRY = {BIPED10.name: BIPED10, PINO26.name: PINO26}


def get(name: str) -> Robot:
    """The registered robot called `name`; a one-line ValueError naming the choices otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; choose one of {', '.join(REGISTRY)}") from None


@dataclasses.dataclass(frozen=True, eq=False)
class Layout:
    """Static indices of a compiled robot model (numpy, never traced)."""

    joint_qpos: np.ndarray      # (J,) qpos addresses of the actuated joints
    joint_dof: np.ndarray       # (J,) qvel addresses
    joint_low: np.ndarray       # (J,) [rad]
    joint_high: np.ndarray      # (J,) [rad]
    fall_geoms: np.ndarray      # (F,) capsule geom ids
    foot_geoms: np.ndarray      # (2, S) sphere geom ids
    foot_sensor_adr: np.ndarray  # (2,) sensordata addresses
    upper_body: int
    root_body: int
    root_qpos: int              # address of the free joint's position
    root_dof: int
    floor: floor.Grid | None = None  # the rough floor (`pinojax.engine.floor`), None: the plane

    @staticmethod
    def from_model(robot: Robot, mj_model: mujoco.MjModel) -> "Layout":
        def ids(kind, names):
            return np.array([mujoco.mj_name2id(mj_model, kind, n) for n in names], dtype=np.int32)

        joints = ids(mujoco.mjtObj.mjOBJ_JOINT, robot.joint_names)
        sensors = ids(mujoco.mjtObj.mjOBJ_SENSOR, robot.foot_sensors)
        root = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, robot.root_body)
        root_joint = mj_model.body_jntadr[root]
        return Layout(
            joint_qpos=mj_model.jnt_qposadr[joints].astype(np.int32),
            joint_dof=mj_model.jnt_dofadr[joints].astype(np.int32),
            joint_low=mj_model.jnt_range[joints, 0].copy(),
            joint_high=mj_model.jnt_range[joints, 1].copy(),
            fall_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, robot.fall_geoms),
            foot_geoms=np.stack([ids(mujoco.mjtObj.mjOBJ_GEOM, f) for f in robot.foot_geoms]),
            foot_sensor_adr=mj_model.sensor_adr[sensors].astype(np.int32),
            upper_body=mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, robot.upper_body),
            root_body=root,
            root_qpos=int(mj_model.jnt_qposadr[root_joint]),
            root_dof=int(mj_model.jnt_dofadr[root_joint]),
            floor=floor.Grid.from_model(mj_model),
        )
