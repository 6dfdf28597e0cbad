<mujoco model="biped10_evolved">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.001" integrator="Euler" cone="pyramidal" iterations="1" ls_iterations="4" />
  <default>
    <joint armature="0.002" damping="0.01" limited="true" />
    <geom contype="0" conaffinity="0" condim="3" />
  </default>
  <visual>
    <global offwidth="1280" offheight="720" />
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="0.35 0.45 0.6" width="256" height="256" />
    <texture name="grid" type="2d" builtin="checker" rgb1="0.9 0.9 0.9" rgb2="0.75 0.75 0.75" width="300" height="300" />
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05" />
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" />
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="2" friction="1.5 0.005 0.0001" solref="0.005 1" />
    <body name="pelvis" pos="0 0 0.413903049707">
      <freejoint name="root" />
      <inertial pos="0 0 0" mass="0.4557" diaginertia="0.00042532 9.114e-05 0.00042532" />
      <geom name="pelvis" type="capsule" size="0.02 0.05" quat="0.7071067811865476 0.7071067811865476 0 0" rgba="0.3 0.3 0.3 1" />
      <body name="upper_body" pos="0 0 0">
        <inertial pos="0 0 0.171096950769" mass="1.55937760931" diaginertia="0.0153724310506 0.0153724310506 0.000311875521863" />
        <geom name="upper_body" type="capsule" size="0.02 0.171096950769" pos="0 0 0.171096950769" rgba="0.85 0.85 0.8 1" />
        <site name="head" pos="0 0 0.342193901539" size="0.01" />
      </body>
      <body name="l_hip" pos="0 0.05 0">
        <joint name="l_hip_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
        <inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07" />
        <geom name="l_hip" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.2 0.45 0.8 1" />
        <body name="l_thigh" pos="0 0 -0.02">
          <joint name="l_hip_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
          <inertial pos="0 0 -0.0848912894726" mass="0.0533117297888" diaginertia="0.000129397004877 0.000129397004877 2.66558648944e-06" />
          <geom name="l_thigh" type="capsule" size="0.01 0.0848912894726" pos="0 0 -0.0848912894726" rgba="0.2 0.45 0.8 1" />
          <body name="l_shank" pos="0 0 -0.169782578945">
            <joint name="l_knee" type="hinge" axis="0 1 0" range="0 1.57079632679" />
            <inertial pos="0 0 -0.0980602353811" mass="0.0615818278193" diaginertia="0.000198925926085 0.000198925926085 3.07909139097e-06" />
            <geom name="l_shank" type="capsule" size="0.01 0.0980602353811" pos="0 0 -0.0980602353811" rgba="0.2 0.45 0.8 1" />
            <body name="l_ankle" pos="0 0 -0.196120470762">
              <joint name="l_ankle_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
              <inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07" />
              <geom name="l_ankle" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.2 0.45 0.8 1" />
              <body name="l_foot" pos="0 0 -0.02">
                <joint name="l_ankle_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
                <inertial pos="0.02 0 -0.0025" mass="0.05" diaginertia="1.51041666667e-05 4.17708333333e-05 5.66666666667e-05" />
                <geom name="l_foot_plate" type="box" size="0.05 0.03 0.0025" pos="0.02 0 -0.0025" rgba="0.15 0.3 0.6 1" />
                <geom name="l_foot_c0" type="sphere" size="0.003" pos="-0.027 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1" />
                <geom name="l_foot_c1" type="sphere" size="0.003" pos="-0.027 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1" />
                <geom name="l_foot_c2" type="sphere" size="0.003" pos="0.067 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1" />
                <geom name="l_foot_c3" type="sphere" size="0.003" pos="0.067 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1" />
                <site name="l_sole" type="box" group="4" size="0.06 0.04 0.02" pos="0.02 0 -0.005" />
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip" pos="0 -0.05 0">
        <joint name="r_hip_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
        <inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07" />
        <geom name="r_hip" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.8 0.35 0.2 1" />
        <body name="r_thigh" pos="0 0 -0.02">
          <joint name="r_hip_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
          <inertial pos="0 0 -0.0848912894726" mass="0.0533117297888" diaginertia="0.000129397004877 0.000129397004877 2.66558648944e-06" />
          <geom name="r_thigh" type="capsule" size="0.01 0.0848912894726" pos="0 0 -0.0848912894726" rgba="0.8 0.35 0.2 1" />
          <body name="r_shank" pos="0 0 -0.169782578945">
            <joint name="r_knee" type="hinge" axis="0 1 0" range="0 1.57079632679" />
            <inertial pos="0 0 -0.0980602353811" mass="0.0615818278193" diaginertia="0.000198925926085 0.000198925926085 3.07909139097e-06" />
            <geom name="r_shank" type="capsule" size="0.01 0.0980602353811" pos="0 0 -0.0980602353811" rgba="0.8 0.35 0.2 1" />
            <body name="r_ankle" pos="0 0 -0.196120470762">
              <joint name="r_ankle_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
              <inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07" />
              <geom name="r_ankle" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.8 0.35 0.2 1" />
              <body name="r_foot" pos="0 0 -0.02">
                <joint name="r_ankle_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
                <inertial pos="0.02 0 -0.0025" mass="0.05" diaginertia="1.51041666667e-05 4.17708333333e-05 5.66666666667e-05" />
                <geom name="r_foot_plate" type="box" size="0.05 0.03 0.0025" pos="0.02 0 -0.0025" rgba="0.6 0.25 0.15 1" />
                <geom name="r_foot_c0" type="sphere" size="0.003" pos="-0.027 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1" />
                <geom name="r_foot_c1" type="sphere" size="0.003" pos="-0.027 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1" />
                <geom name="r_foot_c2" type="sphere" size="0.003" pos="0.067 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1" />
                <geom name="r_foot_c3" type="sphere" size="0.003" pos="0.067 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1" />
                <site name="r_sole" type="box" group="4" size="0.06 0.04 0.02" pos="0.02 0 -0.005" />
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="l_hip_roll" joint="l_hip_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_hip_pitch" joint="l_hip_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_knee" joint="l_knee" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_ankle_pitch" joint="l_ankle_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_ankle_roll" joint="l_ankle_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_hip_roll" joint="r_hip_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_hip_pitch" joint="r_hip_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_knee" joint="r_knee" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_ankle_pitch" joint="r_ankle_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_ankle_roll" joint="r_ankle_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
  </actuator>
  <sensor>
    <touch name="l_touch" site="l_sole" />
    <touch name="r_touch" site="r_sole" />
  </sensor>
  <custom>
    <numeric name="pinojax/sim/timestep_s" data="0.001" />
    <text name="pinojax/sim/integrator" data="euler" />
    <numeric name="pinojax/sim/episode_s" data="5.0" />
    <numeric name="pinojax/sim/control_every" data="1.0" />
    <numeric name="pinojax/sim/chunk_s" data="0.05" />
    <numeric name="pinojax/sim/solver_iterations" data="1.0" />
    <numeric name="pinojax/sim/line_search_iterations" data="4.0" />
    <numeric name="pinojax/sim/stall_time_s" data="0.5" />
    <numeric name="pinojax/sim/stall_distance_m" data="0.01" />
    <numeric name="pinojax/sim/fall_clearance_m" data="0.001" />
    <numeric name="pinojax/sim/initial_penetration_m" data="0.0003" />
    <numeric name="pinojax/sim/max_speed" data="1000.0" />
    <numeric name="pinojax/sim/upright_tilt_deg" data="30.0" />
    <numeric name="pinojax/sim/upright_height_fraction" data="0.75" />
    <numeric name="pinojax/sim/step_clearance_m" data="0.005" />
    <numeric name="pinojax/sim/touchdown_height_m" data="0.001" />
    <numeric name="pinojax/sim/walk_min_steps" data="4.0" />
    <numeric name="pinojax/sim/walk_min_speed_m_s" data="0.02" />
    <numeric name="pinojax/sim/push_max_m_s" data="0.04" />
    <numeric name="pinojax/sim/push_earliest_fraction" data="0.3" />
    <numeric name="pinojax/sim/push_latest_fraction" data="0.8" />
    <numeric name="pinojax/sim/friction_scale_min" data="1.0" />
    <numeric name="pinojax/sim/friction_scale_max" data="1.0" />
    <numeric name="pinojax/sim/slope_max_deg" data="0.0" />
    <numeric name="pinojax/sim/mass_scale_max" data="0.0" />
    <numeric name="pinojax/sim/rough_max_m" data="0.0" />
    <numeric name="pinojax/sim/conditions_seed" data="-1.0" />
    <numeric name="pinojax/sim/episodes_per_genome" data="1.0" />
    <numeric name="pinojax/sim/walk_pace_m_s" data="0.1" />
    <numeric name="pinojax/sim/walk_step_credit_s" data="1.0" />
    <numeric name="pinojax/sim/compaction" data="0.0" />
  </custom>
</mujoco>
