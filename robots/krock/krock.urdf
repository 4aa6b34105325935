<?xml version="1.0"?>
<robot name="krock">
  <material name="body"><color rgba="0.15 0.45 0.25 1"/></material>
  <material name="leg"><color rgba="0.85 0.85 0.8 1"/></material>
  <material name="servo"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="head"><color rgba="0.1 0.3 0.15 1"/></material>
  <link name="front_girdle">
    <inertial><origin xyz="0.0215827 0 0"/><mass value="0.834"/><inertia ixx="0.00123142" iyy="0.00205799" izz="0.00282568" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.13 0.06"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.13 0.06"/></geometry></collision>
    <visual><origin xyz="0.09 0 0" rpy="0 0 0"/><geometry><box size="0.1 0.08 0.05"/></geometry><material name="head"/></visual>
    <collision><origin xyz="0.09 0 0" rpy="0 0 0"/><geometry><box size="0.1 0.08 0.05"/></geometry></collision>
  </link>
  <link name="hind_girdle">
    <inertial><origin xyz="0 0 0"/><mass value="0.634"/><inertia ixx="0.00108308" iyy="0.00061815" izz="0.00132083" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.13 0.06"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.09 0.13 0.06"/></geometry></collision>
  </link>
  <link name="trunk">
    <inertial><origin xyz="-0.123 0 0"/><mass value="0.909"/><inertia ixx="0.000842719" iyy="0.00325914" izz="0.00364358" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-0.123 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.09 0.055"/></geometry><material name="body"/></visual>
    <collision><origin xyz="-0.123 0 0" rpy="0 0 0"/><geometry><box size="0.2 0.09 0.055"/></geometry></collision>
  </link>
  <joint name="spine_front" type="revolute"><parent link="front_girdle"/><child link="trunk"/><origin xyz="-0.05 0 0"/><axis xyz="0 0 1"/><limit lower="-0.8" upper="0.8" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <joint name="spine_hind" type="revolute"><parent link="trunk"/><child link="hind_girdle"/><origin xyz="-0.296 0 0"/><axis xyz="0 0 1"/><limit lower="-0.8" upper="0.8" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lf_shoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="lf_pitch" type="revolute"><parent link="front_girdle"/><child link="lf_shoulder"/><origin xyz="0 0.0905 0"/><axis xyz="1 0 0"/><limit lower="-1.3" upper="1.3" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lf_upper">
    <inertial><origin xyz="0 0.0735 0"/><mass value="0.16"/><inertia ixx="0.00030108" iyy="2.592e-05" izz="0.00030108" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.0735 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.018" length="0.147"/></geometry><material name="leg"/></visual>
    <collision><origin xyz="0 0.0735 0" rpy="1.5708 0 0"/><geometry><capsule radius="0.018" length="0.081"/></geometry></collision>
  </link>
  <joint name="lf_yaw" type="revolute"><parent link="lf_shoulder"/><child link="lf_upper"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.4" upper="1.4" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lf_elbow">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="lf_roll" type="revolute"><parent link="lf_upper"/><child link="lf_elbow"/><origin xyz="0 0.147 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lf_lower">
    <inertial><origin xyz="0 0 -0.066"/><mass value="0.1"/><inertia ixx="0.0001501" iyy="0.0001501" izz="9.8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.066" rpy="0 0 0"/><geometry><cylinder radius="0.014" length="0.132"/></geometry><material name="leg"/></visual>
    <visual><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0 0 -0.056" rpy="0 0 0"/><geometry><capsule radius="0.014" length="0.064"/></geometry></collision>
    <collision><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    <contact><lateral_friction value="0.5"/></contact>
  </link>
  <joint name="lf_knee" type="revolute"><parent link="lf_elbow"/><child link="lf_lower"/><origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1.3" upper="1.5" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rf_shoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="rf_pitch" type="revolute"><parent link="front_girdle"/><child link="rf_shoulder"/><origin xyz="0 -0.0905 0"/><axis xyz="-1 0 0"/><limit lower="-1.3" upper="1.3" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rf_upper">
    <inertial><origin xyz="0 -0.0735 0"/><mass value="0.16"/><inertia ixx="0.00030108" iyy="2.592e-05" izz="0.00030108" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 -0.0735 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.018" length="0.147"/></geometry><material name="leg"/></visual>
    <collision><origin xyz="0 -0.0735 0" rpy="1.5708 0 0"/><geometry><capsule radius="0.018" length="0.081"/></geometry></collision>
  </link>
  <joint name="rf_yaw" type="revolute"><parent link="rf_shoulder"/><child link="rf_upper"/><origin xyz="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-1.4" upper="1.4" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rf_elbow">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="rf_roll" type="revolute"><parent link="rf_upper"/><child link="rf_elbow"/><origin xyz="0 -0.147 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rf_lower">
    <inertial><origin xyz="0 0 -0.066"/><mass value="0.1"/><inertia ixx="0.0001501" iyy="0.0001501" izz="9.8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.066" rpy="0 0 0"/><geometry><cylinder radius="0.014" length="0.132"/></geometry><material name="leg"/></visual>
    <visual><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0 0 -0.056" rpy="0 0 0"/><geometry><capsule radius="0.014" length="0.064"/></geometry></collision>
    <collision><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    <contact><lateral_friction value="0.5"/></contact>
  </link>
  <joint name="rf_knee" type="revolute"><parent link="rf_elbow"/><child link="rf_lower"/><origin xyz="0 0 0"/><axis xyz="-1 0 0"/><limit lower="-1.3" upper="1.5" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lh_shoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="lh_pitch" type="revolute"><parent link="hind_girdle"/><child link="lh_shoulder"/><origin xyz="0 0.0905 0"/><axis xyz="1 0 0"/><limit lower="-1.3" upper="1.3" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lh_upper">
    <inertial><origin xyz="0 0.0735 0"/><mass value="0.16"/><inertia ixx="0.00030108" iyy="2.592e-05" izz="0.00030108" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0.0735 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.018" length="0.147"/></geometry><material name="leg"/></visual>
    <collision><origin xyz="0 0.0735 0" rpy="1.5708 0 0"/><geometry><capsule radius="0.018" length="0.081"/></geometry></collision>
  </link>
  <joint name="lh_yaw" type="revolute"><parent link="lh_shoulder"/><child link="lh_upper"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.4" upper="1.4" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lh_elbow">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="lh_roll" type="revolute"><parent link="lh_upper"/><child link="lh_elbow"/><origin xyz="0 0.147 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="lh_lower">
    <inertial><origin xyz="0 0 -0.066"/><mass value="0.1"/><inertia ixx="0.0001501" iyy="0.0001501" izz="9.8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.066" rpy="0 0 0"/><geometry><cylinder radius="0.014" length="0.132"/></geometry><material name="leg"/></visual>
    <visual><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0 0 -0.056" rpy="0 0 0"/><geometry><capsule radius="0.014" length="0.064"/></geometry></collision>
    <collision><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    <contact><lateral_friction value="0.5"/></contact>
  </link>
  <joint name="lh_knee" type="revolute"><parent link="lh_elbow"/><child link="lh_lower"/><origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1.3" upper="1.5" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rh_shoulder">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="rh_pitch" type="revolute"><parent link="hind_girdle"/><child link="rh_shoulder"/><origin xyz="0 -0.0905 0"/><axis xyz="-1 0 0"/><limit lower="-1.3" upper="1.3" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rh_upper">
    <inertial><origin xyz="0 -0.0735 0"/><mass value="0.16"/><inertia ixx="0.00030108" iyy="2.592e-05" izz="0.00030108" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 -0.0735 0" rpy="1.5708 0 0"/><geometry><cylinder radius="0.018" length="0.147"/></geometry><material name="leg"/></visual>
    <collision><origin xyz="0 -0.0735 0" rpy="1.5708 0 0"/><geometry><capsule radius="0.018" length="0.081"/></geometry></collision>
  </link>
  <joint name="rh_yaw" type="revolute"><parent link="rh_shoulder"/><child link="rh_upper"/><origin xyz="0 0 0"/><axis xyz="0 0 -1"/><limit lower="-1.4" upper="1.4" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rh_elbow">
    <inertial><origin xyz="0 0 0"/><mass value="0.14"/><inertia ixx="2.85833e-05" iyy="3.79167e-05" izz="3.79167e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.035 0.035"/></geometry><material name="servo"/></visual>
  </link>
  <joint name="rh_roll" type="revolute"><parent link="rh_upper"/><child link="rh_elbow"/><origin xyz="0 -0.147 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
  <link name="rh_lower">
    <inertial><origin xyz="0 0 -0.066"/><mass value="0.1"/><inertia ixx="0.0001501" iyy="0.0001501" izz="9.8e-06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.066" rpy="0 0 0"/><geometry><cylinder radius="0.014" length="0.132"/></geometry><material name="leg"/></visual>
    <visual><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0 0 -0.056" rpy="0 0 0"/><geometry><capsule radius="0.014" length="0.064"/></geometry></collision>
    <collision><origin xyz="0 0 -0.132" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    <contact><lateral_friction value="0.5"/></contact>
  </link>
  <joint name="rh_knee" type="revolute"><parent link="rh_elbow"/><child link="rh_lower"/><origin xyz="0 0 0"/><axis xyz="-1 0 0"/><limit lower="-1.3" upper="1.5" effort="8" velocity="6.6"/><dynamics damping="0.05" friction="0.0"/></joint>
</robot>
