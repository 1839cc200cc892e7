<!-- mjvar Ant: the quadruped as PyBullet simulates it for the paper, written for mjvar.
     Torso, leg segments, joint ranges and link names follow PyBullet's ant.xml (each leg's
     first segment is a link of its own, welded to the torso); the torque is PyBullet's power
     2.5 x coefficient 100 = 250 N·m per unit of action (the file's gear 150 is never used).
     PyBullet's physics, as measured (mjvar/data/pybullet_locomotion.json): the file's
     density 5 is ignored, every link has density 1000 (182.2 kg in all, the torso 65.45 kg);
     Bullet's inertias (the box around each capsule, along the link's axes, grown by Bullet's
     0.04 m collision margin) about the capsules' centres; no joint armature, damping or
     stiffness; friction 1.5 x 0.8 = 1.2 (Bullet multiplies the two materials' coefficients;
     MuJoCo takes the larger, so both are 1.2). Reset as PyBullet's: every joint at 0 (the
     ankles outside their range, as PyBullet's), torso at its file height
     0.75 m. One control step = 4 substeps.
     Joint limits stop motion into them without pushing back (damping-only solreflimit,
     as Bullet's; a joint that starts outside its range stays there until moved); contacts
     register 4 mm early (margin = gap), as Bullet reports them early. The part_* sites
     are PyBullet's parts: their mean with the floor's is the robot's floor position. -->
<mujoco model="ant">
  <compiler angle="degree" inertiafromgeom="false"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint armature="0" damping="0" limited="true" solreflimit="-0 -250"/>
    <geom contype="1" conaffinity="0" condim="3" margin="0.004" gap="0.004" friction="1.2 0.1 0.1" solimp="0.9 0.95 0.001" solref="0.02 1" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <!-- PyBullet's `parts` but the floor: every link's centre of mass and a massless link at every
         joint; their mean with the floor (x = 0) is the robot's floor position for progress -->
    <default class="part"><site size="0.01" group="5" rgba="0 0 0 0"/></default>
  </default>
  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/><global offwidth="1280" offheight="720"/><map znear="0.0001" zfar="0.5"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.15 0.2" width="512" height="512"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="1 1" reflectance="0.1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="256" height="256"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" conaffinity="1" size="2000 2000 0.1" material="grid" friction="1.2 0.1 0.1"/>
    <body name="torso" pos="0 0 0.75">
      <camera name="track" mode="trackcom" pos="0 -4 1.5" xyaxes="1 0 0 0 0.5 1"/>
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="65.449847" diaginertia="1.636246 1.636246 1.636246"/>
      <site name="part_0" class="part" pos="0 0 0"/>
      <geom name="torso_geom" type="sphere" pos="0 0 0" size="0.25"/>
      <body name="front_left_leg">
        <inertial pos="0.1 0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
        <site name="part_1" class="part" pos="0.1 0.1 0"/>
        <geom name="aux_1_geom" type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" axis="0 0 1" range="-40 40"/>
          <inertial pos="0.1 0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
          <site name="part_2" class="part" pos="0 0 0"/>
          <site name="part_3" class="part" pos="0.1 0.1 0"/>
          <geom name="front_left_leg_geom" type="capsule" fromto="0 0 0 0.2 0.2 0" size="0.08"/>
          <body name="front_left_foot" pos="0.2 0.2 0">
            <joint name="ankle_1" axis="-1 1 0" range="30 100"/>
            <inertial pos="0.2 0.2 0" mass="13.518441" diaginertia="0.526318 0.526318 0.922859"/>
            <site name="part_4" class="part" pos="0 0 0"/>
            <site name="part_5" class="part" pos="0.2 0.2 0"/>
            <geom name="front_left_ankle_geom" type="capsule" fromto="0 0 0 0.4 0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
      <body name="front_right_leg">
        <inertial pos="-0.1 0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
        <site name="part_6" class="part" pos="-0.1 0.1 0"/>
        <geom name="aux_2_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" axis="0 0 1" range="-40 40"/>
          <inertial pos="-0.1 0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
          <site name="part_7" class="part" pos="0 0 0"/>
          <site name="part_8" class="part" pos="-0.1 0.1 0"/>
          <geom name="front_right_leg_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
          <body name="front_right_foot" pos="-0.2 0.2 0">
            <joint name="ankle_2" axis="1 1 0" range="-100 -30"/>
            <inertial pos="-0.2 0.2 0" mass="13.518441" diaginertia="0.526318 0.526318 0.922859"/>
            <site name="part_9" class="part" pos="0 0 0"/>
            <site name="part_10" class="part" pos="-0.2 0.2 0"/>
            <geom name="front_right_ankle_geom" type="capsule" fromto="0 0 0 -0.4 0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
      <body name="left_back_leg">
        <inertial pos="-0.1 -0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
        <site name="part_11" class="part" pos="-0.1 -0.1 0"/>
        <geom name="aux_3_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" axis="0 0 1" range="-40 40"/>
          <inertial pos="-0.1 -0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
          <site name="part_12" class="part" pos="0 0 0"/>
          <site name="part_13" class="part" pos="-0.1 -0.1 0"/>
          <geom name="left_back_leg_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
          <body name="left_back_foot" pos="-0.2 -0.2 0">
            <joint name="ankle_3" axis="-1 1 0" range="-100 -30"/>
            <inertial pos="-0.2 -0.2 0" mass="13.518441" diaginertia="0.526318 0.526318 0.922859"/>
            <site name="part_14" class="part" pos="0 0 0"/>
            <site name="part_15" class="part" pos="-0.2 -0.2 0"/>
            <geom name="left_back_ankle_geom" type="capsule" fromto="0 0 0 -0.4 -0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
      <body name="right_back_leg">
        <inertial pos="0.1 -0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
        <site name="part_16" class="part" pos="0.1 -0.1 0"/>
        <geom name="aux_4_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" axis="0 0 1" range="-40 40"/>
          <inertial pos="0.1 -0.1 0" mass="7.831551" diaginertia="0.163940 0.163940 0.252698"/>
          <site name="part_17" class="part" pos="0 0 0"/>
          <site name="part_18" class="part" pos="0.1 -0.1 0"/>
          <geom name="right_back_leg_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
          <body name="right_back_foot" pos="0.2 -0.2 0">
            <joint name="ankle_4" axis="1 1 0" range="30 100"/>
            <inertial pos="0.2 -0.2 0" mass="13.518441" diaginertia="0.526318 0.526318 0.922859"/>
            <site name="part_19" class="part" pos="0 0 0"/>
            <site name="part_20" class="part" pos="0.2 -0.2 0"/>
            <geom name="right_back_ankle_geom" type="capsule" fromto="0 0 0 0.4 -0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip_1" joint="hip_1" gear="250"/>
    <motor name="ankle_1" joint="ankle_1" gear="250"/>
    <motor name="hip_2" joint="hip_2" gear="250"/>
    <motor name="ankle_2" joint="ankle_2" gear="250"/>
    <motor name="hip_3" joint="hip_3" gear="250"/>
    <motor name="ankle_3" joint="ankle_3" gear="250"/>
    <motor name="hip_4" joint="hip_4" gear="250"/>
    <motor name="ankle_4" joint="ankle_4" gear="250"/>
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
    <!-- home posture = PyBullet's reset: every joint at 0 (ankles outside their range), torso at its file height -->
    <key name="home" qpos="0 0 0.75 1 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
