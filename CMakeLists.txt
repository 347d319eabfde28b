# The native part of toolsub: toolsub._esf, PCL's ESF behind a small nanobind module.
# Built by `pip install .` through scikit-build-core (see pyproject.toml).
cmake_minimum_required(VERSION 3.18...3.31)
project(toolsub_esf LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)
# PCL is found by its headers and two libraries, not through PCLConfig.cmake: on Debian that
# file asks for VTK (even for the common and features components), whose MPI target is missing
# unless MPI is found first. ESF needs none of it.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_path(PCL_INCLUDE_DIR pcl/features/esf.h PATH_SUFFIXES pcl-1.13 REQUIRED)
find_library(PCL_COMMON_LIBRARY NAMES pcl_common REQUIRED)
find_library(PCL_FEATURES_LIBRARY NAMES pcl_features REQUIRED)
message(STATUS "PCL: ${PCL_INCLUDE_DIR}, ${PCL_FEATURES_LIBRARY}")

nanobind_add_module(_esf NB_STATIC NOMINSIZE
  src/esf/module.cpp
  src/esf/seeded_esf.cpp
  src/esf/stock_esf.cpp)
target_include_directories(_esf PRIVATE ${PCL_INCLUDE_DIR})
target_link_libraries(_esf PRIVATE Eigen3::Eigen ${PCL_FEATURES_LIBRARY} ${PCL_COMMON_LIBRARY})
# No -march=native and no -ffast-math: the seeded ESF must do the same floating-point
# operations as Debian's PCL build to reproduce it bit for bit.
target_compile_options(_esf PRIVATE -fno-fast-math -ffp-contract=off)

install(TARGETS _esf LIBRARY DESTINATION toolsub)
