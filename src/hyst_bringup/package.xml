<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hyst_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the hysteresis HIL bench: launch files, scenario parameter files and the controllers' model files.</description>
  <maintainer email="bench@hyst-bench.org">hyst bench maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hyst_plant_node</exec_depend>
  <exec_depend>hyst_controller_node</exec_depend>
  <exec_depend>hyst_recorder</exec_depend>
  <exec_depend>hyst_experiments</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
