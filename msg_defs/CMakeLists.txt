cmake_minimum_required(VERSION 3.16)
project(traj_gen_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ContactState.msg"
  "msg/ContactStates.msg"
  "msg/PlanRequest.msg"
  "msg/SolveStats.msg"
  "msg/StageStats.msg"
  "srv/PlanTrajectory.srv"
  "srv/StitchTrajectories.srv"
  "action/PlanTrajectory.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
