<!-- mjvar Humanoid: the symmetric humanoid as PyBullet simulates it for the paper, written for
     mjvar. Segment sizes, joint ranges (hip_y -120..20 degrees) and names follow PyBullet's
     humanoid_symmetric.xml and the positions its importer gives the links: everything below
     the torso's own capsule and head (waist, legs, arms) sits 0.12 m higher against the
     torso than the file says (measured: abdomen joints at z 1.325, hips 1.055, shoulders
     1.58 with the torso at 1.4). Motors in PyBullet's action order; torque = power 0.41 x
     coefficient (abdomen 100 x3; per leg hip x 100, hip z 100, hip y 300, knee 200; per arm
     75 x3). PyBullet's physics, as measured (mjvar/data/pybullet_locomotion.json): link
     masses of density 1000 (42.1 kg), Bullet's inertias and centres of mass (the feet's
     and lower arms' at the body origin, the others' at the capsule centres); no joint
     damping or stiffness (the file's springs are not simulated), and armature only on
     the arm joints: the file's arm axes are not unit vectors and PyBullet's dynamics use
     them unnormalised, so those joints turn |axis|^2 = 6 (shoulder1), 2 (shoulder2,
     elbow) times slower under a torque; armature (|axis|^2 - 1) x the joint's inertia
     reproduces that (measured, README "Robots"); friction
     0.8 x 0.8 (Bullet multiplies; MuJoCo takes the larger, so both are 0.64);
     self-collision on between all links but a link and its ancestors (PyBullet's
     SELF_COLLISION | EXCLUDE_ALL_PARENTS): the arms can hit the thighs. Reset as
     PyBullet's: every joint at 0 (the knees outside their range, as PyBullet's),
     torso at its file height 1.4 m. One control step = 4 substeps.
     Joint limits stop motion into them without pushing back (damping-only solreflimit,
     as Bullet's; a joint that starts outside its range stays there until moved); contacts
     register 4 mm early (margin = gap), as Bullet reports them early. The part_* sites
     are PyBullet's parts: their mean with the floor's is the robot's floor position. -->
<mujoco model="humanoid">
  <compiler angle="degree" inertiafromgeom="false"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint limited="true" solreflimit="-0 -250"/>
    <geom contype="1" conaffinity="1" condim="3" margin="0.004" gap="0.004" friction="0.64 0.1 0.1" solimp="0.9 0.95 0.001" solref="0.02 1" rgba="0.8 0.6 0.4 1"/>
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
    <geom name="floor" type="plane" conaffinity="1" size="2000 2000 0.1" material="grid" friction="0.64 0.1 0.1"/>
    <body name="torso" pos="0 0 1.4">
      <camera name="track" mode="trackcom" pos="0 -5 -0.1" xyaxes="1 0 0 0 0 1"/>
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="8.907462" diaginertia="0.281773 0.221499 0.132127"/>
      <site name="part_0" class="part" pos="0 0 0"/>
      <geom name="torso" type="capsule" fromto="0.01 -0.07 0.12 0.01 0.07 0.12" size="0.07"/>
      <geom name="head" type="sphere" pos="0.01 0 0.31" size="0.09"/>
      <geom name="uwaist" type="capsule" fromto="0 -0.06 0 0 0.06 0" size="0.06"/>
      <body name="lwaist" pos="0 0 -0.14">
        <joint name="abdomen_z" pos="0 0 0.065" axis="0 0 1" range="-45 45"/>
        <joint name="abdomen_y" pos="0 0 0.065" axis="0 1 0" range="-75 30"/>
        <inertial pos="0 0 0" mass="2.261947" diaginertia="0.013572 0.005429 0.013572"/>
        <site name="part_1" class="part" pos="0 0 0.065"/>
        <site name="part_2" class="part" pos="0 0 0.065"/>
        <site name="part_3" class="part" pos="0 0 0"/>
        <geom name="lwaist" type="capsule" fromto="0 -0.06 0 0 0.06 0" size="0.06"/>
        <body name="pelvis" pos="0 0 -0.165">
          <joint name="abdomen_x" pos="0 0 0.1" axis="1 0 0" range="-35 35"/>
          <inertial pos="-0.02 0 0" mass="6.616195" diaginertia="0.125487 0.074542 0.125487"/>
          <site name="part_4" class="part" pos="0 0 0.1"/>
          <site name="part_5" class="part" pos="-0.02 0 0"/>
          <geom name="butt" type="capsule" fromto="-0.02 -0.07 0 -0.02 0.07 0" size="0.09"/>
          <body name="right_thigh" pos="0 -0.1 -0.04">
            <joint name="right_hip_x" axis="1 0 0" range="-25 5"/>
            <joint name="right_hip_z" axis="0 0 1" range="-60 35"/>
            <joint name="right_hip_y" axis="0 1 0" range="-120 20"/>
            <inertial pos="0 -0.005 -0.17" mass="4.751751" diaginertia="0.132930 0.131307 0.033302"/>
            <site name="part_6" class="part" pos="0 0 0"/>
            <site name="part_7" class="part" pos="0 0 0"/>
            <site name="part_8" class="part" pos="0 0 0"/>
            <site name="part_9" class="part" pos="0 -0.005 -0.17"/>
            <geom name="right_thigh" type="capsule" fromto="0 0 0 0 0.01 -0.34" size="0.06"/>
            <body name="right_shin" pos="0 0.01 -0.403">
              <joint name="right_knee" pos="0 0 0.02" axis="0 -1 0" range="-160 -2"/>
              <inertial pos="0 0 -0.15" mass="2.755696" diaginertia="0.059745 0.059745 0.014552"/>
              <site name="part_10" class="part" pos="0 0 0.02"/>
              <site name="part_11" class="part" pos="0 0 -0.15"/>
              <geom name="right_shin" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.049"/>
              <body name="right_foot" pos="0 0 -0.35">
                <inertial pos="0 0 -0.1" mass="1.767146" diaginertia="0.006627 0.006627 0.006627"/>
                <site name="part_12" class="part" pos="0 0 -0.1"/>
                <geom name="right_foot" type="sphere" pos="0 0 0" size="0.075"/>
              </body>
            </body>
          </body>
          <body name="left_thigh" pos="0 0.1 -0.04">
            <joint name="left_hip_x" axis="-1 0 0" range="-25 5"/>
            <joint name="left_hip_z" axis="0 0 -1" range="-60 35"/>
            <joint name="left_hip_y" axis="0 1 0" range="-120 20"/>
            <inertial pos="0 0.005 -0.17" mass="4.751751" diaginertia="0.132930 0.131307 0.033302"/>
            <site name="part_13" class="part" pos="0 0 0"/>
            <site name="part_14" class="part" pos="0 0 0"/>
            <site name="part_15" class="part" pos="0 0 0"/>
            <site name="part_16" class="part" pos="0 0.005 -0.17"/>
            <geom name="left_thigh" type="capsule" fromto="0 0 0 0 -0.01 -0.34" size="0.06"/>
            <body name="left_shin" pos="0 -0.01 -0.403">
              <joint name="left_knee" pos="0 0 0.02" axis="0 -1 0" range="-160 -2"/>
              <inertial pos="0 0 -0.15" mass="2.755696" diaginertia="0.059745 0.059745 0.014552"/>
              <site name="part_17" class="part" pos="0 0 0.02"/>
              <site name="part_18" class="part" pos="0 0 -0.15"/>
              <geom name="left_shin" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.049"/>
              <body name="left_foot" pos="0 0 -0.35">
                <inertial pos="0 0 -0.1" mass="1.767146" diaginertia="0.006627 0.006627 0.006627"/>
                <site name="part_19" class="part" pos="0 0 -0.1"/>
                <geom name="left_foot" type="sphere" pos="0 0 0" size="0.075"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_upper_arm" pos="0.01 -0.17 0.18">
        <joint name="right_shoulder1" axis="2 1 1" range="-85 60" armature="0.656"/>
        <joint name="right_shoulder2" axis="0 -1 1" range="-85 60" armature="0.0733"/>
        <inertial pos="0.08 -0.08 -0.08" mass="1.661080" diaginertia="0.028349 0.028349 0.028349"/>
        <site name="part_20" class="part" pos="0 0 0"/>
        <site name="part_21" class="part" pos="0 0 0"/>
        <site name="part_22" class="part" pos="0.08 -0.08 -0.08"/>
        <geom name="right_upper_arm" type="capsule" fromto="0 0 0 0.16 -0.16 -0.16" size="0.04"/>
        <body name="right_lower_arm" pos="0.18 -0.18 -0.18">
          <joint name="right_elbow" axis="0 -1 1" range="-90 50" armature="0.0162"/>
          <inertial pos="0 0 0" mass="1.229540" diaginertia="0.018690 0.018690 0.018690"/>
          <site name="part_23" class="part" pos="0 0 0"/>
          <site name="part_24" class="part" pos="0 0 0"/>
          <geom name="right_lower_arm" type="capsule" fromto="0.01 0.01 0.01 0.17 0.17 0.17" size="0.031"/>
          <geom name="right_hand" type="sphere" pos="0.18 0.18 0.18" size="0.04"/>
        </body>
      </body>
      <body name="left_upper_arm" pos="0.01 0.17 0.18">
        <joint name="left_shoulder1" axis="2 -1 1" range="-60 85" armature="0.656"/>
        <joint name="left_shoulder2" axis="0 1 1" range="-60 85" armature="0.0733"/>
        <inertial pos="0.08 0.08 -0.08" mass="1.661080" diaginertia="0.028349 0.028349 0.028349"/>
        <site name="part_25" class="part" pos="0 0 0"/>
        <site name="part_26" class="part" pos="0 0 0"/>
        <site name="part_27" class="part" pos="0.08 0.08 -0.08"/>
        <geom name="left_upper_arm" type="capsule" fromto="0 0 0 0.16 0.16 -0.16" size="0.04"/>
        <body name="left_lower_arm" pos="0.18 0.18 -0.18">
          <joint name="left_elbow" axis="0 -1 -1" range="-90 50" armature="0.0162"/>
          <inertial pos="0 0 0" mass="1.229540" diaginertia="0.018690 0.018690 0.018690"/>
          <site name="part_28" class="part" pos="0 0 0"/>
          <site name="part_29" class="part" pos="0 0 0"/>
          <geom name="left_lower_arm" type="capsule" fromto="0.01 -0.01 0.01 0.17 -0.17 0.17" size="0.031"/>
          <geom name="left_hand" type="sphere" pos="0.18 -0.18 0.18" size="0.04"/>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <!-- a link never touches its ancestors (MuJoCo already skips parent and child) -->
    <exclude body1="torso" body2="pelvis"/>
    <exclude body1="torso" body2="right_thigh"/>
    <exclude body1="lwaist" body2="right_thigh"/>
    <exclude body1="torso" body2="right_shin"/>
    <exclude body1="lwaist" body2="right_shin"/>
    <exclude body1="pelvis" body2="right_shin"/>
    <exclude body1="torso" body2="right_foot"/>
    <exclude body1="lwaist" body2="right_foot"/>
    <exclude body1="pelvis" body2="right_foot"/>
    <exclude body1="right_thigh" body2="right_foot"/>
    <exclude body1="torso" body2="right_lower_arm"/>
    <exclude body1="torso" body2="left_thigh"/>
    <exclude body1="lwaist" body2="left_thigh"/>
    <exclude body1="torso" body2="left_shin"/>
    <exclude body1="lwaist" body2="left_shin"/>
    <exclude body1="pelvis" body2="left_shin"/>
    <exclude body1="torso" body2="left_foot"/>
    <exclude body1="lwaist" body2="left_foot"/>
    <exclude body1="pelvis" body2="left_foot"/>
    <exclude body1="left_thigh" body2="left_foot"/>
    <exclude body1="torso" body2="left_lower_arm"/>
  </contact>
  <actuator>
    <motor name="abdomen_z" joint="abdomen_z" gear="41"/>
    <motor name="abdomen_y" joint="abdomen_y" gear="41"/>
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
    <!-- home posture = PyBullet's reset: every joint at 0 (knees outside their range), torso at its file height -->
    <key name="home" qpos="0 0 1.4 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
