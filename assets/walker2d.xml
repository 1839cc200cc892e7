<!-- mjvar Walker2d: the planar biped as PyBullet simulates it for the paper, written for
     mjvar. Limb lengths, radii, joint ranges and names follow PyBullet's walker2d.xml; the
     torque is PyBullet's power 0.40 x coefficient: 40 N·m per unit of action for hips and
     knees, 12 for the feet (coefficient 30). Each foot is a capsule from the ankle forward
     (x 0 to 0.2, toe ahead of the ankle). PyBullet's physics, as measured (mjvar/data/pybullet_locomotion.json): link masses of
     density 1000, Bullet's inertias (the box around each capsule, grown by Bullet's 0.04 m
     collision margin), no joint armature, damping or stiffness, friction 0.8 x 0.8 (Bullet
     multiplies the two materials' coefficients; MuJoCo takes the larger, so both are 0.64).
     Centres of mass at the capsules' centres. Reset as PyBullet's: joints at 0, torso at its
     file height 1.25 m. One control step = 4 substeps.
     Joint limits stop motion into them without pushing back (damping-only solreflimit,
     as Bullet's; a joint that starts outside its range stays there until moved); contacts
     register 4 mm early (margin = gap), as Bullet reports them early. The part_* sites
     are PyBullet's parts: their mean with the floor's is the robot's floor position. -->
<mujoco model="walker2d">
  <compiler angle="degree" inertiafromgeom="false"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint armature="0" damping="0" limited="true" solreflimit="-0 -250"/>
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
    <body name="torso" pos="0 0 1.25">
      <camera name="track" mode="trackcom" pos="0 -3.5 -0.25" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" axis="0 0 1" limited="false"/>
      <joint name="rooty" type="hinge" axis="0 1 0" limited="false"/>
      <inertial pos="0 0 0" mass="3.665192" diaginertia="0.112644 0.112644 0.019792"/>
      <site name="part_0" class="part" pos="0 0 -1.25"/>
      <site name="part_1" class="part" pos="0 0 -1.25"/>
      <site name="part_2" class="part" pos="0 0 -1.25"/>
      <site name="part_3" class="part" pos="0 0 0"/>
      <geom name="torso" type="capsule" fromto="0 0 0.2 0 0 -0.2" size="0.05"/>
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" axis="0 -1 0" range="-150 0"/>
        <inertial pos="0 0 -0.225" mass="4.057890" diaginertia="0.145171 0.145171 0.021913"/>
        <site name="part_4" class="part" pos="0 0 0"/>
        <site name="part_5" class="part" pos="0 0 -0.225"/>
        <geom name="thigh" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.05"/>
        <body name="leg" pos="0 0 -0.45">
          <joint name="leg_joint" axis="0 -1 0" range="-150 0"/>
          <inertial pos="0 0 -0.25" mass="2.781357" diaginertia="0.106897 0.106897 0.011867"/>
          <site name="part_6" class="part" pos="0 0 0"/>
          <site name="part_7" class="part" pos="0 0 -0.25"/>
          <geom name="leg" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.04"/>
          <body name="foot" pos="0 0 -0.5">
            <joint name="foot_joint" axis="0 -1 0" range="-45 45"/>
            <inertial pos="0.1 0 0" mass="3.166729" diaginertia="0.021111 0.052779 0.052779"/>
            <site name="part_8" class="part" pos="0 0 0"/>
            <site name="part_9" class="part" pos="0.1 0 0"/>
            <geom name="foot" type="capsule" fromto="0 0 0 0.2 0 0" size="0.06"/>
          </body>
        </body>
      </body>
      <body name="thigh_left" pos="0 0 -0.2">
        <joint name="thigh_left_joint" axis="0 -1 0" range="-150 0"/>
        <inertial pos="0 0 -0.225" mass="4.057890" diaginertia="0.145171 0.145171 0.021913"/>
        <site name="part_10" class="part" pos="0 0 0"/>
        <site name="part_11" class="part" pos="0 0 -0.225"/>
        <geom name="thigh_left" type="capsule" fromto="0 0 0 0 0 -0.45" size="0.05" rgba="0.7 0.3 0.6 1"/>
        <body name="leg_left" pos="0 0 -0.45">
          <joint name="leg_left_joint" axis="0 -1 0" range="-150 0"/>
          <inertial pos="0 0 -0.25" mass="2.781357" diaginertia="0.106897 0.106897 0.011867"/>
          <site name="part_12" class="part" pos="0 0 0"/>
          <site name="part_13" class="part" pos="0 0 -0.25"/>
          <geom name="leg_left" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.04" rgba="0.7 0.3 0.6 1"/>
          <body name="foot_left" pos="0 0 -0.5">
            <joint name="foot_left_joint" axis="0 -1 0" range="-45 45"/>
            <inertial pos="0.1 0 0" mass="3.166729" diaginertia="0.021111 0.052779 0.052779"/>
            <site name="part_14" class="part" pos="0 0 0"/>
            <site name="part_15" class="part" pos="0.1 0 0"/>
            <geom name="foot_left" type="capsule" fromto="0 0 0 0.2 0 0" size="0.06" rgba="0.7 0.3 0.6 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="thigh" joint="thigh_joint" gear="40"/>
    <motor name="leg" joint="leg_joint" gear="40"/>
    <motor name="foot" joint="foot_joint" gear="12"/>
    <motor name="thigh_left" joint="thigh_left_joint" gear="40"/>
    <motor name="leg_left" joint="leg_left_joint" gear="40"/>
    <motor name="foot_left" joint="foot_left_joint" gear="12"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framelinvel name="torso_linvel" objtype="xbody" objname="torso"/>
    <contact name="contact_foot" body1="foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_foot_left" body1="foot_left" geom2="floor" data="found" num="1" reduce="mindist"/>
  </sensor>
  <keyframe>
    <!-- home posture = PyBullet's reset: every joint at 0, torso at its file height -->
    <key name="home" qpos="0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
