<?xml version="1.0"?>
<!-- A light 3-DOF servo arm (yaw, shoulder pitch, elbow pitch) for the hexa_arm3 vehicle.
     Written for pregme (examples/vehicles/README.md gives the source or "E" of every number).
     Frames: z along the arm (hanging, the vehicle file mounts it z down), joints about z, y, y.
     Masses: STS3215-class serial-bus servos (55 g) with 3D-printed/aluminium brackets; the tool
     link is a small fixed gripper jaw. Inertias: solid cylinders/boxes of the link's size. -->
<robot name="arm3">
  <link name="arm3_base">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.075"/>
      <inertia ixx="2.6e-5" iyy="2.6e-5" izz="3.1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.05 0.04 0.04"/></geometry></collision>
  </link>
  <link name="shoulder">
    <inertial><origin xyz="0 0 0.018"/><mass value="0.070"/>
      <inertia ixx="1.9e-5" iyy="2.1e-5" izz="1.6e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.018"/><geometry><cylinder radius="0.02" length="0.035"/></geometry></collision>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0 0 0.085"/><mass value="0.075"/>
      <inertia ixx="1.15e-4" iyy="1.15e-4" izz="1.2e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.065"/><geometry><cylinder radius="0.018" length="0.13"/></geometry></collision>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0 0 0.055"/><mass value="0.060"/>
      <inertia ixx="6.3e-5" iyy="6.3e-5" izz="6.0e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.055"/><geometry><cylinder radius="0.015" length="0.11"/></geometry></collision>
  </link>
  <link name="jaw">
    <inertial><origin xyz="0 0 0.015"/><mass value="0.030"/>
      <inertia ixx="5.6e-6" iyy="4.3e-6" izz="3.3e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.015"/><geometry><box size="0.04 0.025 0.03"/></geometry></collision>
  </link>
  <link name="grasp_frame"/>
  <joint name="yaw" type="revolute">
    <parent link="arm3_base"/><child link="shoulder"/><origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.14" upper="3.14" effort="1.5" velocity="6"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/><origin xyz="0 0 0.035" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" effort="1.5" velocity="6"/>
  </joint>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0 0 0.13" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.6" upper="1.6" effort="1.5" velocity="6"/>
  </joint>
  <joint name="jaw_mount" type="fixed">
    <parent link="forearm"/><child link="jaw"/><origin xyz="0 0 0.11" rpy="0 0 0"/>
  </joint>
  <joint name="grasp_mount" type="fixed">
    <parent link="jaw"/><child link="grasp_frame"/><origin xyz="0 0 0.03" rpy="0 0 0"/>
  </joint>
</robot>
