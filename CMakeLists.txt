# Two extension modules (C++ against the pip `pin` wheel, nanobind), built by scikit-build-core
# from `pip install -e .`; see docs/CORE.md:
#   itd_pin._core                 the generic closed-chain core (src/*.cpp)
#   itd_pin.robots.itd2._kernels  the ITD II's kernels: closed form, known state (src/itd2/)
cmake_minimum_required(VERSION 3.18...3.30)
project(itd_pin_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# The cmeel prefix (site-packages/cmeel.prefix) of the interpreter that builds us: Pinocchio's
# headers and libraries from the `libpinocchio` wheel, Eigen from `cmeel-eigen`, Boost from
# `cmeel-boost`. We use Pinocchio's precompiled template instantiations (libpinocchio_default)
# rather than find_package(pinocchio), which would also demand coal, urdfdom and OpenMP.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0 OR NOT EXISTS "${CMEEL_PREFIX}/include/pinocchio/multibody.hpp")
  message(FATAL_ERROR "Pinocchio's headers not found under the cmeel prefix '${CMEEL_PREFIX}': "
                      "install the build requirements (pip install libpinocchio cmeel-eigen)")
endif()
find_library(PINOCCHIO_DEFAULT_LIB pinocchio_default PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
find_library(BOOST_SERIALIZATION_LIB boost_serialization PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "from importlib.metadata import version; print(version('libpinocchio'))"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE PINOCCHIO_WHEEL_VERSION)
message(STATUS "itd_pin._core: Pinocchio ${PINOCCHIO_WHEEL_VERSION} from ${CMEEL_PREFIX}")
find_package(Threads REQUIRED)

# One module's settings, the same for both: Pinocchio's headers and precompiled instantiations,
# -O2 and no -march=native (Eigen's alignment must match the wheel's build), the wheel's
# version for the check at import (itd_pin.compiled).
function(itd_pin_module target destination)
  target_include_directories(${target} SYSTEM PRIVATE "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
  target_compile_definitions(${target} PRIVATE
    PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
    BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
    BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12
    ITD_PINOCCHIO_WHEEL_VERSION="${PINOCCHIO_WHEEL_VERSION}")
  target_compile_options(${target} PRIVATE -O2)
  target_link_libraries(${target} PRIVATE "${PINOCCHIO_DEFAULT_LIB}" "${BOOST_SERIALIZATION_LIB}" Threads::Threads)
  set_target_properties(${target} PROPERTIES BUILD_RPATH "${CMEEL_PREFIX}/lib" INSTALL_RPATH "${CMEEL_PREFIX}/lib")
  install(TARGETS ${target} LIBRARY DESTINATION ${destination})
endfunction()

# The generic core; translation units split so that none needs much more than ~2 GB to compile
# (docs/CORE.md), plant_dynamics.cpp and closed_loop.cpp (the two longest) first: Ninja starts
# them in this order, and plant_dynamics.cpp alone is the build's critical path (docs/CORE.md)
nanobind_add_module(_core NB_STATIC NOMINSIZE
  src/plant_dynamics.cpp src/closed_loop.cpp src/model_io.cpp src/design_load.cpp src/plant.cpp src/bindings.cpp
  src/closed_loop_blocks.cpp)
itd_pin_module(_core itd_pin)

# The ITD II's kernels, in the ITD's package
nanobind_add_module(_kernels NB_STATIC NOMINSIZE
  src/itd2/bindings.cpp src/itd2/closed_form.cpp src/itd2/itd_state.cpp)
itd_pin_module(_kernels itd_pin/robots/itd2)
# the closed-form kernel's scalar loops gain ~10 % from -O3, bitwise equal results (no
# fast-math: GCC keeps the order of floating-point operations)
set_source_files_properties(src/itd2/closed_form.cpp PROPERTIES COMPILE_OPTIONS -O3)

# The robots' URDF files as package data (itd_pin.registry.robot_file finds them by name in
# an installed wheel; from a source checkout it reads urdf/ itself)
install(DIRECTORY urdf/ DESTINATION itd_pin/urdf FILES_MATCHING PATTERN "*.urdf")
