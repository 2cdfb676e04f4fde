<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ros2_adapter</name>
  <version>0.1.0</version>
  <description>The ros2 command (run, topic, service, interface, bag) for venvs without ros2cli.</description>
  <maintainer email="dev@poi-swarm.invalid">PoI Swarm developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_adapter</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
