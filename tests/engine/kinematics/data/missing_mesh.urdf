<?xml version="1.0"?>
<robot name="bad">
  <link name="a"><collision><geometry><mesh filename="meshes/nothing_here.stl"/></geometry></collision></link>
</robot>
