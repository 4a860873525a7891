<?xml version="1.0"?>
<!-- A small 4-legged robot for the URDF-character tests: a base and four legs of two
     revolute joints each (hip about z, knee about the leg's horizontal axis). Units: SI. -->
<robot name="quadruped">
  <link name="base">
    <inertial><mass value="0.8"/><inertia ixx="1.07e-3" iyy="2.77e-3" izz="3.63e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.2 0.12 0.04"/></geometry></collision>
  </link>
  <link name="fl_upper">
    <inertial><origin xyz="0 0.025 0"/><mass value="0.06"/><inertia ixx="1.4e-5" iyy="3e-6" izz="1.4e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0.025 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="fl_hip" type="revolute">
    <parent link="base"/><child link="fl_upper"/><origin xyz="0.08 0.06 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="fl_lower">
    <inertial><origin xyz="0 0 -0.035"/><mass value="0.04"/><inertia ixx="1.7e-5" iyy="1.7e-5" izz="1.3e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.035"/><geometry><cylinder radius="0.008" length="0.07"/></geometry></collision>
    <collision><origin xyz="0 0 -0.07"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="fl_knee" type="revolute">
    <parent link="fl_upper"/><child link="fl_lower"/><origin xyz="0 0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="fr_upper">
    <inertial><origin xyz="0 -0.025 0"/><mass value="0.06"/><inertia ixx="1.4e-5" iyy="3e-6" izz="1.4e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 -0.025 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="fr_hip" type="revolute">
    <parent link="base"/><child link="fr_upper"/><origin xyz="0.08 -0.06 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="fr_lower">
    <inertial><origin xyz="0 0 -0.035"/><mass value="0.04"/><inertia ixx="1.7e-5" iyy="1.7e-5" izz="1.3e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.035"/><geometry><cylinder radius="0.008" length="0.07"/></geometry></collision>
    <collision><origin xyz="0 0 -0.07"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="fr_knee" type="revolute">
    <parent link="fr_upper"/><child link="fr_lower"/><origin xyz="0 -0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="hl_upper">
    <inertial><origin xyz="0 0.025 0"/><mass value="0.06"/><inertia ixx="1.4e-5" iyy="3e-6" izz="1.4e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0.025 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="hl_hip" type="revolute">
    <parent link="base"/><child link="hl_upper"/><origin xyz="-0.08 0.06 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="hl_lower">
    <inertial><origin xyz="0 0 -0.035"/><mass value="0.04"/><inertia ixx="1.7e-5" iyy="1.7e-5" izz="1.3e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.035"/><geometry><cylinder radius="0.008" length="0.07"/></geometry></collision>
    <collision><origin xyz="0 0 -0.07"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="hl_knee" type="revolute">
    <parent link="hl_upper"/><child link="hl_lower"/><origin xyz="0 0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="hr_upper">
    <inertial><origin xyz="0 -0.025 0"/><mass value="0.06"/><inertia ixx="1.4e-5" iyy="3e-6" izz="1.4e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 -0.025 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="hr_hip" type="revolute">
    <parent link="base"/><child link="hr_upper"/><origin xyz="-0.08 -0.06 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
  <link name="hr_lower">
    <inertial><origin xyz="0 0 -0.035"/><mass value="0.04"/><inertia ixx="1.7e-5" iyy="1.7e-5" izz="1.3e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.035"/><geometry><cylinder radius="0.008" length="0.07"/></geometry></collision>
    <collision><origin xyz="0 0 -0.07"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="hr_knee" type="revolute">
    <parent link="hr_upper"/><child link="hr_lower"/><origin xyz="0 -0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8" effort="1.4" velocity="6"/><dynamics damping="0.234" friction="0.03"/>
  </joint>
</robot>
