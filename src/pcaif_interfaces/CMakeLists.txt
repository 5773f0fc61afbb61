cmake_minimum_required(VERSION 3.16)
project(pcaif_interfaces C CXX)

# The graph's own interfaces: the WriteLetter action (one episode: goal, per-step feedback, result).
# Built by colcon in ros_ws/ with the ROS 2 Jazzy wheels of the venv (scripts/build_ws.sh).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)

# The wheels' exported *__rosidl_generator_py targets name the wheel builder's Python include
# directory, absent here: CMake stops on it. Point them at this machine's Python headers.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
foreach(_dep action_msgs builtin_interfaces unique_identifier_msgs service_msgs)
  if(TARGET ${_dep}::${_dep}__rosidl_generator_py)
    set_target_properties(${_dep}::${_dep}__rosidl_generator_py PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "action/WriteLetter.action"
  DEPENDENCIES action_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
