<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>modalbrake</name>
  <version>0.1.0</version>
  <description>
    Fast, smooth, predictable braking manoeuvres for robot arms, planned in real time
    (C++17, no allocation in the control cycle), with the stopping trajectory, time and
    distance predicted before braking.
  </description>
  <maintainer email="modalbrake@users.noreply.github.com">modalbrake developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>cmake</buildtool_depend>
  <depend>eigen</depend>
  <!-- Optional: the robot model modalbrake::pinocchio is built where Pinocchio is found. -->
  <build_depend>pinocchio</build_depend>
  <test_depend>gtest</test_depend>

  <export>
    <build_type>cmake</build_type>
  </export>
</package>
