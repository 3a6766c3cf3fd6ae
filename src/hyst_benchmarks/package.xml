<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hyst_benchmarks</name>
  <version>0.1.0</version>
  <description>Benchmarks of the bench (make bench): ping-pong, lockstep loop, core step costs, recorder rate, wall-clock timing; writes docs/PERFORMANCE.md.</description>
  <maintainer email="bench@hyst-bench.org">hyst bench maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hyst_common</exec_depend>
  <exec_depend>hyst_plant_node</exec_depend>
  <exec_depend>hyst_controller_node</exec_depend>
  <exec_depend>hyst_recorder</exec_depend>
  <exec_depend>hyst_experiments</exec_depend>
  <exec_depend>hyst_identification</exec_depend>
  <exec_depend>hyst_results</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
