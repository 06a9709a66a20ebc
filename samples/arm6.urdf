<?xml version="1.0"?>
<!-- A six-axis arm with a parallel gripper, primitive geometry only (meters, radians).
     Joints: six revolute (shoulder_pan ... wrist_roll), one prismatic finger
     (finger_left) and a mimic finger (finger_right follows finger_left).
     Commands to try are in samples/README.md (an XML comment cannot hold a double hyphen). -->
<robot name="arm6">
  <link name="base_link">
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.12" length="0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.12" length="0.1"/></geometry></collision>
  </link>
  <link name="shoulder_link">
    <visual><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.07" length="0.16"/></geometry></visual>
  </link>
  <link name="upper_arm_link">
    <visual><origin xyz="0 0 0.2"/><geometry><box size="0.08 0.08 0.4"/></geometry></visual>
  </link>
  <link name="forearm_link">
    <visual><origin xyz="0 0 0.175"/><geometry><box size="0.06 0.06 0.35"/></geometry></visual>
  </link>
  <link name="wrist_pitch_link">
    <visual><geometry><sphere radius="0.045"/></geometry></visual>
  </link>
  <link name="wrist_yaw_link">
    <visual><origin xyz="0 0 0.04" rpy="0 0 0.7853981633974483"/><geometry><box size="0.05 0.05 0.08"/></geometry></visual>
  </link>
  <link name="wrist_roll_link">
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.04" length="0.02"/></geometry></visual>
  </link>
  <link name="gripper_link">
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.12 0.04 0.04"/></geometry></visual>
  </link>
  <link name="finger_left">
    <visual><origin xyz="0 0 0.04"/><geometry><box size="0.01 0.02 0.08"/></geometry></visual>
  </link>
  <link name="finger_right">
    <visual><origin xyz="0 0 0.04"/><geometry><box size="0.01 0.02 0.08"/></geometry></visual>
  </link>
  <link name="tool0"/>

  <joint name="shoulder_pan" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="2"/>
  </joint>
  <joint name="shoulder_lift" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.16"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="100" velocity="2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="60" velocity="2"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm_link"/><child link="wrist_pitch_link"/>
    <origin xyz="0 0 0.35"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="20" velocity="3"/>
  </joint>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_pitch_link"/><child link="wrist_yaw_link"/>
    <origin xyz="0 0 0.045" rpy="0 0 1.5707963267948966"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="20" velocity="3"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist_yaw_link"/><child link="wrist_roll_link"/>
    <origin xyz="0 0 0.08" rpy="1.5707963267948966 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="3"/>
  </joint>
  <joint name="gripper_mount" type="fixed">
    <parent link="wrist_roll_link"/><child link="gripper_link"/>
    <origin xyz="0 -0.02 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <joint name="finger_left" type="prismatic">
    <parent link="gripper_link"/><child link="finger_left"/>
    <origin xyz="-0.01 0 0.04"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <joint name="finger_right" type="prismatic">
    <parent link="gripper_link"/><child link="finger_right"/>
    <origin xyz="0.01 0 0.04"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
    <mimic joint="finger_left" multiplier="1" offset="0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="gripper_link"/><child link="tool0"/>
    <origin xyz="0 0 0.12"/>
  </joint>
</robot>
