<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>experiment_manager</name>
  <version>0.1.0</version>
  <description>Sweeps, consensus detection, results, rosbag recording, analysis, plots and the dashboard.</description>
  <maintainer email="dev@poi-swarm.invalid">PoI Swarm developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>poi_interfaces</exec_depend>
  <exec_depend>arena_sim</exec_depend>
  <exec_depend>epuck_agent</exec_depend>
  <exec_depend>swarm_controller</exec_depend>
  <exec_depend>poi_chain</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
