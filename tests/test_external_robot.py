"""A robot task written outside the package: a two-legged walker on a plane, its leg length and
sinusoid evolved. Subclassing `RobotProblem` gives it the rollout under the conditions, best/
(robot.xml, trajectory.npz), the video, the filmstrip and the C engine's replay.json."""

import dataclasses
import json

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from pinojax import cli, problems
from pinojax.config import GAConfig, RunConfig
from pinojax.control.base import Controller
from pinojax.engine import rollout
from pinojax.engine.sim_config import SimConfig
from pinojax.genome import GenomeLayout, Segment
from pinojax.problems.robot import RobotProblem
from pinojax.robots import Robot, mjcf_parts

pytestmark = pytest.mark.slow  # one run of two generations and its show

SPEC = dataclasses.make_dataclass("Spec", ("armature_kg_m2", "joint_damping_nms", "floor_friction",
                                           "contact_timeconst_s"), frozen=True)(1e-3, .05, 1., 5e-3)
LEG_M = 0.2


def mjcf(lengths, spec, *, timestep_s=0.001, integrator="Euler", rough_floor_m=0.0,
         name="strider"):
    """A capsule torso on two hinged legs, each ending in a foot sphere."""
    leg = LEG_M if lengths is None else float(lengths[0])
    legs = "".join(f"""<body name="{s}_leg" pos="0 {y} 0">
<joint name="{s}_hip" axis="0 1 0" range="-1 1"/>
<inertial pos="0 0 -0.1" mass="0.2" diaginertia="0.001 0.001 0.0002"/>
<geom name="{s}_shin" type="capsule" size="0.015 {leg / 2}" pos="0 0 {-leg / 2}"/>
<geom name="{s}_foot" type="sphere" size="0.02" pos="0 0 {-leg}" contype="2" conaffinity="1"/>
<site name="{s}_sole" pos="0 0 {-leg}" size=".02"/></body>""" for s, y in (("l", .06), ("r", -.06)))
    return (mjcf_parts.scene_header(name, spec, timestep_s=timestep_s, integrator=integrator,
                                    rough_floor_m=rough_floor_m)
            + f"""<body name="torso" pos="0 0 {leg + 0.05}"><freejoint/>
<inertial pos="0 0 0" mass="1" diaginertia="0.004 0.002 0.004"/>
<geom name="torso" type="capsule" fromto="0 -0.08 0 0 0.08 0" size="0.03"/>{legs}</body>"""
            + mjcf_parts.scene_footer({"l_hip": 3.0, "r_hip": 3.0}))


def index(mj_model):  # the geoms and sites a leg length moves
    return {kind: np.array([mujoco.mj_name2id(mj_model, obj, f"{s}_{name}") for s in "lr"])
            for kind, obj, name in (("shin", mujoco.mjtObj.mjOBJ_GEOM, "shin"),
                                    ("foot", mujoco.mjtObj.mjOBJ_GEOM, "foot"),
                                    ("sole", mujoco.mjtObj.mjOBJ_SITE, "sole"))}


def edit_geometry(model, index, lengths, spec):
    """What `mjcf` writes for a leg of `lengths[0]` [m] (the inertias are given, not derived)."""
    leg = lengths[0]
    shin, foot = index["shin"], index["foot"]
    return {"geom_pos": model.geom_pos.at[shin, 2].set(-leg / 2).at[foot, 2].set(-leg),
            "geom_size": model.geom_size.at[shin, 1].set(leg / 2),
            "geom_rbound": model.geom_rbound.at[shin].set(0.015 + leg / 2),
            "geom_aabb": model.geom_aabb.at[shin, 5].set(0.015 + leg / 2),
            "site_pos": model.site_pos.at[index["sole"], 2].set(-leg)}


STRIDER = Robot(name="strider", mjcf=mjcf, spec=SPEC, length_names=("leg",),
                joint_names=("l_hip", "r_hip"), joint_range_rad=((-1, 1), (-1, 1)),
                fall_geoms=("torso",), foot_geoms=(("l_foot",), ("r_foot",)),
                foot_sensors=("l_touch", "r_touch"), upper_body="torso", root_body="torso",
                morphology_index=index, edit_geometry=edit_geometry)
LAYOUT = GenomeLayout((Segment("leg_m", 1, 0.15, 0.25, "m", "leg length"),
                       Segment("amplitude_rad", 1, 0.0, 0.6, "rad", "hip swing"),
                       Segment("frequency_hz", 1, 1.0, 3.0, "Hz", "hip swing frequency")))


def swing(params, state, obs, dt_s):  # the legs swing in antiphase: targets (2,) [rad]
    angle = params["amplitude_rad"] * jnp.sin(2 * jnp.pi * params["frequency_hz"] * obs.time_s)
    return state, jnp.stack([angle, -angle])


@dataclasses.dataclass(frozen=True, eq=False)
class StriderProblem(RobotProblem):
    sim: SimConfig
    objectives: tuple[str, ...] = ("forward",)
    robot: Robot = STRIDER
    name = "strider"
    genome = LAYOUT
    pd_gains = dict(kp=5.0, kd=0.1, torque_limit=3.0)

    def __post_init__(self):
        self._build_robot()
        self._derive(controller=Controller(init=lambda params: jnp.zeros(()), step=swing))

    def lengths(self, genes):
        return LAYOUT.decode(genes)["leg_m"]

    def controller_inputs(self, genes):
        v = LAYOUT.decode(genes)
        zeros = jnp.zeros(2, genes.dtype)
        return ({k: v[k][0] for k in ("amplitude_rad", "frequency_hz")},
                rollout.InitialState(joint_angles_rad=zeros, root_velocity_m_s=zeros))


SIM = SimConfig(episode_s=0.3, push_max_m_s=0.5, push_earliest_fraction=0.1,
                friction_scale_min=0.3, friction_scale_max=0.4)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The strider evolved and shown by the command line: its run folder."""
    config = RunConfig(problem="strider", objectives=("forward",), generations=2, sim=SIM,
                       ga=GAConfig(population_size=4, selection="tournament"))
    problems.register("strider", lambda config: StriderProblem(config.sim, config.objectives),
                      presets=lambda name: {"default": config})
    out = tmp_path_factory.mktemp("strider") / "run"
    try:
        assert cli.main(["coevolve", "--problem", "strider", "--out", str(out),
                         "--no-progress"]) == 0
    finally:
        problems._REGISTRY.pop("strider"), problems._PRESETS.pop("strider")
    return out


def test_best_holds_a_robot_xml_of_its_leg_and_its_trajectory(run):
    best = json.loads((run / "best" / "genome.json").read_text())
    model = mujoco.MjModel.from_xml_path(str(run / "best" / "robot.xml"))
    foot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "l_foot")
    assert model.geom_pos[foot, 2] == pytest.approx(-best["lengths_m"]["leg"])
    trajectory = np.load(run / "best" / "trajectory.npz")
    assert trajectory["qpos"].shape == (300, model.nq) and trajectory["alive"][0]


def test_the_conditions_reach_the_robot(run):
    best = json.loads((run / "best" / "genome.json").read_text())
    assert json.loads((run / "config.json").read_text())["config"]["sim"]["push_max_m_s"] == 0.5
    # Pushed on a slippery floor in evolution, alone on the plain floor in best/
    assert abs(best["evolution_fitness"]["forward"] - best["objectives"]["forward"]) > 1e-6


def test_the_video_and_filmstrip_are_drawn(run):
    assert (run / "videos" / "best.mp4").stat().st_size > 0
    assert (run / "figures" / "filmstrip.png").stat().st_size > 0


def test_the_c_engine_replays_the_mjx_episode(run):
    report = json.loads((run / "best" / "replay.json").read_text())
    assert set(report) == {"mjx", "native", "difference", "settings"}
    assert report["difference"]["same_ending"]
    assert report["difference"]["max_pelvis_gap_episode_m"] < 1e-3
    assert abs(report["difference"]["time_alive_s"]) < 2e-3
