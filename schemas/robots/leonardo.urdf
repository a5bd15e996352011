<?xml version="1.0"?>
<robot name="leonardo">
  <link name="base"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_torso_rotate"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_hip_front_back"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_hip_side_side"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_right_shoulder_rotate"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_right_shoulder_in_out"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_right_upper_arm"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_right_elbow"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_right_forearm"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="link_right_wrist"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <link name="right_hand"><inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="torso_rotate" type="revolute">
    <parent link="base"/><child link="link_torso_rotate"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="hip_front_back" type="revolute">
    <parent link="link_torso_rotate"/><child link="link_hip_front_back"/>
    <origin xyz="0 0 0.187071" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="hip_side_side" type="revolute">
    <parent link="link_hip_front_back"/><child link="link_hip_side_side"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_shoulder_rotate" type="revolute">
    <parent link="link_hip_side_side"/><child link="link_right_shoulder_rotate"/>
    <origin xyz="-0.071882 0 0" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_shoulder_in_out" type="revolute">
    <parent link="link_right_shoulder_rotate"/><child link="link_right_shoulder_in_out"/>
    <origin xyz="0 0 -0.034544" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_upper_arm" type="revolute">
    <parent link="link_right_shoulder_in_out"/><child link="link_right_upper_arm"/>
    <origin xyz="0 0 0" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_elbow" type="revolute">
    <parent link="link_right_upper_arm"/><child link="link_right_elbow"/>
    <origin xyz="0 0 -0.101346" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.4" upper="2.4" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_forearm" type="revolute">
    <parent link="link_right_elbow"/><child link="link_right_forearm"/>
    <origin xyz="0 0 0" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_wrist" type="revolute">
    <parent link="link_right_forearm"/><child link="link_right_wrist"/>
    <origin xyz="0 0 0.071374" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" velocity="3.0" effort="5.0"/>
  </joint>
  <joint name="right_hand_fixed" type="fixed">
    <parent link="link_right_wrist"/><child link="right_hand"/>
    <origin xyz="0.0381 0 0" rpy="0 0 0"/>
  </joint>
</robot>
