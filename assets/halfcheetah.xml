<!-- mjvar HalfCheetah: the planar cheetah as PyBullet simulates it for the paper, written for
     mjvar. Segment sizes and placements follow PyBullet's half_cheetah.xml, with the joint
     ranges PyBullet uses (fthigh -1.5..0.8, fshin -1.2..1.1, ffoot -3.1..-0.3: the foot
     starts at 0, outside its range, as in PyBullet); torque =
     power 0.90 x coefficient (bthigh 120, bshin 90, bfoot 60, fthigh 140, fshin 60, ffoot
     30). PyBullet's physics, as measured (mjvar/data/pybullet_locomotion.json): link masses
     of density 1000 except the two feet, whose inertial mass 10 kg PyBullet honours (38.19 kg
     in all); every link's centre of mass at its joint (the body origin), with Bullet's
     inertias about it; no joint armature, damping or stiffness (the file's springs are not
     simulated); friction 0.8 x 0.8 (Bullet multiplies; MuJoCo takes the larger, so both
     are 0.64). Reset as PyBullet's: joints at 0, torso at its file height 0.7 m. One
     control step = 4 substeps.
     Joint limits stop motion into them without pushing back (damping-only solreflimit,
     as Bullet's; a joint that starts outside its range stays there until moved); contacts
     register 4 mm early (margin = gap), as Bullet reports them early. The part_* sites
     are PyBullet's parts: their mean with the floor's is the robot's floor position. -->
<mujoco model="halfcheetah">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint armature="0" damping="0" stiffness="0" limited="true" solreflimit="-0 -250"/>
    <geom contype="1" conaffinity="0" condim="3" margin="0.004" gap="0.004" friction="0.64 0.1 0.1" solimp="0.9 0.95 0.001" solref="0.02 1" rgba="0.8 0.6 0.4 1"/>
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
    <geom name="floor" type="plane" conaffinity="1" size="2000 20 0.1" material="grid" friction="0.64 0.1 0.1"/>
    <body name="torso" pos="0 0 0.7">
      <camera name="track" mode="trackcom" pos="0 -3 0.3" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false"/>
      <inertial pos="0 0 0" mass="9.457300" diaginertia="0.118510 1.564635 1.492756"/>
      <site name="part_0" class="part" pos="0 0 0"/>
      <site name="part_1" class="part" pos="0 0 0"/>
      <site name="part_2" class="part" pos="0 0 0"/>
      <site name="part_3" class="part" pos="0 0 0"/>
      <geom name="torso" type="capsule" fromto="-0.5 0 0 0.5 0 0" size="0.046"/>
      <geom name="head" type="capsule" pos="0.6 0 0.1" axisangle="0 1 0 0.87" size="0.046 0.15"/>
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" axis="0 1 0" range="-0.52 1.05"/>
        <inertial pos="0 0 0" mass="2.335500" diaginertia="0.026653 0.043289 0.019931"/>
        <site name="part_4" class="part" pos="0 0 0"/>
        <site name="part_5" class="part" pos="0 0 0"/>
        <geom name="bthigh" type="capsule" pos="0.1 0 -0.13" axisangle="0 1 0 -3.8" size="0.046 0.145"/>
        <body name="bshin" pos="0.16 0 -0.25">
          <joint name="bshin" axis="0 1 0" range="-0.785 0.785"/>
          <inertial pos="0 0 0" mass="2.402000" diaginertia="0.014835 0.043925 0.032479"/>
          <site name="part_6" class="part" pos="0 0 0"/>
          <site name="part_7" class="part" pos="0 0 0"/>
          <geom name="bshin" type="capsule" pos="-0.14 0 -0.07" axisangle="0 1 0 -2.03" size="0.046 0.15" rgba="0.9 0.6 0.6 1"/>
          <body name="bfoot" pos="-0.28 0 -0.14">
            <joint name="bfoot" axis="0 1 0" range="-0.4 0.785"/>
            <inertial pos="0 0 0" mass="10" diaginertia="0.079277 0.094460 0.029290"/>
            <site name="part_8" class="part" pos="0 0 0"/>
            <site name="part_9" class="part" pos="0 0 0"/>
            <geom name="bfoot" type="capsule" pos="0.03 0 -0.097" axisangle="0 1 0 -0.27" size="0.046 0.094" rgba="0.9 0.6 0.6 1"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" axis="0 1 0" range="-1.5 0.8"/>
        <inertial pos="0 0 0" mass="2.176000" diaginertia="0.024567 0.035076 0.013579"/>
        <site name="part_10" class="part" pos="0 0 0"/>
        <site name="part_11" class="part" pos="0 0 0"/>
        <geom name="fthigh" type="capsule" pos="-0.07 0 -0.12" axisangle="0 1 0 0.52" size="0.046 0.133"/>
        <body name="fshin" pos="-0.14 0 -0.24">
          <joint name="fshin" axis="0 1 0" range="-1.2 1.1"/>
          <inertial pos="0 0 0" mass="1.817000" diaginertia="0.015169 0.023169 0.010563"/>
          <site name="part_12" class="part" pos="0 0 0"/>
          <site name="part_13" class="part" pos="0 0 0"/>
          <geom name="fshin" type="capsule" pos="0.065 0 -0.09" axisangle="0 1 0 -0.6" size="0.046 0.106" rgba="0.9 0.6 0.6 1"/>
          <body name="ffoot" pos="0.13 0 -0.18">
            <joint name="ffoot" axis="0 1 0" range="-3.1 -0.3"/>
            <inertial pos="0 0 0" mass="10" diaginertia="0.056433 0.085062 0.042736"/>
            <site name="part_14" class="part" pos="0 0 0"/>
            <site name="part_15" class="part" pos="0 0 0"/>
            <geom name="ffoot" type="capsule" pos="0.045 0 -0.07" axisangle="0 1 0 -0.6" size="0.046 0.07" rgba="0.9 0.6 0.6 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="bthigh" joint="bthigh" gear="108"/>
    <motor name="bshin" joint="bshin" gear="81"/>
    <motor name="bfoot" joint="bfoot" gear="54"/>
    <motor name="fthigh" joint="fthigh" gear="126"/>
    <motor name="fshin" joint="fshin" gear="54"/>
    <motor name="ffoot" joint="ffoot" gear="27"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framelinvel name="torso_linvel" objtype="xbody" objname="torso"/>
    <contact name="contact_ffoot" body1="ffoot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_fshin" body1="fshin" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_fthigh" body1="fthigh" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_bfoot" body1="bfoot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_bshin" body1="bshin" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_bthigh" body1="bthigh" geom2="floor" data="found" num="1" reduce="mindist"/>
  </sensor>
  <keyframe>
    <!-- home posture = PyBullet's reset: every joint at 0 (ffoot outside its range), torso at its file height -->
    <key name="home" qpos="0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
