<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypenamespace="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>
    Stand-in for ROS 2 Jazzy's tf2_msgs, holding only TFMessage (the same definition, so the same
    type hash), for installs without a tf2_msgs wheel. tools/fwca builds it only when no
    tf2_msgs is installed; a plain colcon build in ros_ws/ never sees it, so it cannot shadow a
    real ROS install.
  </description>
  <maintainer email="dev@fwca.invalid">fwca developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
