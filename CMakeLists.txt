# The compiled reference core (pinmodel._core), built by scikit-build-core during
# `pip install`. It compiles against the Pinocchio shipped in the pin wheel
# (site-packages/cmeel.prefix) and must load that same library at run time.
cmake_minimum_required(VERSION 3.18)
project(pkm_xval_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
# cmeel's prefix (the pin wheel's headers, libraries and CMake configs)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE CMEEL_PREFIX
  OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE CMEEL_RESULT)
if(NOT CMEEL_RESULT EQUAL 0 OR NOT EXISTS "${CMEEL_PREFIX}")
  message(FATAL_ERROR "`python -m cmeel cmake` failed: is the pin wheel installed in the build environment?")
endif()
list(APPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}")
if(NOT pybind11_DIR)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir
    OUTPUT_VARIABLE pybind11_DIR
    OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
find_package(pybind11 CONFIG REQUIRED)
find_package(pinocchio REQUIRED)

# Default flags only (no -march=native): the object layout must match the wheel's
# library, which was built for generic x86-64 with its own Eigen alignment.
# Ninja runs one job per core plus two: each compiler of the core takes 1.4-1.9 GB, so at
# most two compile at once (3.5 GB at most together; -Cbuild.tool-args=-j1 for 1.9 GB).
set_property(GLOBAL PROPERTY JOB_POOLS core_compile=2)
set(CMAKE_JOB_POOL_COMPILE core_compile)
pybind11_add_module(_core MODULE NO_EXTRAS src/core_build.cpp src/core_kernels.cpp src/core_module.cpp)
target_link_libraries(_core PRIVATE pinocchio::pinocchio_default pinocchio::pinocchio_parsers)
target_compile_options(_core PRIVATE -fvisibility=hidden -Wno-deprecated-declarations)
# installed as site-packages/pinmodel/_core*.so: the wheel's libraries are in
# site-packages/cmeel.prefix/lib (pinmodel/compiled.py also imports pinocchio first)
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
option(PKM_STRIP "strip the module (off for profiling)" ON)
if(NOT APPLE)
  target_link_options(_core PRIVATE -Wl,--as-needed)
  if(PKM_STRIP)
    target_link_options(_core PRIVATE -s)
  endif()
endif()
install(TARGETS _core LIBRARY DESTINATION pinmodel)
