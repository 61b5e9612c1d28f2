<robot name="space_arm">
  <link name="link0">
    <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><cylinder radius="0.12" length="0.10"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
  </link>
  <link name="link1">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
    <visual><origin xyz="0 0 0.2" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.4"/></geometry><material name="link"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="link0"/><child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="1"/>
  </joint>
  <link name="link2">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
    <visual><origin xyz="0.6 0 0.0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.045" length="1.2"/></geometry><material name="link"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.0 0.0 0.4" rpy="1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="1"/>
  </joint>
  <link name="link3">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
    <visual><origin xyz="0.55 0 0.0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.045" length="1.1"/></geometry><material name="link"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="1.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6179938779914944" upper="2.6179938779914944" effort="100" velocity="1"/>
  </joint>
  <link name="link4">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.2"/></geometry><material name="link"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="1.1 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="1"/>
  </joint>
  <link name="link5">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
    <visual><origin xyz="0 0 0.125" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.25"/></geometry><material name="link"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0.0 0.0 0.2" rpy="1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="1"/>
  </joint>
  <link name="link6">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
    <visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.2"/></geometry><material name="link"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0.0 0.0 0.25" rpy="-1.5707963267948966 -0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="1"/>
  </joint>
  <link name="camera">
    <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><box size="0.08 0.08 0.10"/></geometry><material name="camera"><color rgba="0.15 0.15 0.15 1"/></material></visual>
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder radius="0.025" length="0.04"/></geometry><material name="joint"><color rgba="0.20 0.35 0.70 1"/></material></visual>
  </link>
  <joint name="camera_mount" type="fixed">
    <parent link="link6"/><child link="camera"/>
    <origin xyz="0.0 0.0 0.2" rpy="0.0 -0.0 0.0"/>
  </joint>
</robot>
