<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tsquad_controller</name>
  <version>0.1.0</version>
  <description>Exact linearisation, Gaussian memberships, LQR gains and the PDC control law (thesis ch. 3-4).</description>
  <maintainer email="tsquad@example.com">tsquad developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tsquad_dynamics</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-control</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <!-- node graph -->
  <exec_depend>tsquad_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
