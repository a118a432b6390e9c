cmake_minimum_required(VERSION 3.8)
project(symtrack_ros NONE)
find_package(ament_cmake REQUIRED)
# `ros2 run` / launch look for executables in lib/<package>/: install a wrapper that execs the
# cargo-built binary (SYMTRACK_BIN, default: `symtrack` on PATH) with the --ros-args tail.
install(PROGRAMS scripts/symtrack_node DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY launch DESTINATION share/${PROJECT_NAME})
ament_package()
