<!--
  Spider rig: one main body and eight legs, 16 Dynamixel XL430-W250 servos.
  Each leg joins the body with a universal joint (two hinges): <leg>_yaw about the
  vertical axis (swing back and forth) and <leg>_pitch about the horizontal axis
  (lift). Each leg is two rigid segments (femur, tibia) with no joint between them.
  Where every number comes from: README.md in this folder.
  Units: SI (m, kg, rad, N, N*m, s).
-->
<mujoco model="spider">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="spider">
      <geom contype="1" conaffinity="1" friction="1.0 0.005 0.0001" solref="0.004 1"/>
      <!-- XL430-W250 at 11.1 V, Position P gain 640, D gain 4000 (factory defaults). -->
      <default class="xl430">
        <joint damping="0.234" armature="0.0053" frictionloss="0.03"/>
        <position kp="5.16" kv="0.26" forcerange="-1.4 1.4"/>
        <default class="yaw">
          <joint axis="0 0 1" range="-0.5 0.5"/>
          <position ctrlrange="-0.5 0.5"/>
        </default>
        <default class="pitch">
          <joint axis="0 -1 0" range="-0.6 0.9"/>
          <position ctrlrange="-0.6 0.9"/>
        </default>
      </default>
      <default class="femur">
        <geom type="capsule" size="0.009" fromto="0.02 0 0  0.08 0 0.03" mass="0.012" rgba="0.85 0.55 0.2 1"/>
      </default>
      <default class="tibia">
        <geom type="capsule" size="0.008" fromto="0.08 0 0.03  0.12 0 -0.075" mass="0.014" rgba="0.25 0.25 0.3 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0.1" childclass="spider">
      <freejoint name="root"/>
      <camera name="track" pos="0 -0.9 0.5" xyaxes="1 0 0 0 0.5 0.866" mode="trackcom"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <!-- chassis plates + 16 servos + battery + electronics: 1.145 kg, see README -->
      <geom name="torso" type="box" size="0.10 0.06 0.025" mass="1.145" rgba="0.3 0.35 0.45 1"/>
      <!-- marks the front; visual only -->
      <geom name="head" type="sphere" size="0.025" pos="0.1 0 0.01" contype="0" conaffinity="0" group="1" mass="0" rgba="0.8 0.2 0.2 1"/>

      <body name="L1" pos="0.075 0.06 0" euler="0 0 0.8727">
        <joint name="L1_yaw" class="yaw"/>
        <joint name="L1_pitch" class="pitch"/>
        <geom name="L1_femur" class="femur"/>
        <geom name="L1_foot" class="tibia"/>
      </body>
      <body name="L2" pos="0.025 0.06 0" euler="0 0 1.3963">
        <joint name="L2_yaw" class="yaw"/>
        <joint name="L2_pitch" class="pitch"/>
        <geom name="L2_femur" class="femur"/>
        <geom name="L2_foot" class="tibia"/>
      </body>
      <body name="L3" pos="-0.025 0.06 0" euler="0 0 1.7453">
        <joint name="L3_yaw" class="yaw"/>
        <joint name="L3_pitch" class="pitch"/>
        <geom name="L3_femur" class="femur"/>
        <geom name="L3_foot" class="tibia"/>
      </body>
      <body name="L4" pos="-0.075 0.06 0" euler="0 0 2.2689">
        <joint name="L4_yaw" class="yaw"/>
        <joint name="L4_pitch" class="pitch"/>
        <geom name="L4_femur" class="femur"/>
        <geom name="L4_foot" class="tibia"/>
      </body>
      <body name="R1" pos="0.075 -0.06 0" euler="0 0 -0.8727">
        <joint name="R1_yaw" class="yaw"/>
        <joint name="R1_pitch" class="pitch"/>
        <geom name="R1_femur" class="femur"/>
        <geom name="R1_foot" class="tibia"/>
      </body>
      <body name="R2" pos="0.025 -0.06 0" euler="0 0 -1.3963">
        <joint name="R2_yaw" class="yaw"/>
        <joint name="R2_pitch" class="pitch"/>
        <geom name="R2_femur" class="femur"/>
        <geom name="R2_foot" class="tibia"/>
      </body>
      <body name="R3" pos="-0.025 -0.06 0" euler="0 0 -1.7453">
        <joint name="R3_yaw" class="yaw"/>
        <joint name="R3_pitch" class="pitch"/>
        <geom name="R3_femur" class="femur"/>
        <geom name="R3_foot" class="tibia"/>
      </body>
      <body name="R4" pos="-0.075 -0.06 0" euler="0 0 -2.2689">
        <joint name="R4_yaw" class="yaw"/>
        <joint name="R4_pitch" class="pitch"/>
        <geom name="R4_femur" class="femur"/>
        <geom name="R4_foot" class="tibia"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="L1_yaw_act" joint="L1_yaw" class="yaw"/>
    <position name="L1_pitch_act" joint="L1_pitch" class="pitch"/>
    <position name="L2_yaw_act" joint="L2_yaw" class="yaw"/>
    <position name="L2_pitch_act" joint="L2_pitch" class="pitch"/>
    <position name="L3_yaw_act" joint="L3_yaw" class="yaw"/>
    <position name="L3_pitch_act" joint="L3_pitch" class="pitch"/>
    <position name="L4_yaw_act" joint="L4_yaw" class="yaw"/>
    <position name="L4_pitch_act" joint="L4_pitch" class="pitch"/>
    <position name="R1_yaw_act" joint="R1_yaw" class="yaw"/>
    <position name="R1_pitch_act" joint="R1_pitch" class="pitch"/>
    <position name="R2_yaw_act" joint="R2_yaw" class="yaw"/>
    <position name="R2_pitch_act" joint="R2_pitch" class="pitch"/>
    <position name="R3_yaw_act" joint="R3_yaw" class="yaw"/>
    <position name="R3_pitch_act" joint="R3_pitch" class="pitch"/>
    <position name="R4_yaw_act" joint="R4_yaw" class="yaw"/>
    <position name="R4_pitch_act" joint="R4_pitch" class="pitch"/>
  </actuator>

  <sensor>
    <framequat name="torso_quat" objtype="site" objname="imu"/>
    <gyro name="torso_gyro" site="imu"/>
    <accelerometer name="torso_accel" site="imu"/>
  </sensor>

  <keyframe>
    <!-- standing on all eight feet, legs at the middle of their swing -->
    <key name="home" qpos="0 0 0.086 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0" ctrl="0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
