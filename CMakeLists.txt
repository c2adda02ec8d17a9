# traj_gen as one colcon package (build type ament_cmake): the interfaces and the Python package.
#
# Why one package: the repository root is the traj_gen package (package.xml, setup.py), and
# colcon never looks for packages inside a package it has found, so msg_defs/ (traj_gen_msgs)
# cannot be a colcon package of its own without moving the root's files (docs/ros.md, "Why one
# colcon package"). The interface packages stay whole ament packages with their own names
# and package.xml (traj_gen_msgs; tf2_msgs where it is missing): they are built here as CMake
# subprojects, so their names, type names and type hashes are the same as when scripts/
# bootstrap.sh builds them on their own (`cmake -S msg_defs`).
cmake_minimum_required(VERSION 3.16)
project(traj_gen)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)

# The subprojects first: each must parse its own package.xml (ament_package_xml() in the
# parent scope would make them take traj_gen's).
add_subdirectory(msg_defs)
# tf2_msgs is a dependency of a full ROS 2 install, but not among the PyPI wheels: build
# upstream's message definitions (third_party/tf2_msgs) only where it is missing, so an
# installed tf2_msgs is never shadowed.
find_package(tf2_msgs QUIET)
if(NOT tf2_msgs_FOUND)
  message(STATUS "tf2_msgs not found: building it from third_party/tf2_msgs")
  add_subdirectory(third_party/tf2_msgs)
endif()

# The interfaces' Python library exports the include folder of the numpy it is compiled
# against (rosidl_generator_py: target_include_directories(... PUBLIC
# ${Python3_NumPy_INCLUDE_DIRS})). With `make setup` run in a workspace's src/traj_gen, as
# docs/ros.md does, that numpy is in .venv/ inside this source tree, and CMake refuses to
# install an export that names a path in the source tree ("which is prefixed in the source
# directory"). Such paths are kept for this build only ($<BUILD_INTERFACE:...>): a package
# that links the installed library compiles against its own numpy, as rosidl does.
function(traj_gen_build_only_source_includes dir)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  set(mended "")
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "UTILITY")
      continue()
    endif()
    get_target_property(includes ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT includes)
      continue()
    endif()
    set(kept "")
    set(changed FALSE)
    foreach(path IN LISTS includes)
      string(FIND "${path}/" "${CMAKE_SOURCE_DIR}/" at)
      if(at EQUAL 0)
        list(APPEND kept "$<BUILD_INTERFACE:${path}>")
        set(changed TRUE)
      else()
        list(APPEND kept "${path}")
      endif()
    endforeach()
    if(changed)
      set_property(TARGET ${target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${kept}")
      list(APPEND mended ${target})
    endif()
  endforeach()
  if(mended)
    list(JOIN mended ", " mended)
    message(STATUS "include paths in the source tree, for this build only: ${mended}")
  endif()
endfunction()
traj_gen_build_only_source_includes(msg_defs)
if(NOT tf2_msgs_FOUND)
  traj_gen_build_only_source_includes(third_party/tf2_msgs)
endif()

ament_package_xml()
# The Python package, with the console scripts of setup.cfg in lib/traj_gen (`ros2 run`).
ament_python_install_package(${PROJECT_NAME} SCRIPTS_DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY config launch DESTINATION share/${PROJECT_NAME})
# The package finds its config/ (robots, solver settings, presets) next to itself, as in the
# source tree (the parent folder of traj_gen/): there too, or an installed planner knows no
# robot ("unknown robot 'monopod'; known: ").
install(DIRECTORY config DESTINATION ${PYTHON_INSTALL_DIR})

ament_package()
