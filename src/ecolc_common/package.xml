<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ecolc_common</name>
  <version>0.1.0</version>
  <description>Shared by the ecolc packages: rclpy helpers of the nodes (QoS, parameters, diagnostics), message conversions used by several packages, and pure helpers the rclpy-free cores import (schedule, source gate, message authentication, command-line errors).</description>
  <maintainer email="ecolc@example.org">ecolc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ecolc_msgs</exec_depend>
  <exec_depend>ecolc_model</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
