<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sumo_bridge</name>
  <version>0.1.0</version>
  <description>SUMO (libsumo) bridge node of ecolc: scenario generation, V2V/SPaT/ego publication, acceleration commands, run summary.</description>
  <maintainer email="ecolc@example.org">ecolc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ecolc_msgs</exec_depend>
  <exec_depend>ecolc_common</exec_depend>
  <exec_depend>ecolc_model</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-libsumo-pip</exec_depend>
  <exec_depend>python3-eclipse-sumo-pip</exec_depend>
  <exec_depend>python3-traci-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
