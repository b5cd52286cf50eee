<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tsquad_bringup</name>
  <version>0.1.0</version>
  <description>Bringup of the tsquad fleet: the fleet description, `tsquad launch` and launch/formation.launch.py built from it, graph monitor, MCAP recorder, clock and composed nodes, the tsquad command; installs the repository's config/.</description>
  <maintainer email="tsquad@example.com">tsquad developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tsquad_formation</exec_depend>
  <exec_depend>tsquad_controller</exec_depend>
  <exec_depend>tsquad_dynamics</exec_depend>
  <exec_depend>tsquad_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
