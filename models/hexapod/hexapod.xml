<!--
  hexapod: imported from hexapod.x3d by `sim2real import-x3d` (sim2real 0.1.0).
  Edit the X3D file and import it again rather than this file.
  Units: SI (m, kg, rad, N*m, s). Servo model: default class 'servo'.
-->
<mujoco model="hexapod">
  <compiler angle="radian" autolimits="true" />
  <default>
    <default class="hexapod">
      <geom contype="1" conaffinity="1" friction="1.0 0.005 0.0001" solref="0.004 1" />
      <default class="servo">
        <joint damping="0.234" armature="0.0053" frictionloss="0.03" />
        <position kp="5.16" kv="0.26" forcerange="-1.4 1.4" />
      </default>
    </default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 0.09" childclass="hexapod">
      <freejoint name="root" />
      <geom name="torso" type="box" size="0.12 0.07 0.02" mass="1" rgba="0.3 0.35 0.45 1" />
      <body name="head" pos="0.12 0 0.01">
        <geom name="head" type="sphere" size="0.025" pos="0.005 0 0" density="500" rgba="0.8 0.2 0.2 1" />
      </body>
      <body name="L1_femur" pos="0.09 0.07 0" quat="0.92388 0 0 0.382683">
        <joint name="L1_yaw" class="servo" axis="0 0 1" range="-0.5 0.5" />
        <joint name="L1_pitch" class="servo" axis="0 1 0" range="-0.6 0.6" />
        <geom name="L1_femur" type="cylinder" size="0.009 0.035" pos="0.035 0 0" quat="0.707107 0 0.707107 0" mass="0.075" rgba="0.85 0.55 0.2 1" />
        <body name="L1_tibia" pos="0.07 0 0" quat="0.707107 -0.707107 0 0">
          <joint name="L1_knee" class="servo" axis="0 0 1" range="-0.8 0.8" />
          <geom name="L1_tibia" type="cylinder" size="0.008 0.040954" pos="0.0125 0.039 0" quat="0.109222 0.109222 0.69862 0.69862" density="1240" rgba="0.25 0.25 0.3 1" />
          <geom name="L1_foot" type="sphere" size="0.012" pos="0.025 0.078 0" density="1240" rgba="0.25 0.25 0.3 1" />
        </body>
      </body>
      <body name="L2_femur" pos="0 0.07 0" quat="0.707107 0 0 0.707107">
        <joint name="L2_yaw" class="servo" axis="0 0 1" range="-0.5 0.5" />
        <joint name="L2_pitch" class="servo" axis="0 1 0" range="-0.6 0.6" />
        <geom name="L2_femur" type="cylinder" size="0.009 0.035" pos="0.035 0 0" quat="0.707107 0 0.707107 0" mass="0.075" rgba="0.85 0.55 0.2 1" />
        <body name="L2_tibia" pos="0.07 0 0" quat="0.707107 -0.707107 0 0">
          <joint name="L2_knee" class="servo" axis="0 0 1" range="-0.8 0.8" />
          <geom name="L2_tibia" type="cylinder" size="0.008 0.040954" pos="0.0125 0.039 0" quat="0.109222 0.109222 0.69862 0.69862" density="1240" rgba="0.25 0.25 0.3 1" />
          <geom name="L2_foot" type="sphere" size="0.012" pos="0.025 0.078 0" density="1240" rgba="0.25 0.25 0.3 1" />
        </body>
      </body>
      <body name="L3_femur" pos="-0.09 0.07 0" quat="0.382684 0 0 0.923879">
        <joint name="L3_yaw" class="servo" axis="0 0 1" range="-0.5 0.5" />
        <joint name="L3_pitch" class="servo" axis="0 1 0" range="-0.6 0.6" />
        <geom name="L3_femur" type="cylinder" size="0.009 0.035" pos="0.035 0 0" quat="0.707107 0 0.707107 0" mass="0.075" rgba="0.85 0.55 0.2 1" />
        <body name="L3_tibia" pos="0.07 0 0" quat="0.707107 -0.707107 0 0">
          <joint name="L3_knee" class="servo" axis="0 0 1" range="-0.8 0.8" />
          <geom name="L3_tibia" type="cylinder" size="0.008 0.040954" pos="0.0125 0.039 0" quat="0.109222 0.109222 0.69862 0.69862" density="1240" rgba="0.25 0.25 0.3 1" />
          <geom name="L3_foot" type="sphere" size="0.012" pos="0.025 0.078 0" density="1240" rgba="0.25 0.25 0.3 1" />
        </body>
      </body>
      <body name="R1_femur" pos="0.09 -0.07 0" quat="0.92388 0 0 -0.382683">
        <joint name="R1_yaw" class="servo" axis="0 0 1" range="-0.5 0.5" />
        <joint name="R1_pitch" class="servo" axis="0 1 0" range="-0.6 0.6" />
        <geom name="R1_femur" type="cylinder" size="0.009 0.035" pos="0.035 0 0" quat="0.707107 0 0.707107 0" mass="0.075" rgba="0.85 0.55 0.2 1" />
        <body name="R1_tibia" pos="0.07 0 0" quat="0.707107 -0.707107 0 0">
          <joint name="R1_knee" class="servo" axis="0 0 1" range="-0.8 0.8" />
          <geom name="R1_tibia" type="cylinder" size="0.008 0.040954" pos="0.0125 0.039 0" quat="0.109222 0.109222 0.69862 0.69862" density="1240" rgba="0.25 0.25 0.3 1" />
          <geom name="R1_foot" type="sphere" size="0.012" pos="0.025 0.078 0" density="1240" rgba="0.25 0.25 0.3 1" />
        </body>
      </body>
      <body name="R2_femur" pos="0 -0.07 0" quat="0.707107 0 0 -0.707107">
        <joint name="R2_yaw" class="servo" axis="0 0 1" range="-0.5 0.5" />
        <joint name="R2_pitch" class="servo" axis="0 1 0" range="-0.6 0.6" />
        <geom name="R2_femur" type="cylinder" size="0.009 0.035" pos="0.035 0 0" quat="0.707107 0 0.707107 0" mass="0.075" rgba="0.85 0.55 0.2 1" />
        <body name="R2_tibia" pos="0.07 0 0" quat="0.707107 -0.707107 0 0">
          <joint name="R2_knee" class="servo" axis="0 0 1" range="-0.8 0.8" />
          <geom name="R2_tibia" type="cylinder" size="0.008 0.040954" pos="0.0125 0.039 0" quat="0.109222 0.109222 0.69862 0.69862" density="1240" rgba="0.25 0.25 0.3 1" />
          <geom name="R2_foot" type="sphere" size="0.012" pos="0.025 0.078 0" density="1240" rgba="0.25 0.25 0.3 1" />
        </body>
      </body>
      <body name="R3_femur" pos="-0.09 -0.07 0" quat="0.382684 0 0 -0.923879">
        <joint name="R3_yaw" class="servo" axis="0 0 1" range="-0.5 0.5" />
        <joint name="R3_pitch" class="servo" axis="0 1 0" range="-0.6 0.6" />
        <geom name="R3_femur" type="cylinder" size="0.009 0.035" pos="0.035 0 0" quat="0.707107 0 0.707107 0" mass="0.075" rgba="0.85 0.55 0.2 1" />
        <body name="R3_tibia" pos="0.07 0 0" quat="0.707107 -0.707107 0 0">
          <joint name="R3_knee" class="servo" axis="0 0 1" range="-0.8 0.8" />
          <geom name="R3_tibia" type="cylinder" size="0.008 0.040954" pos="0.0125 0.039 0" quat="0.109222 0.109222 0.69862 0.69862" density="1240" rgba="0.25 0.25 0.3 1" />
          <geom name="R3_foot" type="sphere" size="0.012" pos="0.025 0.078 0" density="1240" rgba="0.25 0.25 0.3 1" />
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="L1_yaw_act" joint="L1_yaw" class="servo" ctrlrange="-0.5 0.5" />
    <position name="L1_pitch_act" joint="L1_pitch" class="servo" ctrlrange="-0.6 0.6" />
    <position name="L1_knee_act" joint="L1_knee" class="servo" ctrlrange="-0.8 0.8" />
    <position name="L2_yaw_act" joint="L2_yaw" class="servo" ctrlrange="-0.5 0.5" />
    <position name="L2_pitch_act" joint="L2_pitch" class="servo" ctrlrange="-0.6 0.6" />
    <position name="L2_knee_act" joint="L2_knee" class="servo" ctrlrange="-0.8 0.8" />
    <position name="L3_yaw_act" joint="L3_yaw" class="servo" ctrlrange="-0.5 0.5" />
    <position name="L3_pitch_act" joint="L3_pitch" class="servo" ctrlrange="-0.6 0.6" />
    <position name="L3_knee_act" joint="L3_knee" class="servo" ctrlrange="-0.8 0.8" />
    <position name="R1_yaw_act" joint="R1_yaw" class="servo" ctrlrange="-0.5 0.5" />
    <position name="R1_pitch_act" joint="R1_pitch" class="servo" ctrlrange="-0.6 0.6" />
    <position name="R1_knee_act" joint="R1_knee" class="servo" ctrlrange="-0.8 0.8" />
    <position name="R2_yaw_act" joint="R2_yaw" class="servo" ctrlrange="-0.5 0.5" />
    <position name="R2_pitch_act" joint="R2_pitch" class="servo" ctrlrange="-0.6 0.6" />
    <position name="R2_knee_act" joint="R2_knee" class="servo" ctrlrange="-0.8 0.8" />
    <position name="R3_yaw_act" joint="R3_yaw" class="servo" ctrlrange="-0.5 0.5" />
    <position name="R3_pitch_act" joint="R3_pitch" class="servo" ctrlrange="-0.6 0.6" />
    <position name="R3_knee_act" joint="R3_knee" class="servo" ctrlrange="-0.8 0.8" />
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0 0.09 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0" ctrl="0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0" />
  </keyframe>
</mujoco>
