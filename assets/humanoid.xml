<!-- mjvar Humanoid: the Roboschool/PyBullet symmetric humanoid, written for mjvar.
     Segment sizes and joint ranges follow PyBullet's humanoid_symmetric; gear = power 0.41 x
     coefficient (abdomen 100 x3; per leg hip x 100, hip z 100, hip y 300, knee 200; per arm
     75 x3). One control step = 4 substeps. -->
<mujoco model="humanoid">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="1" conaffinity="0" condim="3" friction="0.8 0.1 0.1" density="1000" solimp="0.9 0.95 0.001" solref="0.02 1" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/><global offwidth="1280" offheight="720"/><map znear="0.0001" zfar="0.5"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.15 0.2" width="512" height="512"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="1 1" reflectance="0.1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="256" height="256"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" conaffinity="1" size="2000 2000 0.1" material="grid" friction="1.0 0.1 0.1"/>
    <body name="torso" pos="0 0 1.4">
      <camera name="track" mode="trackcom" pos="0 -5 -0.1" xyaxes="1 0 0 0 0 1"/>
      <freejoint name="root"/>
      <geom name="torso" type="capsule" fromto="0 -0.07 0 0 0.07 0" size="0.07"/>
      <geom name="head" type="sphere" pos="0 0 0.19" size="0.09"/>
      <geom name="uwaist" type="capsule" fromto="-0.01 -0.06 -0.12 -0.01 0.06 -0.12" size="0.06"/>
      <body name="lwaist" pos="-0.01 0 -0.26">
        <joint name="abdomen_z" pos="0 0 0.065" axis="0 0 1" range="-45 45" damping="5" stiffness="20" armature="0.02"/>
        <joint name="abdomen_y" pos="0 0 0.065" axis="0 1 0" range="-75 30" damping="5" stiffness="10" armature="0.02"/>
        <geom name="lwaist" type="capsule" fromto="0 -0.06 0 0 0.06 0" size="0.06"/>
        <body name="pelvis" pos="0 0 -0.165">
          <joint name="abdomen_x" pos="0 0 0.1" axis="1 0 0" range="-35 35" damping="5" stiffness="10" armature="0.02"/>
          <geom name="butt" type="capsule" fromto="-0.02 -0.07 0 -0.02 0.07 0" size="0.09"/>
          <body name="right_thigh" pos="0 -0.1 -0.04">
            <joint name="right_hip_x" axis="1 0 0" range="-25 5" damping="5" stiffness="10" armature="0.01"/>
            <joint name="right_hip_z" axis="0 0 1" range="-60 35" damping="5" stiffness="10" armature="0.01"/>
            <joint name="right_hip_y" axis="0 1 0" range="-110 20" damping="5" stiffness="20" armature="0.008"/>
            <geom name="right_thigh" type="capsule" fromto="0 0 0 0 0.01 -0.34" size="0.06"/>
            <body name="right_shin" pos="0 0.01 -0.403">
              <joint name="right_knee" pos="0 0 0.02" axis="0 -1 0" range="-160 -2" armature="0.006"/>
              <geom name="right_shin" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.049"/>
              <body name="right_foot" pos="0 0 -0.35">
                <geom name="right_foot" type="sphere" pos="0 0 0" size="0.075"/>
              </body>
            </body>
          </body>
          <body name="left_thigh" pos="0 0.1 -0.04">
            <joint name="left_hip_x" axis="-1 0 0" range="-25 5" damping="5" stiffness="10" armature="0.01"/>
            <joint name="left_hip_z" axis="0 0 -1" range="-60 35" damping="5" stiffness="10" armature="0.01"/>
            <joint name="left_hip_y" axis="0 1 0" range="-110 20" damping="5" stiffness="20" armature="0.008"/>
            <geom name="left_thigh" type="capsule" fromto="0 0 0 0 -0.01 -0.34" size="0.06"/>
            <body name="left_shin" pos="0 -0.01 -0.403">
              <joint name="left_knee" pos="0 0 0.02" axis="0 -1 0" range="-160 -2" armature="0.006"/>
              <geom name="left_shin" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.049"/>
              <body name="left_foot" pos="0 0 -0.35">
                <geom name="left_foot" type="sphere" pos="0 0 0" size="0.075"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_upper_arm" pos="0 -0.17 0.06">
        <joint name="right_shoulder1" axis="2 1 1" range="-85 60" armature="0.0068" stiffness="1"/>
        <joint name="right_shoulder2" axis="0 -1 1" range="-85 60" armature="0.0051" stiffness="1"/>
        <geom name="right_upper_arm" type="capsule" fromto="0 0 0 0.16 -0.16 -0.16" size="0.04"/>
        <body name="right_lower_arm" pos="0.18 -0.18 -0.18">
          <joint name="right_elbow" axis="0 -1 1" range="-90 50" armature="0.0028" stiffness="0"/>
          <geom name="right_lower_arm" type="capsule" fromto="0.01 0.01 0.01 0.17 0.17 0.17" size="0.031"/>
          <geom name="right_hand" type="sphere" pos="0.18 0.18 0.18" size="0.04"/>
        </body>
      </body>
      <body name="left_upper_arm" pos="0 0.17 0.06">
        <joint name="left_shoulder1" axis="2 -1 1" range="-60 85" armature="0.0068" stiffness="1"/>
        <joint name="left_shoulder2" axis="0 1 1" range="-60 85" armature="0.0051" stiffness="1"/>
        <geom name="left_upper_arm" type="capsule" fromto="0 0 0 0.16 0.16 -0.16" size="0.04"/>
        <body name="left_lower_arm" pos="0.18 0.18 -0.18">
          <joint name="left_elbow" axis="0 -1 -1" range="-90 50" armature="0.0028" stiffness="0"/>
          <geom name="left_lower_arm" type="capsule" fromto="0.01 -0.01 0.01 0.17 -0.17 0.17" size="0.031"/>
          <geom name="left_hand" type="sphere" pos="0.18 -0.18 0.18" size="0.04"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="abdomen_y" joint="abdomen_y" gear="41"/>
    <motor name="abdomen_z" joint="abdomen_z" gear="41"/>
    <motor name="abdomen_x" joint="abdomen_x" gear="41"/>
    <motor name="right_hip_x" joint="right_hip_x" gear="41"/>
    <motor name="right_hip_z" joint="right_hip_z" gear="41"/>
    <motor name="right_hip_y" joint="right_hip_y" gear="123"/>
    <motor name="right_knee" joint="right_knee" gear="82"/>
    <motor name="left_hip_x" joint="left_hip_x" gear="41"/>
    <motor name="left_hip_z" joint="left_hip_z" gear="41"/>
    <motor name="left_hip_y" joint="left_hip_y" gear="123"/>
    <motor name="left_knee" joint="left_knee" gear="82"/>
    <motor name="right_shoulder1" joint="right_shoulder1" gear="30.75"/>
    <motor name="right_shoulder2" joint="right_shoulder2" gear="30.75"/>
    <motor name="right_elbow" joint="right_elbow" gear="30.75"/>
    <motor name="left_shoulder1" joint="left_shoulder1" gear="30.75"/>
    <motor name="left_shoulder2" joint="left_shoulder2" gear="30.75"/>
    <motor name="left_elbow" joint="left_elbow" gear="30.75"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framelinvel name="torso_linvel" objtype="xbody" objname="torso"/>
    <contact name="contact_right_foot" body1="right_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_left_foot" body1="left_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
  </sensor>
  <keyframe>
    <!-- home posture: actuated joints at 0 clipped into their range, lowest geom 0.5 mm above the floor -->
    <key name="home" qpos="0 0 1.29327 1 0 0 0 0 0 0 0 0 0 -0.0349066 0 0 0 -0.0349066 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
