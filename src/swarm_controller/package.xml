<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_controller</name>
  <version>0.1.0</version>
  <description>Swarm controller service node: enrollment, certificates, revocation.</description>
  <maintainer email="dev@poi-swarm.invalid">PoI Swarm developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>poi_interfaces</exec_depend>
  <exec_depend>poi_chain</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
