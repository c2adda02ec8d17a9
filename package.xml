<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>traj_gen</name>
  <version>0.1.0</version>
  <description>
    Contact-implicit trajectory optimization of 3D legged robots (monopod, splayed-hip biped):
    SymPy Euler-Lagrange dynamics, a Pyomo MPCC with Radau collocation and an epsilon-relaxation
    ladder, planner and stitcher nodes, MCAP recording.
  </description>
  <maintainer email="traj-gen@example.org">traj_gen maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- One colcon package (CMakeLists.txt): it also builds the traj_gen_msgs interfaces
       (msg_defs/) and, where tf2_msgs is missing, upstream's tf2 messages (third_party/). -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>action_msgs</depend>
  <depend>tf2_msgs</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pyomo, casadi and mcap have no rosdep keys: pip installs them (requirements.txt). -->

  <test_depend>python3-pytest</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
