<mujoco model="pino26">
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
    <body name="pelvis" pos="0 0 0.349">
      <freejoint name="root" />
      <inertial pos="0 0 0.01" mass="0.45" diaginertia="0.000375 0.000375 0.000375" />
      <geom name="pelvis" type="capsule" size="0.02 0.05" quat="0.7071067811865476 0.7071067811865476 0 0" rgba="0.3 0.3 0.3 1" />
      <body name="waist" pos="0 0 0.03">
        <joint name="waist_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
        <joint name="waist_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" damping="10" />
        <inertial pos="0 0 0.04" mass="1.35" diaginertia="0.001935 0.001935 0.00243" />
        <geom name="torso" type="capsule" size="0.06 0.04" pos="0 0 0.04" rgba="0.85 0.85 0.8 1" />
        <body name="l_shoulder" pos="0 0.11 0.18">
          <joint name="l_shoulder_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" damping="10" />
          <joint name="l_shoulder_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" damping="10" />
          <joint name="l_shoulder_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
          <inertial pos="0 0 -0.05" mass="0.16" diaginertia="0.000142333333333 0.000142333333333 1.8e-05" />
          <geom name="l_upper_arm" type="capsule" size="0.015 0.05" pos="0 0 -0.05" rgba="0.85 0.85 0.8 1" />
          <body name="l_forearm" pos="0 0 -0.1">
            <joint name="l_elbow" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" damping="10" />
            <joint name="l_wrist_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
            <inertial pos="0 0 -0.055" mass="0.1" diaginertia="0.000106458333333 0.000106458333333 1.125e-05" />
            <geom name="l_forearm" type="capsule" size="0.015 0.055" pos="0 0 -0.055" rgba="0.85 0.85 0.8 1" />
          </body>
        </body>
        <body name="r_shoulder" pos="0 -0.11 0.18">
          <joint name="r_shoulder_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" damping="10" />
          <joint name="r_shoulder_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" damping="10" />
          <joint name="r_shoulder_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
          <inertial pos="0 0 -0.05" mass="0.16" diaginertia="0.000142333333333 0.000142333333333 1.8e-05" />
          <geom name="r_upper_arm" type="capsule" size="0.015 0.05" pos="0 0 -0.05" rgba="0.85 0.85 0.8 1" />
          <body name="r_forearm" pos="0 0 -0.1">
            <joint name="r_elbow" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" damping="10" />
            <joint name="r_wrist_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
            <inertial pos="0 0 -0.055" mass="0.1" diaginertia="0.000106458333333 0.000106458333333 1.125e-05" />
            <geom name="r_forearm" type="capsule" size="0.015 0.055" pos="0 0 -0.055" rgba="0.85 0.85 0.8 1" />
          </body>
        </body>
        <body name="neck" pos="0 0 0.2">
          <joint name="neck_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
          <joint name="neck_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" damping="10" />
          <body name="head" pos="0 0 0.085">
            <inertial pos="0 0 0" mass="0.25" diaginertia="0.0003025 0.0003025 0.0003025" />
            <geom name="head" type="sphere" size="0.055" rgba="0.95 0.95 0.95 1" />
          </body>
        </body>
      </body>
      <body name="l_hip_yaw" pos="0 0.05 0">
        <joint name="l_hip_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
        <inertial pos="0 0 -0.01" mass="0.08" diaginertia="5.33333333333e-06 5.33333333333e-06 5.33333333333e-06" />
        <body name="l_hip_roll" pos="0 0 -0.02">
          <joint name="l_hip_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
          <inertial pos="0 0 -0.01" mass="0.08" diaginertia="5.33333333333e-06 5.33333333333e-06 5.33333333333e-06" />
          <body name="l_thigh" pos="0 0 -0.02">
            <joint name="l_hip_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
            <inertial pos="0 0 -0.07" mass="0.3" diaginertia="0.00052 0.00052 6e-05" />
            <geom name="l_thigh" type="capsule" size="0.02 0.07" pos="0 0 -0.07" rgba="0.2 0.45 0.8 1" />
            <body name="l_shank" pos="0 0 -0.14">
              <joint name="l_knee" type="hinge" axis="0 1 0" range="0 1.57079632679" />
              <inertial pos="0 0 -0.07" mass="0.25" diaginertia="0.000433333333333 0.000433333333333 5e-05" />
              <geom name="l_shank" type="capsule" size="0.02 0.07" pos="0 0 -0.07" rgba="0.2 0.45 0.8 1" />
              <body name="l_ankle" pos="0 0 -0.14">
                <joint name="l_ankle_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
                <inertial pos="0 0 -0.01" mass="0.08" diaginertia="5.33333333333e-06 5.33333333333e-06 5.33333333333e-06" />
                <body name="l_foot" pos="0 0 -0.02">
                  <joint name="l_ankle_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
                  <inertial pos="0.02 0 -0.003" mass="0.12" diaginertia="4.261e-05 0.00012136 0.00016325" />
                  <geom name="l_foot_plate" type="box" size="0.055 0.0325 0.003" pos="0.02 0 -0.003" rgba="0.2 0.45 0.8 1" />
                  <geom name="l_foot_c0" type="sphere" size="0.003" pos="-0.032 0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.2 0.45 0.8 1" />
                  <geom name="l_foot_c1" type="sphere" size="0.003" pos="-0.032 -0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.2 0.45 0.8 1" />
                  <geom name="l_foot_c2" type="sphere" size="0.003" pos="0.072 0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.2 0.45 0.8 1" />
                  <geom name="l_foot_c3" type="sphere" size="0.003" pos="0.072 -0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.2 0.45 0.8 1" />
                  <site name="l_sole" type="box" group="4" size="0.065 0.0425 0.02" pos="0.02 0 -0.006" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_yaw" pos="0 -0.05 0">
        <joint name="r_hip_yaw" type="hinge" axis="0 0 1" range="-1.57079632679 1.57079632679" damping="10" />
        <inertial pos="0 0 -0.01" mass="0.08" diaginertia="5.33333333333e-06 5.33333333333e-06 5.33333333333e-06" />
        <body name="r_hip_roll" pos="0 0 -0.02">
          <joint name="r_hip_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
          <inertial pos="0 0 -0.01" mass="0.08" diaginertia="5.33333333333e-06 5.33333333333e-06 5.33333333333e-06" />
          <body name="r_thigh" pos="0 0 -0.02">
            <joint name="r_hip_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
            <inertial pos="0 0 -0.07" mass="0.3" diaginertia="0.00052 0.00052 6e-05" />
            <geom name="r_thigh" type="capsule" size="0.02 0.07" pos="0 0 -0.07" rgba="0.8 0.35 0.2 1" />
            <body name="r_shank" pos="0 0 -0.14">
              <joint name="r_knee" type="hinge" axis="0 1 0" range="0 1.57079632679" />
              <inertial pos="0 0 -0.07" mass="0.25" diaginertia="0.000433333333333 0.000433333333333 5e-05" />
              <geom name="r_shank" type="capsule" size="0.02 0.07" pos="0 0 -0.07" rgba="0.8 0.35 0.2 1" />
              <body name="r_ankle" pos="0 0 -0.14">
                <joint name="r_ankle_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679" />
                <inertial pos="0 0 -0.01" mass="0.08" diaginertia="5.33333333333e-06 5.33333333333e-06 5.33333333333e-06" />
                <body name="r_foot" pos="0 0 -0.02">
                  <joint name="r_ankle_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679" />
                  <inertial pos="0.02 0 -0.003" mass="0.12" diaginertia="4.261e-05 0.00012136 0.00016325" />
                  <geom name="r_foot_plate" type="box" size="0.055 0.0325 0.003" pos="0.02 0 -0.003" rgba="0.8 0.35 0.2 1" />
                  <geom name="r_foot_c0" type="sphere" size="0.003" pos="-0.032 0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.8 0.35 0.2 1" />
                  <geom name="r_foot_c1" type="sphere" size="0.003" pos="-0.032 -0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.8 0.35 0.2 1" />
                  <geom name="r_foot_c2" type="sphere" size="0.003" pos="0.072 0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.8 0.35 0.2 1" />
                  <geom name="r_foot_c3" type="sphere" size="0.003" pos="0.072 -0.0295 -0.006" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.8 0.35 0.2 1" />
                  <site name="r_sole" type="box" group="4" size="0.065 0.0425 0.02" pos="0.02 0 -0.006" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="l_hip_yaw" joint="l_hip_yaw" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_hip_roll" joint="l_hip_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_hip_pitch" joint="l_hip_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_knee" joint="l_knee" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_ankle_pitch" joint="l_ankle_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_ankle_roll" joint="l_ankle_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_hip_yaw" joint="r_hip_yaw" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_hip_roll" joint="r_hip_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_hip_pitch" joint="r_hip_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_knee" joint="r_knee" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_ankle_pitch" joint="r_ankle_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="r_ankle_roll" joint="r_ankle_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="l_shoulder_pitch" joint="l_shoulder_pitch" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="l_shoulder_roll" joint="l_shoulder_roll" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="l_shoulder_yaw" joint="l_shoulder_yaw" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="l_elbow" joint="l_elbow" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="l_wrist_yaw" joint="l_wrist_yaw" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="r_shoulder_pitch" joint="r_shoulder_pitch" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="r_shoulder_roll" joint="r_shoulder_roll" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="r_shoulder_yaw" joint="r_shoulder_yaw" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="r_elbow" joint="r_elbow" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="r_wrist_yaw" joint="r_wrist_yaw" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="waist_yaw" joint="waist_yaw" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="waist_pitch" joint="waist_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942" />
    <motor name="neck_yaw" joint="neck_yaw" gear="1" ctrllimited="true" ctrlrange="-1 1" />
    <motor name="neck_pitch" joint="neck_pitch" gear="1" ctrllimited="true" ctrlrange="-1 1" />
  </actuator>
  <sensor>
    <touch name="l_touch" site="l_sole" />
    <touch name="r_touch" site="r_sole" />
  </sensor>
  <custom>
    <numeric name="pinojax/sim/timestep_s" data="0.001" />
    <text name="pinojax/sim/integrator" data="euler" />
    <numeric name="pinojax/sim/episode_s" data="10.0" />
    <numeric name="pinojax/sim/control_every" data="1.0" />
    <numeric name="pinojax/sim/chunk_s" data="0.05" />
    <numeric name="pinojax/sim/solver_iterations" data="1.0" />
    <numeric name="pinojax/sim/line_search_iterations" data="4.0" />
    <numeric name="pinojax/sim/stall_time_s" data="2.5" />
    <numeric name="pinojax/sim/stall_distance_m" data="0.01" />
    <numeric name="pinojax/sim/fall_clearance_m" data="0.001" />
    <numeric name="pinojax/sim/initial_penetration_m" data="0.0003" />
    <numeric name="pinojax/sim/max_speed" data="1000.0" />
    <numeric name="pinojax/sim/upright_tilt_deg" data="30.0" />
    <numeric name="pinojax/sim/upright_height_fraction" data="0.75" />
    <numeric name="pinojax/sim/step_clearance_m" data="0.005" />
    <numeric name="pinojax/sim/touchdown_height_m" data="0.001" />
    <numeric name="pinojax/sim/walk_min_steps" data="4.0" />
    <numeric name="pinojax/sim/walk_min_speed_m_s" data="0.05" />
    <numeric name="pinojax/sim/push_max_m_s" data="0.1" />
    <numeric name="pinojax/sim/push_earliest_fraction" data="0.3" />
    <numeric name="pinojax/sim/push_latest_fraction" data="0.8" />
    <numeric name="pinojax/sim/friction_scale_min" data="0.5" />
    <numeric name="pinojax/sim/friction_scale_max" data="1.5" />
    <numeric name="pinojax/sim/episodes_per_genome" data="4.0" />
    <numeric name="pinojax/sim/walk_pace_m_s" data="0.15" />
    <numeric name="pinojax/sim/walk_step_credit_s" data="1.0" />
    <numeric name="pinojax/sim/compaction" data="1.0" />
  </custom>
</mujoco>
