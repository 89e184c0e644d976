cmake_minimum_required(VERSION 3.19)
project(hrc_interfaces)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ArmCapsule.msg"
  "msg/HumanArms.msg"
  "msg/Skeleton.msg"
  "msg/TaskObject.msg"
  "msg/TaskObjectArray.msg"
  "msg/StepRecord.msg"
  "msg/SimSafety.msg"
  "srv/ResetEpisode.srv"
  "srv/GripperCommand.srv"
  "action/ExecuteTask.action"
  "action/StandBy.action"
  DEPENDENCIES std_msgs geometry_msgs action_msgs
)

# hrc_domain: the pure-Python domain contract (robot model, value types, the cell) that every
# package shares. It lives here because every package already depends on hrc_interfaces, and a
# robot-side install must not pull in the simulator.
ament_python_install_package(hrc_domain)
install(DIRECTORY hrc_domain/cells DESTINATION share/${PROJECT_NAME})

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# The PyPI ros-jazzy-* wheels export include directories of the interpreter they were built
# with (/opt/python/cp3XY-cp3XY/...: Python headers, numpy's include dir). Those paths do not
# exist here, so CMake refuses to generate. Rewrite them to this interpreter's directories once
# every imported target exists. On a normal ROS install no path starts with /opt/python/ and
# this is a no-op.
include(cmake/fix_wheel_include_dirs.cmake)
cmake_language(DEFER DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} CALL hrc_fix_wheel_include_dirs)
