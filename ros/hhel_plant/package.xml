<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hhel_plant</name>
  <version>0.1.0</version>
  <description>Simulated 8-axle heavy-haul locomotive of hhel (adhesion laws, drives, sensors, consist) and its plant and train nodes, stepping the graph in lock-step with sim time.</description>
  <maintainer email="maintainers@users.noreply.hhel.example">hhel maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hhel_core</exec_depend>
  <exec_depend>hhel_spec</exec_depend>
  <exec_depend>hhel_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
