<?xml version="1.0"?>
<!-- Lets xacro (and xacrodoc, which walks up from the model file) resolve
     $(find cmrobot_urdf) without ROS. -->
<package format="3">
  <name>cmrobot_urdf</name>
  <version>0.1.0</version>
  <description>Xacro models of the CM palletizing robot, configurations A-D.</description>
  <maintainer email="cmrobot@example.invalid">cmrobot developers</maintainer>
  <license>MIT</license>
</package>
