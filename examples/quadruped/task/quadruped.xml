<!-- An example robot of your own for mjvar (examples/quadruped/README.md): a quadruped with
     knees. A box torso on a free joint, four legs of three actuated hinges each (hip yaw,
     hip pitch, knee) and a round foot; 12 actuators, 4 floor-contact parts, 36 observation
     values. It has what mjvar's kernel reads (mjvar.tasks.user): a body "torso", the sensors
     torso_pos / torso_linvel / contact_<part>, part_* sites at every link's centre and
     joint (their mean is the robot's floor position), a "home" keyframe and the control
     step's timestep (4 substeps of 0.004125 s). Written for this example; the floor's
     friction equals the robot's, as in mjvar's own models (the friction variation relies
     on it). -->
<mujoco model="quadruped">
  <compiler angle="degree"/>
  <option timestep="0.004125" integrator="implicitfast"/>
  <default>
    <joint armature="0.01" damping="0.5" stiffness="15" limited="true"/>
    <geom contype="1" conaffinity="0" condim="3" density="1000" friction="1.0 0.1 0.1" rgba="0.5 0.7 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="part"><site size="0.01" group="5" rgba="0 0 0 0"/></default>
  </default>
  <visual><headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/><global offwidth="1280" offheight="720"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.15 0.2" width="512" height="512"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="1 1" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" conaffinity="1" size="2000 2000 0.1" material="grid" friction="1.0 0.1 0.1"/>
    <body name="torso" pos="0 0 0.53">
      <camera name="track" mode="trackcom" pos="0 -3 1.2" xyaxes="1 0 0 0 0.5 1"/>
      <freejoint name="root"/>
      <geom name="torso_geom" type="box" size="0.28 0.16 0.05" density="300"/>
      <site name="part_0" class="part" pos="0 0 0"/>
      <body name="fl_thigh" pos="0.25 0.15 0">
        <joint name="fl_hip_yaw" axis="0 0 1" range="-30 30"/>
        <joint name="fl_hip_pitch" axis="0 1 0" range="-60 60"/>
        <geom name="fl_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
        <site name="part_1" class="part" pos="0 0 0"/>
        <site name="part_2" class="part" pos="0 0 -0.11"/>
        <body name="fl_shin" pos="0 0 -0.22">
          <joint name="fl_knee" axis="0 1 0" range="-110 10"/>
          <geom name="fl_shin_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03"/>
          <site name="part_3" class="part" pos="0 0 0"/>
          <site name="part_4" class="part" pos="0 0 -0.11"/>
          <body name="fl_foot" pos="0 0 -0.22">
            <geom name="fl_foot_geom" type="sphere" size="0.04"/>
            <site name="part_5" class="part" pos="0 0 0"/>
          </body>
        </body>
      </body>
      <body name="fr_thigh" pos="0.25 -0.15 0">
        <joint name="fr_hip_yaw" axis="0 0 1" range="-30 30"/>
        <joint name="fr_hip_pitch" axis="0 1 0" range="-60 60"/>
        <geom name="fr_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
        <site name="part_6" class="part" pos="0 0 0"/>
        <site name="part_7" class="part" pos="0 0 -0.11"/>
        <body name="fr_shin" pos="0 0 -0.22">
          <joint name="fr_knee" axis="0 1 0" range="-110 10"/>
          <geom name="fr_shin_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03"/>
          <site name="part_8" class="part" pos="0 0 0"/>
          <site name="part_9" class="part" pos="0 0 -0.11"/>
          <body name="fr_foot" pos="0 0 -0.22">
            <geom name="fr_foot_geom" type="sphere" size="0.04"/>
            <site name="part_10" class="part" pos="0 0 0"/>
          </body>
        </body>
      </body>
      <body name="bl_thigh" pos="-0.25 0.15 0">
        <joint name="bl_hip_yaw" axis="0 0 1" range="-30 30"/>
        <joint name="bl_hip_pitch" axis="0 1 0" range="-60 60"/>
        <geom name="bl_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
        <site name="part_11" class="part" pos="0 0 0"/>
        <site name="part_12" class="part" pos="0 0 -0.11"/>
        <body name="bl_shin" pos="0 0 -0.22">
          <joint name="bl_knee" axis="0 1 0" range="-110 10"/>
          <geom name="bl_shin_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03"/>
          <site name="part_13" class="part" pos="0 0 0"/>
          <site name="part_14" class="part" pos="0 0 -0.11"/>
          <body name="bl_foot" pos="0 0 -0.22">
            <geom name="bl_foot_geom" type="sphere" size="0.04"/>
            <site name="part_15" class="part" pos="0 0 0"/>
          </body>
        </body>
      </body>
      <body name="br_thigh" pos="-0.25 -0.15 0">
        <joint name="br_hip_yaw" axis="0 0 1" range="-30 30"/>
        <joint name="br_hip_pitch" axis="0 1 0" range="-60 60"/>
        <geom name="br_thigh_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.035"/>
        <site name="part_16" class="part" pos="0 0 0"/>
        <site name="part_17" class="part" pos="0 0 -0.11"/>
        <body name="br_shin" pos="0 0 -0.22">
          <joint name="br_knee" axis="0 1 0" range="-110 10"/>
          <geom name="br_shin_geom" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03"/>
          <site name="part_18" class="part" pos="0 0 0"/>
          <site name="part_19" class="part" pos="0 0 -0.11"/>
          <body name="br_foot" pos="0 0 -0.22">
            <geom name="br_foot_geom" type="sphere" size="0.04"/>
            <site name="part_20" class="part" pos="0 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="fl_hip_yaw" joint="fl_hip_yaw" gear="60"/>
    <motor name="fl_hip_pitch" joint="fl_hip_pitch" gear="60"/>
    <motor name="fl_knee" joint="fl_knee" gear="60"/>
    <motor name="fr_hip_yaw" joint="fr_hip_yaw" gear="60"/>
    <motor name="fr_hip_pitch" joint="fr_hip_pitch" gear="60"/>
    <motor name="fr_knee" joint="fr_knee" gear="60"/>
    <motor name="bl_hip_yaw" joint="bl_hip_yaw" gear="60"/>
    <motor name="bl_hip_pitch" joint="bl_hip_pitch" gear="60"/>
    <motor name="bl_knee" joint="bl_knee" gear="60"/>
    <motor name="br_hip_yaw" joint="br_hip_yaw" gear="60"/>
    <motor name="br_hip_pitch" joint="br_hip_pitch" gear="60"/>
    <motor name="br_knee" joint="br_knee" gear="60"/>
  </actuator>
  <sensor>
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framelinvel name="torso_linvel" objtype="xbody" objname="torso"/>
    <contact name="contact_fl_foot" body1="fl_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_fr_foot" body1="fr_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_bl_foot" body1="bl_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
    <contact name="contact_br_foot" body1="br_foot" geom2="floor" data="found" num="1" reduce="mindist"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="0 0 0.53 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
