<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hyst_experiments</name>
  <version>0.1.0</version>
  <description>Experiments on the bench: scenarios, the experiment runner, the batch path, run summaries and the analysis of bags (hyst_experiment, hyst_analyze).</description>
  <maintainer email="bench@hyst-bench.org">hyst bench maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hyst_common</exec_depend>
  <exec_depend>hyst_plant_node</exec_depend>
  <exec_depend>hyst_controller_node</exec_depend>
  <exec_depend>hyst_recorder</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
