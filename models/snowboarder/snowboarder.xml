<!--
  Snowboarder (Poyart 2010, section 7): a board and a rider whose legs are attached to it.
  The board (free joint) slides on three capsules along its length; explicit contact pairs
  with the snow give anisotropic friction: small along the board, large across it. The rider
  stands sideways (board along x, facing +y, toe edge at +y). PD-actuated joints, 6 in all:
  the hip (2 DOF: bend toward toe/heel about x, twist about z, between pelvis and torso),
  each knee (1 DOF) and each ankle (1 DOF), all about the board's long axis x. The legs close
  a loop through the board: the left leg is the kinematic chain board - ankle - shin - knee -
  thigh, on which the pelvis sits rigidly; the right leg hangs from the pelvis by a passive
  hip hinge and its foot is welded to the board. Numbers and sources: README.md.
  Units: SI (m, kg, rad, N, N*m, s).
-->
<mujoco model="snowboarder">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="rider">
      <!-- the rider touches the snow and the bumps (contype 1), never itself (conaffinity 0) -->
      <geom type="capsule" contype="1" conaffinity="0" friction="0.6 0.005 0.0001"
            rgba="0.25 0.35 0.6 1"/>
      <joint damping="2.0" armature="0.02"/>
      <default class="leg_joint">
        <joint axis="1 0 0" range="-0.5 0.5"/>
        <position kp="1500" kv="60" forcerange="-400 400" ctrlrange="-0.5 0.5"/>
      </default>
      <default class="hip_joint">
        <joint range="-0.6 0.6"/>
        <position kp="800" kv="50" forcerange="-300 300" ctrlrange="-0.6 0.6"/>
      </default>
      <default class="passive_hip">
        <joint axis="1 0 0" range="-1.0 1.0" damping="5.0"/>
      </default>
    </default>
    <default class="snow">
      <pair condim="3" friction="0.03 0.8 0.005 0.0001 0.0001"/>
    </default>
    <default class="board">
      <!-- the board's running surface: contacts with the snow come only from the explicit
           pairs below (contype 2 does not meet the floor's conaffinity 1); bumps (conaffinity 3)
           it meets with its own low, isotropic friction (priority 1 wins the mix) -->
      <geom type="capsule" size="0.008" contype="2" conaffinity="0" priority="1"
            friction="0.05 0.005 0.0001" rgba="0.9 0.9 0.9 1"/>
    </default>
  </default>

  <worldbody>
    <!-- origin at the middle of the board's running surface -->
    <body name="board" pos="0 0 0">
      <freejoint name="root"/>
      <camera name="chase" pos="-4.0 -2.0 1.8" xyaxes="0.45 -0.89 0 0.3 0.15 0.94" mode="trackcom"/>
      <geom name="deck" type="box" size="0.66 0.13 0.0075" pos="0 0 0.0235" mass="3.5"
            contype="0" conaffinity="0" rgba="0.85 0.3 0.1 1"/>
      <!-- each edge is two capsules that meet at the waist, 2.5 cm narrower than the tips: a
           sidecut of radius L^2 / (8 depth) = 1.32^2 / 0.2 = 8.7 m, so that a board on its edge
           carves an arc toward that edge instead of sliding straight -->
      <geom name="toe_nose" class="board" fromto="0 0.10 0.008 0.66 0.125 0.008" mass="0.075"/>
      <geom name="toe_tail" class="board" fromto="-0.66 0.125 0.008 0 0.10 0.008" mass="0.075"/>
      <geom name="base" class="board" fromto="-0.66 0.00 0.008 0.66 0.00 0.008" mass="0.15"/>
      <geom name="heel_nose" class="board" fromto="0 -0.10 0.008 0.66 -0.125 0.008" mass="0.075"/>
      <geom name="heel_tail" class="board" fromto="-0.66 -0.125 0.008 0 -0.10 0.008" mass="0.075"/>
      <!-- the nose and tail turn up, so that the board rides onto bumps instead of stubbing -->
      <geom name="nose" class="board" type="box" size="0.06 0.12 0.006" pos="0.715 0 0.03"
            euler="0 -0.6 0" mass="0.05"/>
      <geom name="tail" class="board" type="box" size="0.06 0.12 0.006" pos="-0.715 0 0.03"
            euler="0 0.6 0" mass="0.05"/>
      <!-- left (rear) leg: the tree runs up it to the pelvis -->
      <body name="L_shin" pos="-0.26 0 0.07" childclass="rider">
        <joint name="L_ankle" class="leg_joint"/>
        <geom name="L_boot" type="box" size="0.06 0.14 0.035" mass="1.0"
              rgba="0.1 0.1 0.1 1"/>
        <geom name="L_shin" fromto="0 0 0 0.07 0.12 0.42" size="0.05" mass="4.0"/>
        <body name="L_thigh" pos="0.07 0.12 0.42">
          <joint name="L_knee" class="leg_joint"/>
          <geom name="L_thigh" fromto="0 0 0 0.07 -0.12 0.42" size="0.07" mass="8.0"/>
          <body name="pelvis" pos="0.07 -0.12 0.42">
            <geom name="pelvis" fromto="0 0 0 0.24 0 0" size="0.10" mass="10.0"
                  rgba="0.2 0.2 0.25 1"/>
            <body name="torso" pos="0.12 0 0.06">
              <joint name="hip_bend" class="hip_joint" axis="1 0 0"/>
              <joint name="hip_twist" class="hip_joint" axis="0 0 1"/>
              <geom name="torso" fromto="0 0 0.06 0 0 0.42" size="0.13" mass="28.0"
                    rgba="0.8 0.25 0.2 1"/>
              <geom name="arms" fromto="-0.55 0 0.40 0.55 0 0.40" size="0.04" mass="4.0"
                    rgba="0.8 0.25 0.2 1"/>
              <body name="head" pos="0 0 0.66">
                <geom name="head" type="sphere" size="0.11" mass="5.0" rgba="0.85 0.65 0.5 1"/>
              </body>
            </body>
            <!-- right (front) leg: hangs from the pelvis; its foot is welded to the board -->
            <body name="R_thigh" pos="0.24 0 0">
              <joint name="R_hip" class="passive_hip"/>
              <geom name="R_thigh" fromto="0 0 0 0.07 0.12 -0.42" size="0.07" mass="8.0"/>
              <body name="R_shin" pos="0.07 0.12 -0.42">
                <joint name="R_knee" class="leg_joint"/>
                <geom name="R_shin" fromto="0 0 0 0.07 -0.12 -0.42" size="0.05" mass="4.0"/>
                <body name="R_foot" pos="0.07 -0.12 -0.42">
                  <joint name="R_ankle" class="leg_joint"/>
                  <geom name="R_boot" type="box" size="0.06 0.14 0.035" mass="1.0"
                        rgba="0.1 0.1 0.1 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- the front binding: the right foot is welded to the board where it stands at home -->
    <weld name="front_binding" body1="R_foot" body2="board" solref="0.004 1" solimp="0.99 0.999 0.001"/>
  </equality>

  <contact>
    <!-- board on snow: low friction along the board (the capsule's axis, the contact's first
         tangent), high across it (the edges bite): mu = 0.03 along, 0.8 across -->
    <pair name="snow_toe_nose" geom1="toe_nose" geom2="floor" class="snow"/>
    <pair name="snow_toe_tail" geom1="toe_tail" geom2="floor" class="snow"/>
    <pair name="snow_base" geom1="base" geom2="floor" class="snow"/>
    <pair name="snow_heel_nose" geom1="heel_nose" geom2="floor" class="snow"/>
    <pair name="snow_heel_tail" geom1="heel_tail" geom2="floor" class="snow"/>
    <exclude body1="board" body2="L_shin"/>
    <exclude body1="board" body2="R_foot"/>
  </contact>

  <actuator>
    <position name="hip_bend_act" joint="hip_bend" class="hip_joint"/>
    <position name="hip_twist_act" joint="hip_twist" class="hip_joint"/>
    <position name="L_knee_act" joint="L_knee" class="leg_joint"/>
    <position name="R_knee_act" joint="R_knee" class="leg_joint"/>
    <position name="L_ankle_act" joint="L_ankle" class="leg_joint"/>
    <position name="R_ankle_act" joint="R_ankle" class="leg_joint"/>
  </actuator>

  <keyframe>
    <!-- standing on the board, sliding down the fall line (+x) at 3 m/s -->
    <key name="home" qpos="0 0 0 1 0 0 0  0 0 0 0 0 0 0" qvel="3 0 0 0 0 0  0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
