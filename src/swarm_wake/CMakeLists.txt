cmake_minimum_required(VERSION 3.15)
project(swarm_wake LANGUAGES C CXX)

# The ready queue of the lean executor (swarm_common/lean_executor.py), a pybind11 module over
# rcl's event callbacks. pybind11 is the pinned PyPI wheel of the project's venv (scripts/setup.sh
# passes pybind11_DIR); rcl is the Jazzy wheel's.
if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rcl REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_ready_queue MODULE src/ready_queue.cpp)
target_compile_options(_ready_queue PRIVATE -O2 -Wall -Wextra)
# The compiled message path (serialized takes, the run's message code): swarm_common/sealed.py,
# auth.py and lean_executor.py call it.
pybind11_add_module(_fast_path MODULE src/fast_path.cpp)
target_compile_options(_fast_path PRIVATE -O2 -Wall -Wextra)
# The bag merge's per-message work (swarm_tools/bag_merge.py): pure C++, no rcl.
pybind11_add_module(_bag_merge MODULE src/bag_merge.cpp)
target_compile_options(_bag_merge PRIVATE -O2 -Wall -Wextra)
# Not rcl::rcl: its interface drags in fastrtps's, which names the wheel build host's
# /usr/lib64/libtinyxml2.so. The module calls rcl and rcutils alone, so it links those two and
# takes the headers from the prefix's include/<package> roots (ament's layout).
get_filename_component(_prefix "${rcl_DIR}/../../.." ABSOLUTE)
file(GLOB _include_roots LIST_DIRECTORIES true "${_prefix}/include/*")
find_library(RCL_LIBRARY rcl PATHS "${_prefix}/lib" NO_DEFAULT_PATH REQUIRED)
find_library(RCUTILS_LIBRARY rcutils PATHS "${_prefix}/lib" NO_DEFAULT_PATH REQUIRED)
find_library(RMW_LIBRARY rmw PATHS "${_prefix}/lib" NO_DEFAULT_PATH REQUIRED)
target_include_directories(_ready_queue SYSTEM PRIVATE ${_include_roots})
target_link_libraries(_ready_queue PRIVATE "${RCL_LIBRARY}" "${RCUTILS_LIBRARY}")
target_include_directories(_fast_path SYSTEM PRIVATE ${_include_roots})
target_link_libraries(_fast_path PRIVATE "${RCL_LIBRARY}" "${RCUTILS_LIBRARY}" "${RMW_LIBRARY}")

ament_python_install_package(${PROJECT_NAME})
install(TARGETS _ready_queue _fast_path _bag_merge DESTINATION "${PYTHON_INSTALL_DIR}/${PROJECT_NAME}")
ament_package()
