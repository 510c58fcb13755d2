<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ecolc_system</name>
  <version>0.1.0</version>
  <description>Runs the ecolc node graph in one process (demo, tests, evaluation) on an isolated DDS domain.</description>
  <maintainer email="ecolc@example.org">ecolc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ecolc_bag</exec_depend>
  <exec_depend>ecolc_common</exec_depend>
  <exec_depend>ecolc_model</exec_depend>
  <exec_depend>ecolc_msgs</exec_depend>
  <exec_depend>sumo_bridge</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
