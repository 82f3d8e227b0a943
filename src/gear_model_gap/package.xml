<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gear_model_gap</name>
  <version>0.1.0</version>
  <description>Model-gap workflow: compares the gear model (gear_sim_node) with a measurement on scale-free features computed with the diagnosis library (gear_diag_node), names the missing physical effects from a fitted effect library, and reports what stays unexplained; the gear-model-gap tool.</description>
  <maintainer email="maintainers@gear-monitoring.invalid">gear-monitoring maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gear_msgs_py</exec_depend>
  <exec_depend>gear_sim_node</exec_depend>
  <exec_depend>gear_diag_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
