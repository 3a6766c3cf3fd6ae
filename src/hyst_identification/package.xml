<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hyst_identification</name>
  <version>0.1.0</version>
  <description>Offline identification and training whose output is model files: characterisation data sets, PSO, JA fit, NN inverse, LS-SVM, operator models, phaser design.</description>
  <maintainer email="bench@hyst-bench.org">hyst bench maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hyst_common</exec_depend>
  <exec_depend>hyst_controller_node</exec_depend>
  <exec_depend>hyst_experiments</exec_depend>
  <exec_depend>hyst_plant_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
