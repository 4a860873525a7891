<!--
  Cyclist (Poyart 2010, section 8): a bicycle and a rider with no legs and no crank,
  gliding down an incline. The frame carries the rear wheel and the fork, which turns
  about its own steering axis (tilted 18 degrees back, trail 6.6 cm); the handlebar sits
  rigidly on the fork and the front wheel is mounted on it. The rider's body sits rigidly
  on the frame. Each arm: a ball-and-socket shoulder (3 DOF), an elbow (1 DOF, the only
  actuated joints, PD), a hand of 2 DOF holding the bar end through an equality
  constraint, which closes the kinematic loop. Numbers and sources: README.md.
  Units: SI (m, kg, rad, N, N*m, s). Generated geometry is checked by tests/test_models.py.
-->
<mujoco model="cyclist">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="cyclist">
      <!-- bike and rider touch only the ground (contype 1, conaffinity 0) -->
      <geom contype="1" conaffinity="0" friction="1.0 0.005 0.0001" solref="0.004 1"/>
      <default class="limb">
        <geom type="capsule" rgba="0.85 0.65 0.5 1"/>
      </default>
      <default class="shoulder">
        <joint damping="2.0" armature="0.01"/>
      </default>
      <default class="wrist">
        <joint damping="0.5" armature="0.005" range="-1.0 1.0"/>
      </default>
      <default class="elbow">
        <joint damping="1.0" armature="0.02" range="-0.6 0.6"/>
        <position kp="120" kv="6" forcerange="-60 60" ctrlrange="-0.6 0.6"/>
      </default>
      <default class="wheel">
        <!-- axle damping stands in for rolling resistance and air drag: with the 3 degree
             incline it holds the speed near 5 m/s -->
        <joint damping="0.45" armature="0.0"/>
        <geom type="cylinder" size="0.35 0.012" zaxis="0 1 0" mass="1.5" rgba="0.15 0.15 0.15 1"
              friction="1.2 0.005 0.0001"/>
      </default>
      <default class="tube">
        <geom type="capsule" size="0.018" rgba="0.2 0.45 0.75 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- origin at the rear axle, 0.35 m (the wheel radius) above the ground -->
    <body name="frame" pos="0 0 0.35" childclass="cyclist">
      <freejoint name="root"/>
      <camera name="chase" pos="-3.0 -1.2 1.2" xyaxes="0.37 -0.93 0 0.3 0.12 0.95" mode="trackcom"/>
      <site name="imu" pos="0.4 0 0.4" size="0.02"/>
      <geom name="chain_stay" class="tube" fromto="0 0 0 0.42 0 -0.07" mass="1.2"/>
      <geom name="seat_tube" class="tube" fromto="0.42 0 -0.07 0.30 0 0.45" mass="1.5"/>
      <geom name="top_tube" class="tube" fromto="0.30 0 0.45 0.74 0 0.52" mass="1.5"/>
      <geom name="down_tube" class="tube" fromto="0.42 0 -0.07 0.79 0 0.40" mass="1.8"/>
      <geom name="seat_stay" class="tube" fromto="0 0 0 0.30 0 0.45" mass="1.0"/>
      <!-- the rider's body: pelvis, trunk (legs lumped in) and head, rigid on the frame -->
      <geom name="pelvis" type="capsule" fromto="0.26 -0.12 0.55 0.26 0.12 0.55" size="0.09"
            mass="25" rgba="0.3 0.3 0.35 1"/>
      <geom name="trunk" type="capsule" fromto="0.28 0 0.6 0.48 0 1.0" size="0.13" mass="30"
            rgba="0.8 0.2 0.2 1"/>
      <geom name="head" type="sphere" pos="0.58 0 1.18" size="0.11" mass="5"
            rgba="0.85 0.65 0.5 1"/>
      <body name="rear_wheel" pos="0 0 0">
        <joint name="rear_axle" class="wheel" axis="0 1 0"/>
        <geom name="rear_tire" class="wheel"/>
      </body>
      <body name="fork" pos="0.8027 0.0000 0.4616" euler="0 -0.314159 0">
        <joint name="steer" axis="0 0 1" range="-1.2 1.2" damping="0.3" armature="0.01"/>
        <geom name="fork_blade" class="tube" fromto="0 0 0.12 0.0450 0.0000 -0.5000" mass="1.0"/>
        <geom name="stem" class="tube" fromto="0 0 0.12 -0.0600 0.0000 0.1600" mass="0.3"/>
        <geom name="handlebar" type="capsule" fromto="-0.06 -0.28 0.16 -0.06 0.28 0.16"
              size="0.015" mass="0.5" rgba="0.6 0.6 0.6 1"/>
        <site name="bar_left" pos="-0.06 0.28 0.16" size="0.01"/>
        <site name="bar_right" pos="-0.06 -0.28 0.16" size="0.01"/>
        <body name="front_wheel" pos="0.0450 0.0000 -0.5000">
          <joint name="front_axle" class="wheel" axis="0 1 0"/>
          <geom name="front_tire" class="wheel"/>
        </body>
      </body>
      <body name="L_upper_arm" pos="0.5000 0.1900 1.0200">
        <joint name="L_shoulder" type="ball" class="shoulder"/>
        <geom name="L_upper_arm" class="limb" fromto="0 0 0 -0.0186 0.1583 -0.2423" size="0.045" mass="2.0"/>
        <body name="L_forearm" pos="-0.0186 0.1583 -0.2423">
          <joint name="L_elbow" class="elbow" axis="-0.5765 -0.7036 -0.4154"/>
          <geom name="L_forearm" class="limb" fromto="0 0 0 0.2148 -0.0683 -0.1825" size="0.035" mass="1.5"/>
          <body name="L_hand" pos="0.2148 -0.0683 -0.1825">
            <joint name="L_wrist_flex" class="wrist" axis="0 1 0"/>
            <joint name="L_wrist_twist" class="wrist" axis="0 0 1"/>
            <geom name="L_hand" class="limb" type="sphere" size="0.04" mass="0.5"/>
          </body>
        </body>
      </body>
      <body name="R_upper_arm" pos="0.5000 -0.1900 1.0200">
        <joint name="R_shoulder" type="ball" class="shoulder"/>
        <geom name="R_upper_arm" class="limb" fromto="0 0 0 -0.0186 -0.1583 -0.2423" size="0.045" mass="2.0"/>
        <body name="R_forearm" pos="-0.0186 -0.1583 -0.2423">
          <joint name="R_elbow" class="elbow" axis="0.5765 -0.7036 0.4154"/>
          <geom name="R_forearm" class="limb" fromto="0 0 0 0.2148 0.0683 -0.1825" size="0.035" mass="1.5"/>
          <body name="R_hand" pos="0.2148 0.0683 -0.1825">
            <joint name="R_wrist_flex" class="wrist" axis="0 1 0"/>
            <joint name="R_wrist_twist" class="wrist" axis="0 0 1"/>
            <geom name="R_hand" class="limb" type="sphere" size="0.04" mass="0.5"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- the hands hold the bar ends: ball-joint constraints that close the loop -->
    <connect name="left_grip" body1="L_hand" body2="fork" anchor="0 0 0"/>
    <connect name="right_grip" body1="R_hand" body2="fork" anchor="0 0 0"/>
  </equality>

  <actuator>
    <position name="L_elbow_act" joint="L_elbow" class="elbow"/>
    <position name="R_elbow_act" joint="R_elbow" class="elbow"/>
  </actuator>

  <sensor>
    <framequat name="frame_quat" objtype="site" objname="imu"/>
    <velocimeter name="frame_velocity" site="imu"/>
  </sensor>

  <keyframe>
    <!-- upright, rolling at 4 m/s (wheels at v / r = 11.43 rad/s), pushed sideways at 0.2 rad/s
         so that a bicycle which does not balance falls -->
    <key name="home" qpos="0 0 0.35 1 0 0 0  0  0 0  1 0 0 0 0 0 0  1 0 0 0 0 0 0"
         qvel="4 0 0 0.2 0 0  11.428571  0  11.428571  0 0 0 0 0 0  0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
