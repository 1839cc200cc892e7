<!-- mjvar Ant: the Roboschool/PyBullet quadruped, written for mjvar.
     Torso, leg segments and joint ranges follow PyBullet's ant; gear = power 2.5 x 150.
     Light (geom density 5) as the original. One control step = 4 substeps. -->
<mujoco model="ant">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom contype="1" conaffinity="0" condim="3" density="5.0" friction="1.5 0.1 0.1" solimp="0.9 0.95 0.001" solref="0.02 1" rgba="0.8 0.6 0.4 1"/>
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
    <body name="torso" pos="0 0 0.75">
      <camera name="track" mode="trackcom" pos="0 -4 1.5" xyaxes="1 0 0 0 0.5 1"/>
      <freejoint name="root"/>
      <geom name="torso_geom" type="sphere" pos="0 0 0" size="0.25"/>
      <geom name="front_left_aux_geom" type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
      <body name="front_left_leg" pos="0.2 0.2 0">
        <joint name="hip_1" axis="0 0 1" range="-40 40"/>
        <geom name="front_left_leg_geom" type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
        <body name="front_left_foot" pos="0.2 0.2 0">
          <joint name="ankle_1" axis="-1 1 0" range="30 100"/>
          <geom name="front_left_ankle_geom" type="capsule" fromto="0 0 0 0.4 0.4 0" size="0.08"/>
        </body>
      </body>
      <geom name="front_right_aux_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
      <body name="front_right_leg" pos="-0.2 0.2 0">
        <joint name="hip_2" axis="0 0 1" range="-40 40"/>
        <geom name="front_right_leg_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
        <body name="front_right_foot" pos="-0.2 0.2 0">
          <joint name="ankle_2" axis="1 1 0" range="-100 -30"/>
          <geom name="front_right_ankle_geom" type="capsule" fromto="0 0 0 -0.4 0.4 0" size="0.08"/>
        </body>
      </body>
      <geom name="left_back_aux_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
      <body name="left_back_leg" pos="-0.2 -0.2 0">
        <joint name="hip_3" axis="0 0 1" range="-40 40"/>
        <geom name="left_back_leg_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
        <body name="left_back_foot" pos="-0.2 -0.2 0">
          <joint name="ankle_3" axis="-1 1 0" range="-100 -30"/>
          <geom name="left_back_ankle_geom" type="capsule" fromto="0 0 0 -0.4 -0.4 0" size="0.08"/>
        </body>
      </body>
      <geom name="right_back_aux_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
      <body name="right_back_leg" pos="0.2 -0.2 0">
        <joint name="hip_4" axis="0 0 1" range="-40 40"/>
        <geom name="right_back_leg_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
        <body name="right_back_foot" pos="0.2 -0.2 0">
          <joint name="ankle_4" axis="1 1 0" range="30 100"/>
          <geom name="right_back_ankle_geom" type="capsule" fromto="0 0 0 0.4 -0.4 0" size="0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip_1" joint="hip_1" gear="375"/>
    <motor name="ankle_1" joint="ankle_1" gear="375"/>
    <motor name="hip_2" joint="hip_2" gear="375"/>
    <motor name="ankle_2" joint="ankle_2" gear="375"/>
    <motor name="hip_3" joint="hip_3" gear="375"/>
    <motor name="ankle_3" joint="ankle_3" gear="375"/>
    <motor name="hip_4" joint="hip_4" gear="375"/>
    <motor name="ankle_4" joint="ankle_4" gear="375"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framelinvel name="torso_linvel" objtype="xbody" objname="torso"/>
    <contact name="contact_front_left_foot" body1="front_left_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_front_right_foot" body1="front_right_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_left_back_foot" body1="left_back_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_right_back_foot" body1="right_back_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
  </sensor>
  <keyframe>
    <!-- home posture: actuated joints at 0 clipped into their range, lowest geom 0.5 mm above the floor -->
    <key name="home" qpos="0 0 0.363343 1 0 0 0 0 0.523599 0 -0.523599 0 -0.523599 0 0.523599"/>
  </keyframe>
</mujoco>
