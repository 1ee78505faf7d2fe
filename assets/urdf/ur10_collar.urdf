<?xml version="1.0"?>
<!-- UR-10 (CB3) with grasp's passive collar end effector.
     Written from Universal Robots' published standard DH table (a, d, alpha),
     link masses and centres of mass (DH page), inertias about the centre of mass
     (URSim figures, Universal Robots' ROS 2 description), joint limits from the
     UR10 manual (velocity) and the "max joint torques" article (effort).
     Frames: link i's frame is DH frame i-1 turned by theta_i and moved by d_i,
     so joint i's origin is Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i), its axis z, and
     wrist_3_link's frame is DH frame 6, the tool flange.
     Collision shapes are primitives. The end effector and the tool point are
     described in assets/end_effector.md. Generated once by hand; numbers are facts. -->
<robot name="ur10_collar">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0061" ixy="0" ixz="0" iyy="0.0061" iyz="0" izz="0.0112"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.038" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.076"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0.021 -0.027 0" rpy="0 0 0"/>
      <mass value="7.1"/>
      <inertia ixx="0.03408" ixy="0.00002" ixz="-0.00425" iyy="0.03529" iyz="0.00008" izz="0.02156"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.232 0 0.158" rpy="0 0 0"/>
      <mass value="12.7"/>
      <inertia ixx="0.02814" ixy="0.00005" ixz="-0.01561" iyy="0.77068" iyz="0.00002" izz="0.76943"/>
    </inertial>
    <collision>
      <origin xyz="-0.306 0 0.176" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.06" length="0.5"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.3323 0 0.068" rpy="0 0 0"/>
      <mass value="4.27"/>
      <inertia ixx="0.01014" ixy="0.00008" ixz="0.00916" iyy="0.30928" iyz="0" izz="0.30646"/>
    </inertial>
    <collision>
      <origin xyz="-0.286 0 0.04" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.045" length="0.47"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.11"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.018 0.007" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00296" ixy="-0.00001" ixz="0" iyy="0.00222" iyz="-0.00024" izz="0.00258"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.018 -0.007" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00296" ixy="-0.00001" ixz="0" iyy="0.00222" iyz="-0.00024" izz="0.00258"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 -0.026" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.00041" iyz="0" izz="0.00034"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="330" velocity="2.0944"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="330" velocity="2.0944"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.612 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="150" velocity="3.1416"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.5723 0 0.163941" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="56" velocity="3.1416"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.1157 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="56" velocity="3.1416"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0922 0" rpy="-1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="56" velocity="3.1416"/>
  </joint>
  <!-- The passive collar end effector (assets/end_effector.md): a square ring,
       inner width 0.058 m, walls 0.01 m thick and 0.05 m deep along the hole axis (flange x),
       its centre 0.14 m out along the flange z axis on a 0.03 x 0.03 m stem. -->
  <link name="end_effector">
    <inertial>
      <origin xyz="0 0 0.104145" rpy="0 0 0"/>
      <mass value="0.61263"/>
      <inertia ixx="0.00165" ixy="0" ixz="0" iyy="0.00165" iyz="0" izz="0.000409"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0505" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.101"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.034 0.14" rpy="0 0 0"/>
      <geometry><box size="0.05 0.01 0.078"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.034 0.14" rpy="0 0 0"/>
      <geometry><box size="0.05 0.01 0.078"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.174" rpy="0 0 0"/>
      <geometry><box size="0.05 0.058 0.01"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.106" rpy="0 0 0"/>
      <geometry><box size="0.05 0.058 0.01"/></geometry>
    </collision>
  </link>
  <joint name="end_effector_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="end_effector"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- The tool point: the collar's centre, where the cuboid's centre sits when it is held.
       A virtual frame: no mass, no shape (grasp reads it for kinematics and drops it from the physics). -->
  <link name="tool_point"/>
  <joint name="tool_point_joint" type="fixed">
    <parent link="end_effector"/>
    <child link="tool_point"/>
    <origin xyz="0 0 0.14" rpy="0 0 0"/>
  </joint>
</robot>
