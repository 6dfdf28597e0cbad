<mujoco model="biped10_evolved">
<compiler angle="radian" autolimits="true"/>
<option timestep="0.001" integrator="Euler" cone="pyramidal" iterations="1" ls_iterations="4" />
<default>
<joint armature="0.002" damping="0.01" limited="true"/>
<geom contype="0" conaffinity="0" condim="3"/>
</default>
<visual><global offwidth="1280" offheight="720"/></visual>
<asset>
<texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="0.35 0.45 0.6" width="256" height="256"/>
<texture name="grid" type="2d" builtin="checker" rgb1="0.9 0.9 0.9" rgb2="0.75 0.75 0.75" width="300" height="300"/>
<material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>
</asset>
<worldbody>
<light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
<geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="2" friction="1.5 0.005 0.0001" solref="0.005 1"/>
<body name="pelvis" pos="0 0 0.392802230597">
<freejoint name="root"/>
<inertial pos="0 0 0" mass="0.4557" diaginertia="0.00042532 9.114e-05 0.00042532"/>
<geom name="pelvis" type="capsule" size="0.02 0.05" quat="0.7071067811865476 0.7071067811865476 0 0" rgba="0.3 0.3 0.3 1"/>
<body name="upper_body" pos="0 0 0">
<inertial pos="0 0 0.19219776988" mass="1.75169047469" diaginertia="0.0217443076851 0.0217443076851 0.000350338094938"/>
<geom name="upper_body" type="capsule" size="0.02 0.19219776988" pos="0 0 0.19219776988" rgba="0.85 0.85 0.8 1"/>
<site name="head" pos="0 0 0.384395539761" size="0.01"/>
</body>

<body name="l_hip" pos="0 0.05 0">
<joint name="l_hip_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07"/>
<geom name="l_hip" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.2 0.45 0.8 1"/>
<body name="l_thigh" pos="0 0 -0.02">
<joint name="l_hip_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0 0 -0.0805799514055" mass="0.0506042094827" diaginertia="0.00011079165133 0.00011079165133 2.53021047413e-06"/>
<geom name="l_thigh" type="capsule" size="0.01 0.0805799514055" pos="0 0 -0.0805799514055" rgba="0.2 0.45 0.8 1"/>
<body name="l_shank" pos="0 0 -0.161159902811">
<joint name="l_knee" type="hinge" axis="0 1 0" range="0 1.57079632679"/>
<inertial pos="0 0 -0.0918211638927" mass="0.0576636909246" diaginertia="0.000163498209541 0.000163498209541 2.88318454623e-06"/>
<geom name="l_shank" type="capsule" size="0.01 0.0918211638927" pos="0 0 -0.0918211638927" rgba="0.2 0.45 0.8 1"/>
<body name="l_ankle" pos="0 0 -0.183642327785">
<joint name="l_ankle_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07"/>
<geom name="l_ankle" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.2 0.45 0.8 1"/>

<body name="l_foot" pos="0 0 -0.02">
<joint name="l_ankle_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0.02 0 -0.0025" mass="0.05" diaginertia="1.51041666667e-05 4.17708333333e-05 5.66666666667e-05"/>
<geom name="l_foot_plate" type="box" size="0.05 0.03 0.0025" pos="0.02 0 -0.0025" rgba="0.15 0.3 0.6 1"/>
<geom name="l_foot_c0" type="sphere" size="0.003" pos="-0.027 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1"/>
<geom name="l_foot_c1" type="sphere" size="0.003" pos="-0.027 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1"/>
<geom name="l_foot_c2" type="sphere" size="0.003" pos="0.067 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1"/>
<geom name="l_foot_c3" type="sphere" size="0.003" pos="0.067 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.15 0.3 0.6 1"/>
<site name="l_sole" type="box" group="4" size="0.06 0.04 0.02" pos="0.02 0 -0.005"/>
</body>
</body>
</body>
</body>
</body>

<body name="r_hip" pos="0 -0.05 0">
<joint name="r_hip_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07"/>
<geom name="r_hip" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.8 0.35 0.2 1"/>
<body name="r_thigh" pos="0 0 -0.02">
<joint name="r_hip_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0 0 -0.0805799514055" mass="0.0506042094827" diaginertia="0.00011079165133 0.00011079165133 2.53021047413e-06"/>
<geom name="r_thigh" type="capsule" size="0.01 0.0805799514055" pos="0 0 -0.0805799514055" rgba="0.8 0.35 0.2 1"/>
<body name="r_shank" pos="0 0 -0.161159902811">
<joint name="r_knee" type="hinge" axis="0 1 0" range="0 1.57079632679"/>
<inertial pos="0 0 -0.0918211638927" mass="0.0576636909246" diaginertia="0.000163498209541 0.000163498209541 2.88318454623e-06"/>
<geom name="r_shank" type="capsule" size="0.01 0.0918211638927" pos="0 0 -0.0918211638927" rgba="0.8 0.35 0.2 1"/>
<body name="r_ankle" pos="0 0 -0.183642327785">
<joint name="r_ankle_pitch" type="hinge" axis="0 1 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0 0 -0.01" mass="0.00628" diaginertia="3.66333333333e-07 3.66333333333e-07 3.14e-07"/>
<geom name="r_ankle" type="capsule" size="0.01 0.01" pos="0 0 -0.01" rgba="0.8 0.35 0.2 1"/>

<body name="r_foot" pos="0 0 -0.02">
<joint name="r_ankle_roll" type="hinge" axis="1 0 0" range="-1.57079632679 1.57079632679"/>
<inertial pos="0.02 0 -0.0025" mass="0.05" diaginertia="1.51041666667e-05 4.17708333333e-05 5.66666666667e-05"/>
<geom name="r_foot_plate" type="box" size="0.05 0.03 0.0025" pos="0.02 0 -0.0025" rgba="0.6 0.25 0.15 1"/>
<geom name="r_foot_c0" type="sphere" size="0.003" pos="-0.027 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1"/>
<geom name="r_foot_c1" type="sphere" size="0.003" pos="-0.027 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1"/>
<geom name="r_foot_c2" type="sphere" size="0.003" pos="0.067 0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1"/>
<geom name="r_foot_c3" type="sphere" size="0.003" pos="0.067 -0.027 -0.005" contype="2" conaffinity="1" friction="1.5 0.005 0.0001" solref="0.005 1" rgba="0.6 0.25 0.15 1"/>
<site name="r_sole" type="box" group="4" size="0.06 0.04 0.02" pos="0.02 0 -0.005"/>
</body>
</body>
</body>
</body>
</body>
</body>
</worldbody>
<actuator>
<motor name="l_hip_roll" joint="l_hip_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="l_hip_pitch" joint="l_hip_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="l_knee" joint="l_knee" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="l_ankle_pitch" joint="l_ankle_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="l_ankle_roll" joint="l_ankle_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="r_hip_roll" joint="r_hip_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="r_hip_pitch" joint="r_hip_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="r_knee" joint="r_knee" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="r_ankle_pitch" joint="r_ankle_pitch" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
<motor name="r_ankle_roll" joint="r_ankle_roll" gear="1" ctrllimited="true" ctrlrange="-2.942 2.942"/>
</actuator>
<sensor>
<touch name="l_touch" site="l_sole"/>
<touch name="r_touch" site="r_sole"/>
</sensor>
</mujoco>
