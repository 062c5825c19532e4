<?xml version="1.0"?>
<!-- A small test robot: every joint type, mimic, primitives and a package:// mesh. -->
<robot name="toy">
  <link name="base">
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" velocity="1.5" effort="10"/>
  </joint>
  <link name="l1">
    <collision><origin xyz="0 0 0.15" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
  </link>
  <joint name="j2" type="continuous">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit velocity="2.0" effort="10"/>
  </joint>
  <link name="l2">
    <collision><origin xyz="0.1 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="2 0 0"/>
    <limit lower="0" upper="0.1" velocity="0.5" effort="10"/>
  </joint>
  <link name="l3">
    <collision><geometry><mesh filename="package://testpkg/meshes/cube.stl" scale="0.5 0.5 0.5"/></geometry></collision>
  </link>
  <joint name="finger_a" type="prismatic">
    <parent link="l3"/><child link="fa"/>
    <origin xyz="0 0.01 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.02" velocity="0.1" effort="1"/>
  </joint>
  <link name="fa"/>
  <joint name="finger_b" type="prismatic">
    <parent link="l3"/><child link="fb"/>
    <origin xyz="0 -0.01 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.02" velocity="0.1" effort="1"/>
    <mimic joint="finger_a" multiplier="1" offset="0.001"/>
  </joint>
  <link name="fb"/>
  <joint name="tool_joint" type="fixed">
    <parent link="l3"/><child link="tool"/>
    <origin xyz="0.05 0 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="tool"/>
</robot>
