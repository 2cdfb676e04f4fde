<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>poi_chain</name>
  <version>0.1.0</version>
  <description>Per-robot py-evm chains, consensus engines (PoI, PoW, Clique-style PoA), the decision contract and gossip.</description>
  <maintainer email="dev@poi-swarm.invalid">PoI Swarm developers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
