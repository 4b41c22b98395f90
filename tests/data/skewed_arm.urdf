<?xml version="1.0"?>
<!-- A five-joint arm written to exercise from_urdf: rotated joint origins, rotated inertial
     frames, skewed (and unnormalised) axes, a continuous and a prismatic joint, a fixed link in
     the middle of the chain, a gripper branch (a prismatic finger and a mimic finger), a sensor
     fixed to a moving link, a tool frame behind a fixed joint, and a base link rotated against
     the root. Every inertia satisfies the triangle inequality. -->
<robot name="skewed_arm">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0.1 -0.05 0.3" rpy="0.1 -0.2 0.3"/>
  </joint>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="l1"/>
    <origin xyz="0.02 0.01 0.2" rpy="0.3 -0.2 0.5"/>
    <axis xyz="0.2 0.3 1"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="2"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.01 0.02 0.1" rpy="0.4 0.1 -0.3"/>
      <mass value="3.0"/>
      <inertia ixx="0.020" ixy="0.002" ixz="-0.001" iyy="0.025" iyz="0.003" izz="0.015"/>
    </inertial>
  </link>

  <joint name="j2" type="continuous">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.05 0.1 0.3" rpy="-1.2 0.4 0.1"/>
    <axis xyz="1 -1 0.5"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.15 -0.02 0.03" rpy="-0.7 1.1 0.2"/>
      <mass value="2.5"/>
      <inertia ixx="0.004" ixy="-0.0005" ixz="0.0003" iyy="0.030" iyz="0.0002" izz="0.029"/>
    </inertial>
  </link>

  <joint name="j3" type="prismatic">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.3 0.0 0.02" rpy="0.0 0.5 -0.4"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-0.1" upper="0.3" effort="100" velocity="0.5"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0.0 0.05 0.08" rpy="0.2 0.3 0.4"/>
      <mass value="1.2"/>
      <inertia ixx="0.006" ixy="0.0004" ixz="0" iyy="0.005" iyz="-0.0006" izz="0.004"/>
    </inertial>
  </link>
  <!-- a fixed link in the middle of the chain: folded into l3 -->
  <joint name="l3_extension" type="fixed">
    <parent link="l3"/>
    <child link="l3b"/>
    <origin xyz="0.0 0.1 0.15" rpy="1.0 -0.3 0.2"/>
  </joint>
  <link name="l3b">
    <inertial>
      <origin xyz="0.02 0 0.01" rpy="0 0.6 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0004"/>
    </inertial>
  </link>

  <joint name="j4" type="revolute">
    <parent link="l3b"/>
    <child link="l4"/>
    <origin xyz="0.05 0.0 0.1" rpy="0 0 0.8"/>
    <axis xyz="0.3 -0.2 -1"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="3"/>
  </joint>
  <link name="l4">
    <inertial>
      <origin xyz="0.01 -0.01 0.06" rpy="-0.5 0.2 0.9"/>
      <mass value="0.9"/>
      <inertia ixx="0.0021" ixy="0.0001" ixz="0.0002" iyy="0.0019" iyz="-0.0001" izz="0.0012"/>
    </inertial>
  </link>
  <!-- a sensor fixed to l4: lumped into it -->
  <joint name="sensor_mount" type="fixed">
    <parent link="l4"/>
    <child link="sensor"/>
    <origin xyz="0.04 0.03 0.02" rpy="0.5 0.5 0.5"/>
  </joint>
  <link name="sensor">
    <inertial>
      <origin xyz="0 0 0.01"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.00005"/>
    </inertial>
  </link>

  <joint name="j5" type="revolute">
    <parent link="l4"/>
    <child link="l5"/>
    <origin xyz="0.0 0.02 0.12" rpy="0.3 0.0 -0.6"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="4"/>
  </joint>
  <link name="l5">
    <inertial>
      <mass value="0.6"/>
      <inertia ixx="0.0009" ixy="0.00005" ixz="0" iyy="0.0008" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <!-- the gripper: a prismatic finger and a mimic finger, locked at zero and lumped into l5 -->
  <joint name="finger_joint" type="prismatic">
    <parent link="l5"/>
    <child link="finger"/>
    <origin xyz="0.0 0.02 0.05" rpy="0 0 0.3"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <link name="finger">
    <inertial>
      <origin xyz="0 0.01 0.02" rpy="0.1 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000005"/>
    </inertial>
  </link>
  <joint name="finger_mimic" type="prismatic">
    <parent link="l5"/>
    <child link="finger2"/>
    <origin xyz="0.0 -0.02 0.05" rpy="0 0 -0.3"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
    <mimic joint="finger_joint"/>
  </joint>
  <link name="finger2">
    <inertial>
      <origin xyz="0 -0.01 0.02" rpy="-0.1 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000005"/>
    </inertial>
  </link>
  <!-- the tool frame, behind a fixed joint -->
  <joint name="tcp_joint" type="fixed">
    <parent link="l5"/>
    <child link="tcp"/>
    <origin xyz="0.01 0.0 0.09" rpy="0.2 -0.4 1.3"/>
  </joint>
  <link name="tcp"/>
</robot>
