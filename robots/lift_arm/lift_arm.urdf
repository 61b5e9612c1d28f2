<?xml version="1.0"?>
<!-- A mobile-manipulator-like arm for the level study (scripts/levels_study.py): a prismatic
     torso lift (0 to 0.4 m along z) carrying a 7-joint revolute arm of Panda-like geometry.
     Lengths in metres, angles in radians. -->
<robot name="lift_arm">
  <link name="base_link">
    <visual><origin xyz="0 0 0.15"/><geometry><box size="0.4 0.4 0.3"/></geometry></visual>
  </link>
  <link name="torso_link">
    <visual><origin xyz="0 0 0.2"/><geometry><box size="0.15 0.15 0.4"/></geometry></visual>
  </link>
  <link name="link1"><visual><geometry><cylinder radius="0.06" length="0.2"/></geometry></visual></link>
  <link name="link2"><visual><geometry><cylinder radius="0.06" length="0.12"/></geometry></visual></link>
  <link name="link3"><visual><geometry><cylinder radius="0.05" length="0.12"/></geometry></visual></link>
  <link name="link4"><visual><geometry><cylinder radius="0.05" length="0.12"/></geometry></visual></link>
  <link name="link5"><visual><geometry><cylinder radius="0.05" length="0.12"/></geometry></visual></link>
  <link name="link6"><visual><geometry><cylinder radius="0.04" length="0.1"/></geometry></visual></link>
  <link name="link7"><visual><geometry><cylinder radius="0.04" length="0.08"/></geometry></visual></link>
  <link name="tool0"/>

  <joint name="torso_lift_joint" type="prismatic">
    <parent link="base_link"/><child link="torso_link"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.4" effort="100" velocity="0.1"/>
  </joint>
  <joint name="arm_joint1" type="revolute">
    <parent link="torso_link"/><child link="link1"/>
    <origin xyz="0.1 0 0.45" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="87" velocity="2.1"/>
  </joint>
  <joint name="arm_joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.2" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.76" upper="1.76" effort="87" velocity="2.1"/>
  </joint>
  <joint name="arm_joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="87" velocity="2.1"/>
  </joint>
  <joint name="arm_joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.07" upper="-0.07" effort="87" velocity="2.1"/>
  </joint>
  <joint name="arm_joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="12" velocity="2.6"/>
  </joint>
  <joint name="arm_joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.02" upper="3.75" effort="12" velocity="2.6"/>
  </joint>
  <joint name="arm_joint7" type="revolute">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="12" velocity="2.6"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="link7"/><child link="tool0"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
</robot>
