cmake_minimum_required(VERSION 3.15)
project(coverage_core LANGUAGES CXX)

# The compiled coverage core (cells and their density moments), a pybind11 module. pybind11 is
# the pinned PyPI wheel of the project's venv (scripts/setup.sh passes pybind11_DIR), the
# binding library rclpy itself is built with.
if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# No -ffast-math: the agents, the world and the reference must round alike, and IEEE order is
# what makes two builds of one source agree.
find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_coverage_core MODULE src/coverage_core.cpp src/coverage_law.cpp
                    src/safety_filter.cpp src/belief_update.cpp)
# -ffp-contract=off: no fused multiply-add where the source has two roundings (a -march
# with FMA would otherwise change the bits between hosts).
target_compile_options(_coverage_core PRIVATE -O2 -Wall -Wextra -ffp-contract=off)

ament_python_install_package(${PROJECT_NAME})
install(TARGETS _coverage_core DESTINATION "${PYTHON_INSTALL_DIR}/${PROJECT_NAME}")
ament_package()
