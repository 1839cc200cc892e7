<!-- mjvar Walker2d: the Roboschool/PyBullet planar biped, written for mjvar.
     Limb sizes and joint ranges follow PyBullet's walker2d; gear = power 0.40 x coefficient
     (100 for hips and knees, 30 for the feet). One control step = 4 substeps. -->
<mujoco model="walker2d">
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
    <geom name="floor" type="plane" conaffinity="1" size="2000 20 0.1" material="grid" friction="0.8 0.1 0.1"/>
    <body name="torso" pos="0 0 1.25">
      <camera name="track" mode="trackcom" pos="0 -3.5 -0.25" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0" limited="false" armature="0" damping="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false" armature="0" damping="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false" armature="0" damping="0"/>
      <geom name="torso" type="capsule" fromto="0 0 0.2 0 0 -0.2" size="0.05"/>
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" axis="0 -1 0" range="-150 0"/>
        <geom name="thigh" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.05"/>
        <body name="leg" pos="0 0 -0.45">
          <joint name="leg_joint" axis="0 -1 0" range="-150 0"/>
          <geom name="leg" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.04"/>
          <body name="foot" pos="0 0 -0.5">
            <joint name="foot_joint" axis="0 -1 0" range="-45 45"/>
            <geom name="foot" type="capsule" fromto="-0.1 0 0 0.1 0 0" size="0.06" friction="0.9 0.1 0.1"/>
          </body>
        </body>
      </body>
      <body name="left_thigh" pos="0 0 -0.2">
        <joint name="left_thigh_joint" axis="0 -1 0" range="-150 0"/>
        <geom name="left_thigh" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.05" rgba="0.7 0.3 0.6 1"/>
        <body name="left_leg" pos="0 0 -0.45">
          <joint name="left_leg_joint" axis="0 -1 0" range="-150 0"/>
          <geom name="left_leg" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.04" rgba="0.7 0.3 0.6 1"/>
          <body name="left_foot" pos="0 0 -0.5">
            <joint name="left_foot_joint" axis="0 -1 0" range="-45 45"/>
            <geom name="left_foot" type="capsule" fromto="-0.1 0 0 0.1 0 0" size="0.06" friction="1.9 0.1 0.1" rgba="0.7 0.3 0.6 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="thigh" joint="thigh_joint" gear="40"/>
    <motor name="leg" joint="leg_joint" gear="40"/>
    <motor name="foot" joint="foot_joint" gear="12"/>
    <motor name="left_thigh" joint="left_thigh_joint" gear="40"/>
    <motor name="left_leg" joint="left_leg_joint" gear="40"/>
    <motor name="left_foot" joint="left_foot_joint" gear="12"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framelinvel name="torso_linvel" objtype="xbody" objname="torso"/>
    <contact name="contact_foot" body1="foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_left_foot" body1="left_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
  </sensor>
  <keyframe>
    <!-- home posture: actuated joints at 0 clipped into their range, lowest geom 0.5 mm above the floor -->
    <key name="home" qpos="0 -0.0395 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
